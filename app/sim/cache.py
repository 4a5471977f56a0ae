"""The process's one cache of built graphs and loaded libraries, bounded: least recently used out.

Every builder (the plant's, the controllers' pieces, the solvers, the native batches) keeps what
it built here, under a key that names what was built: a library by its path (whose name holds the
digest of what shapes it, app.sim.compiled), a graph by its builder and shaping arguments. A worker
swept over many shapes keeps the :data:`LIMIT` most recently used entries, not every solver it ever
built; an entry dropped is built or loaded again when asked for (an object still holding it keeps
it alive meanwhile). Entries are counted, not weighed: a run of one shape uses about a dozen.
"""

from __future__ import annotations

import functools
import threading
from collections import Counter, OrderedDict
from collections.abc import Callable, Hashable
from typing import Any, ParamSpec, TypeVar, cast

T = TypeVar("T")
P = ParamSpec("P")
LIMIT = 64  # entries: the pieces of about five shapes
Key = tuple[Hashable, ...]  # (kind, what shapes it...): ("library", path), ("graph", name, digest), ...


class ProcessCache:
    """A least-recently-used map of at most ``limit`` entries; safe across threads."""

    def __init__(self, limit: int = LIMIT) -> None:
        self.limit = limit
        self._entries: OrderedDict[Key, Any] = OrderedDict()
        self._lock = threading.Lock()
        self.builds: Counter[str] = Counter()  # entries built per kind (the key's first item)

    def get(self, key: Key) -> Any | None:
        """The entry of ``key`` (now the most recently used), or None."""
        with self._lock:
            if key not in self._entries:
                return None
            self._entries.move_to_end(key)
            return self._entries[key]

    def put(self, key: Key, value: Any) -> None:
        """Keep ``value`` under ``key``, dropping the least recently used entries beyond the limit."""
        with self._lock:
            self._entries[key] = value
            self._entries.move_to_end(key)
            while len(self._entries) > self.limit:
                self._entries.popitem(last=False)

    def get_or_build(self, key: Key, build: Callable[[], T]) -> T:
        """The entry of ``key``, built by ``build()`` when missing (``key[0]`` names the kind)."""
        if (value := self.get(key)) is not None:
            return cast(T, value)
        built = build()
        self.builds[str(key[0])] += 1
        self.put(key, built)
        return built

    def items(self) -> list[tuple[Key, Any]]:
        """A snapshot of the entries, least recently used first."""
        with self._lock:
            return list(self._entries.items())

    def __len__(self) -> int:
        return len(self._entries)

    def clear(self) -> None:
        with self._lock:
            self._entries.clear()


CACHE = ProcessCache()


def cached(build: Callable[P, T]) -> Callable[P, T]:
    """``build`` memoised in :data:`CACHE` under ``(its name, *arguments)``: ``functools.cache`` with
    the process's bound."""

    @functools.wraps(build)
    def memoised(*args: P.args, **kwargs: P.kwargs) -> T:
        key = (build.__qualname__, *args, *sorted(kwargs.items()))
        return CACHE.get_or_build(key, lambda: build(*args, **kwargs))

    return memoised
