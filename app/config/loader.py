"""Loading a run config: a preset or a JSON/YAML file, then dotted overrides (``pmpc.Np=20``).

Every failure is a :class:`ConfigError` naming the field, the value and the reason.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping
from dataclasses import asdict, replace
from functools import cache
from pathlib import Path
from typing import Any

import yaml
from pydantic import TypeAdapter, ValidationError

from app.config.live import classify_changes
from app.config.presets import PRESETS
from app.config.schema import RunConfig

_ADAPTER = TypeAdapter(RunConfig)
_INDEXED = re.compile(r"^(?P<path>[^\[]+)(\[(?P<index>\d+)\])?$")


class ConfigError(ValueError):
    """An invalid configuration; ``errors`` lists ``(field, message)`` pairs."""

    def __init__(self, errors: list[tuple[str, str]]) -> None:
        self.errors = errors
        super().__init__("; ".join(f"{field}: {message}" for field, message in errors))


def config_to_dict(cfg: RunConfig) -> dict[str, Any]:
    """Plain JSON-ready dict of ``cfg`` (tuples become lists)."""
    data: dict[str, Any] = json.loads(json.dumps(asdict(cfg)))
    return data


def config_digest(cfg: RunConfig) -> str:
    """The sha256 (hex) of the canonical JSON (dotted keys sorted, no spaces) of the fields where ``cfg``
    differs from the schema's defaults: two runs with the same digest ran the same config, and a field
    added later with a default that keeps today's behaviour leaves every published digest as it was."""
    defaults = _schema_defaults()
    changed = {
        key: value
        for key, value in flatten(config_to_dict(cfg)).items()
        if key not in defaults or defaults[key] != value
    }
    canonical = json.dumps(changed, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(canonical.encode()).hexdigest()


@cache
def _schema_defaults() -> dict[str, Any]:
    """Every field's default by dotted name, as the schema gives it (``initial.perturbation`` 0, not
    ``UUV_PERTURB``'s): what :func:`config_digest` leaves out."""
    return {**flatten(config_to_dict(RunConfig())), "initial.perturbation": 0.0}


def validate(data: Mapping[str, Any]) -> RunConfig:
    """Build a :class:`RunConfig` from a plain mapping, or raise :class:`ConfigError` (an edit of its
    schedule that could not apply mid-run included)."""
    try:
        cfg = _ADAPTER.validate_python(dict(data))
    except ValidationError as exc:
        raise ConfigError(_broadcast_once(_without_echoes(exc.errors()), data)) from None
    if cfg.edits:
        in_force(cfg)
    return cfg


def in_force(cfg: RunConfig, before: int | None = None) -> RunConfig:
    """The config in force once the edits of ``cfg``'s schedule before sample ``before`` (every one by
    default) have applied, without the schedule; :class:`ConfigError` naming an edit that could not
    apply at its sample (an invalid value, or a field a running simulation cannot take)."""
    current = replace(cfg, edits=())
    for i, edit in enumerate(cfg.edits):
        if before is not None and edit.k >= before:
            break
        try:
            new = apply_overrides(current, edit.overrides)
        except ConfigError as exc:
            raise ConfigError([(f"edits[{i}].overrides.{field}", message) for field, message in exc.errors]) from None
        _, restart = classify_changes(current, new, edit.k)
        if restart:
            raise ConfigError([(f"edits[{i}]", f"cannot change during a run at k = {edit.k}: {', '.join(restart)}")])
        current = new
    return current


def _without_echoes(errors: list[Any]) -> list[tuple[str, str]]:
    """Described errors, less a vector's "too short" that only echoes the entries already reported bad."""
    described = [_describe(err) for err in errors]
    bad_entries = {re.sub(r"\[\d+\]$", "", loc) for loc, _ in described if loc.endswith("]")}
    return [d for d, err in zip(described, errors) if not (err["type"] == "too_short" and d[0] in bad_entries)]


def _broadcast_once(errors: list[tuple[str, str]], data: Mapping[str, Any]) -> list[tuple[str, str]]:
    """One error for a scalar given to a vector field (it is broadcast to every entry), not one per entry."""
    out: list[tuple[str, str]] = []
    for loc, message in errors:
        base = re.sub(r"\[\d+\]$", "", loc)
        node: Any = data
        for part in base.split("."):
            node = node.get(part) if isinstance(node, Mapping) else None
        entry = (base, message) if base != loc and isinstance(node, (int, float)) else (loc, message)
        if entry not in out:
            out.append(entry)
    return out


def _describe(err: Mapping[str, Any]) -> tuple[str, str]:
    loc = re.sub(r"\.(\d+)", r"[\1]", ".".join(str(part) for part in err["loc"])) or "config"
    message = err["msg"]
    if err.get("type") not in ("missing", "extra_forbidden", "value_error") and "input" in err:
        message = f"{message} (got {err['input']!r})"
    if err.get("type") == "extra_forbidden":
        message = "unknown field"
    return loc, message


def parse_value(text: str) -> Any:
    """A command-line value: JSON (numbers, lists, null, true), else the string itself (an angle's
    ``3deg`` is read by the config validation, app.config.units, as in every other entry point)."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def apply_overrides(cfg: RunConfig, overrides: Mapping[str, Any]) -> RunConfig:
    """``cfg`` with dotted keys replaced (``{"pmpc.Np": 20, "allocator.k_T1": 1300}``, a vector's entry
    as ``"disturbance.phases[5]"``), validated."""
    data = config_to_dict(cfg)
    errors = []
    for key, value in overrides.items():
        error = _set_field(data, key, value)
        if error:
            errors.append((key, error))
    if errors:
        raise ConfigError(errors)
    return validate(data)


def _set_field(data: dict[str, Any], key: str, value: Any) -> str | None:
    """Set the dotted ``key`` (a vector entry as ``name[i]``) of ``data`` to ``value``; why it cannot be, or None."""
    try:
        path, index = split_index(key)
    except KeyError:
        return "not a field name: expected dotted names, a vector's entry as name[i] (disturbance.phases[2])"
    parts = path.split(".")
    node = data
    for depth, part in enumerate(parts[:-1]):
        if not isinstance(node.get(part), dict):
            return f"unknown field {'.'.join(parts[: depth + 1])!r}"
        node = node[part]
    if parts[-1] not in node:
        return "unknown field"
    if index is None:
        node[parts[-1]] = value
        return None
    vector = node[parts[-1]]
    if not isinstance(vector, list):
        return f"{path!r} is not a vector (it holds {vector!r}): it takes no index"
    if index >= len(vector):
        return f"index {index} is out of range: {path!r} has {len(vector)} entries"
    vector[index] = value
    return None


def load_file(path: Path) -> RunConfig:
    """A full or partial config from a ``.json``, ``.yaml`` or ``.yml`` file (missing fields take defaults;
    a ``preset`` key starts from that preset)."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError([(str(path), f"cannot read: {exc.strerror}")]) from None
    try:
        data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise ConfigError([(str(path), f"not valid {path.suffix.lstrip('.').upper()}: {exc}")]) from None
    if not isinstance(data, dict):
        raise ConfigError([(str(path), "must hold a mapping of config fields")])
    if set(data) in ({"config"}, {"config", "version"}) and isinstance(data["config"], dict):
        data = data["config"]  # a run's config.json: the config it ran (edits included) and its code version
    preset = data.pop("preset", None)
    if preset is None:
        return validate(data)
    return apply_overrides(get_preset(preset), flatten(data))


def flatten(data: Mapping[str, Any], lists: bool = False) -> dict[str, Any]:
    """Nested mapping -> dotted keys (``{"pmpc": {"Np": 20}}`` -> ``{"pmpc.Np": 20}``); with
    ``lists``, list entries too, as ``name[i]`` (the names :func:`lookup` reads)."""
    flat: dict[str, Any] = {}

    def walk(node: Any, path: str) -> None:
        if isinstance(node, Mapping):
            for key, value in node.items():
                walk(value, f"{path}.{key}" if path else str(key))
        elif lists and isinstance(node, list):
            for i, value in enumerate(node):
                walk(value, f"{path}[{i}]")
        else:
            flat[path] = node

    walk(data, "")
    return flat


def split_index(field: str) -> tuple[str, int | None]:
    """``"a.b[2]"`` to ``("a.b", 2)``; ``"a.b"`` to ``("a.b", None)``; KeyError if malformed."""
    match = _INDEXED.match(field)
    if match is None:
        raise KeyError(field)
    return match["path"], None if match["index"] is None else int(match["index"])


def lookup(data: Mapping[str, Any], field: str) -> Any:
    """The value at a dotted ``field`` of a nested mapping (``"pmpc.Np"``, a vector entry as
    ``"disturbance.phases[2]"``); KeyError naming ``field`` if there is none."""
    path, index = split_index(field)
    node: Any = data
    for part in path.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise KeyError(field)
        node = node[part]
    if index is not None:
        if not isinstance(node, list) or index >= len(node):
            raise KeyError(field)
        node = node[index]
    return node


def get_preset(name: str) -> RunConfig:
    try:
        return PRESETS[name]
    except KeyError:
        raise ConfigError([("preset", f"unknown preset {name!r}; choose one of {sorted(PRESETS)}")]) from None


def load_config(source: str, overrides: Mapping[str, Any] | None = None) -> RunConfig:
    """A preset name or a config file path, with dotted overrides applied."""
    cfg = get_preset(source) if source in PRESETS else None
    if cfg is None:
        path = Path(source)
        if not path.suffix or not path.exists():
            raise ConfigError(
                [("source", f"{source!r} is neither a preset ({', '.join(sorted(PRESETS))}) nor a config file")]
            )
        cfg = load_file(path)
    return apply_overrides(cfg, overrides) if overrides else cfg
