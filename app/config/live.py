"""Which config changes a running simulation can take, and which need a restart.

Gains, weights, bounds and the disturbance can change between two samples; so can ``k_T1`` and
``k_T2`` while neither the old nor the new value has been passed (under the range trigger: while
it has not fired), and the signal range until the range trigger fires. Everything that shapes the
problems or the run itself (horizons, solver, controller, vehicle, trajectory, sample time,
duration, initial state, observer kind and size) needs a restart. Once the transition has started,
the fields that only decide when it starts (:data:`DECIDE_THE_START`) are refused outright: no
restart of this run could use them.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import fields, is_dataclass
from typing import Any

from app.config.schema import RunConfig

LIVE_GROUPS = ("constraints.", "fttsmc.", "disturbance.", "metrics.")
LIVE_FIELDS = frozenset(
    {"name", "description"}
    | {f"pmpc.{f}" for f in ("Q", "R", "P1", "P2", "P3", "P4", "u_min", "u_max", "infeasible_penalty")}
    | {f"pmpc.{f}" for f in ("roll_weight", "heading_weight", "sway_max", "heave_max", "velocity_bound_penalty")}
    | {f"observer.{f}" for f in ("a", "b", "m", "n", "mu1", "mu2", "tau_span", "nu_span", "width_tau", "width_nu")}
)
SWITCHING = ("allocator.k_T1", "allocator.k_T2")
UNTIL_TRIGGERED = "allocator.signal_range"
DECIDE_THE_START = ("allocator.trigger", UNTIL_TRIGGERED)  # what says when the transition starts


def changed_fields(old: RunConfig, new: RunConfig) -> list[str]:
    """The dotted names of the leaf fields whose values differ."""

    def walk(a: Any, b: Any, prefix: str) -> list[str]:
        changed = []
        for f in fields(a):
            x, y = getattr(a, f.name), getattr(b, f.name)
            if is_dataclass(x) and is_dataclass(y):
                changed += walk(x, y, f"{prefix}{f.name}.")
            elif x != y:
                changed.append(f"{prefix}{f.name}")
        return changed

    return sorted(walk(old, new, ""))


def classify_changes(
    old: RunConfig, new: RunConfig, k_next: int, transition_started: bool = False
) -> tuple[list[str], list[str]]:
    """``(live, restart)``: the changed fields a run whose next sample is ``k_next`` (and whose
    transition has started, or not) can take from that sample on, and those it cannot."""
    live: list[str] = []
    restart: list[str] = []
    by_range = old.allocator.trigger == "range" == new.allocator.trigger
    for key in changed_fields(old, new):
        if key == UNTIL_TRIGGERED or (key in SWITCHING and by_range):
            (restart if transition_started else live).append(key)
        elif key in SWITCHING:
            field = key.split(".")[1]
            passed = min(getattr(old.allocator, field), getattr(new.allocator, field)) < k_next
            (restart if passed else live).append(key)
        elif key in LIVE_FIELDS or key.startswith(LIVE_GROUPS):
            live.append(key)
        else:
            restart.append(key)
    return live, restart


def refused_once_started(fields: Iterable[str], started_t: float | None) -> list[tuple[str, str]]:
    """Of the dotted ``fields`` an edit sets, those a run whose transition started at ``started_t`` (s;
    None: not yet) refuses, each with why: the trigger and the signal range only decide that start."""
    if started_t is None:
        return []
    why = (
        f"the transition has already started (by t = {started_t:.2f} s: the range trigger fired, or k_T1 "
        "passed); the trigger and the signal range only decide when it starts, so this run cannot take it"
    )
    return [(field, why) for field in fields if field in DECIDE_THE_START]
