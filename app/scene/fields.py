"""Which config fields the scene's panel edits, grouped in folders, and the conversion between a
field's config value (SI, radians) and what the panel shows (degrees for attitude bounds, vectors
as comma lists). Degrees exist only here, at the user's edge."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

FOLDERS: dict[str, tuple[str, ...]] = {
    "PMPC": ("pmpc.Np", "pmpc.Nc", "pmpc.Q", "pmpc.R", "pmpc.P1", "pmpc.P2", "pmpc.P3", "pmpc.P4"),
    "Input bounds": ("pmpc.u_min", "pmpc.u_max"),
    "Attitude bounds (deg)": tuple(
        f"constraints.{phase}.{b}"
        for phase in ("search", "docking")
        for b in ("roll_min", "roll_max", "pitch_min", "pitch_max")
    ),
    "FTTSMC": ("fttsmc.C1", "fttsmc.C2", "fttsmc.k1", "fttsmc.k2", "fttsmc.r_e", "fttsmc.r_s"),
    "Observer": (
        "observer.a",
        "observer.b",
        "observer.m",
        "observer.n",
        "observer.mu1",
        "observer.mu2",
        "observer.neurons",
    ),
}
AMPLITUDE = "disturbance.amplitude"  # a 6-vector in the config; one slider for all axes in the panel
SWITCHING = ("allocator.k_T1", "allocator.k_T2")


@dataclass(frozen=True)
class FieldSpec:
    """One panel entry: the dotted field and how it is shown."""

    field: str
    kind: str  # "int", "float", "vector"
    degrees: bool
    unit: str
    minimum: float | None
    maximum: float | None
    description: str

    @property
    def label(self) -> str:
        name = self.field.split(".")[-1]
        if self.field.startswith("constraints."):
            return f"{self.field.split('.')[1]} {name}"
        return name


def spec_of(info: dict[str, Any]) -> FieldSpec:
    """A panel entry from a preset's field description (GET /api/presets/{name} ``fields``)."""
    degrees = info.get("unit") == "rad" and info["field"].startswith("constraints.")
    kind = "vector" if info["type"] == "array" else ("int" if info["type"] == "integer" else "float")
    lo = info.get("minimum", info.get("exclusive_minimum"))
    hi = info.get("maximum", info.get("exclusive_maximum"))
    if lo is None:
        lo = info.get("exclusive_minimum")
    if hi is None:
        hi = info.get("exclusive_maximum")
    if degrees:
        lo, hi = (math.degrees(v) if v is not None else None for v in (lo, hi))
    return FieldSpec(
        info["field"],
        kind,
        degrees,
        "deg" if degrees else (info.get("unit") or "-"),
        lo,
        hi,
        info.get("description") or "",
    )


def to_panel(spec: FieldSpec, value: Any) -> Any:
    """The config value as the panel shows it."""
    if spec.kind == "vector":
        return ", ".join(f"{v:g}" for v in value)
    if spec.degrees:
        return round(math.degrees(value), 4)
    return value


def from_panel(spec: FieldSpec, shown: Any) -> Any:
    """The panel's value as a config value; ValueError naming the field if it cannot be read."""
    if spec.kind == "vector":
        try:
            values = [float(part) for part in str(shown).replace(";", ",").split(",") if part.strip()]
        except ValueError:
            raise ValueError(f"{spec.field}: write numbers separated by commas (got {shown!r})") from None
        return values[0] if len(values) == 1 else values
    if spec.kind == "int":
        return int(round(float(shown)))
    value = float(shown)
    return math.radians(value) if spec.degrees else value


def prescribed_transition_s(T: float, k_T1: int, k_T2: int) -> float:
    """``T~ = T (k_T2 - k_T1)`` (Eq. 31)."""
    return T * (k_T2 - k_T1)
