"""Which config fields the scene's panel edits, grouped in folders, and the conversion between a
field's config value (SI, radians) and what the panel shows (degrees for attitude bounds, vectors
as comma lists). Degrees exist only here, at the user's edge."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

# A field goes to the folder that names it, else to the folder of its longest matching prefix, so
# a field the schema gains (a new PMPC weight) shows up in the panel by itself.
FOLDERS: dict[str, tuple[str, ...]] = {
    "PMPC": ("pmpc.",),
    "Input bounds": ("pmpc.u_min", "pmpc.u_max"),
    "Attitude bounds (deg)": ("constraints.search.", "constraints.docking."),
    "FTTSMC": ("fttsmc.",),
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
    kind: str  # "int", "float", "vector", "choice"
    degrees: bool
    unit: str
    minimum: float | None
    maximum: float | None
    description: str
    nullable: bool = False  # null is a value of the field (e.g. "no bound"): an empty box
    choices: tuple[str, ...] = ()

    @property
    def label(self) -> str:
        name = self.field.split(".")[-1]
        if self.field.startswith("constraints."):
            return f"{self.field.split('.')[1]} {name}"
        return name


def folder_fields(fields: list[str]) -> dict[str, list[str]]:
    """The fields of each folder of :data:`FOLDERS`, in the order of ``fields`` (the schema's)."""
    out: dict[str, list[str]] = {folder: [] for folder in FOLDERS}
    for name in fields:
        exact = [folder for folder, entries in FOLDERS.items() if name in entries]
        prefixes = [
            (len(e), folder)
            for folder, entries in FOLDERS.items()
            for e in entries
            if e.endswith(".") and name.startswith(e)
        ]
        if exact or prefixes:
            out[exact[0] if exact else max(prefixes)[1]].append(name)
    return out


def nullable_fields(schema: dict[str, Any]) -> set[str]:
    """The dotted fields of a JSON schema (the preset's ``json_schema``) that accept null."""
    defs = schema.get("$defs", {})

    def resolve(node: dict[str, Any]) -> dict[str, Any]:
        ref = node.get("$ref") or next((n["$ref"] for n in node.get("allOf", []) if "$ref" in n), None)
        return {**defs[ref.rsplit("/", 1)[-1]], **node} if ref else node

    out: set[str] = set()

    def walk(node: dict[str, Any], prefix: str) -> None:
        for name, raw in resolve(node).get("properties", {}).items():
            sub = resolve(raw)
            if "properties" in sub:
                walk(sub, f"{prefix}{name}.")
            elif any(option.get("type") == "null" for option in sub.get("anyOf", [])):
                out.add(prefix + name)

    walk(schema, "")
    return out


def spec_of(info: dict[str, Any], nullable: bool = False) -> FieldSpec:
    """A panel entry from a preset's field description (GET /api/presets/{name} ``fields``)."""
    degrees = info.get("unit") == "rad" and info["field"].startswith("constraints.")
    if info.get("choices"):
        kind = "choice"
    else:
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
        nullable,
        tuple(str(c) for c in info.get("choices") or ()),
    )


def to_panel(spec: FieldSpec, value: Any) -> Any:
    """The config value as the panel shows it (a nullable field is a text box, empty for null)."""
    if value is None:
        return ""
    if spec.kind == "choice":
        return str(value)
    if spec.nullable and spec.kind != "vector":
        return f"{math.degrees(value) if spec.degrees else value:g}"
    if spec.kind == "vector":
        return ", ".join(f"{v:g}" for v in value)
    if spec.degrees:
        return round(math.degrees(value), 4)
    return value


def from_panel(spec: FieldSpec, shown: Any) -> Any:
    """The panel's value as a config value; ValueError naming the field if it cannot be read."""
    if spec.kind == "choice":
        return shown
    if spec.nullable and str(shown).strip().lower() in ("", "none", "null"):
        return None
    if spec.kind == "vector":
        try:
            values = [float(part) for part in str(shown).replace(";", ",").split(",") if part.strip()]
            if not values:
                raise ValueError
        except ValueError:
            raise ValueError(f"{spec.field}: write numbers separated by commas (got {shown!r})") from None
        return values[0] if len(values) == 1 else values
    try:
        value = float(shown)
    except ValueError:
        raise ValueError(
            f"{spec.field}: write a number{' or leave it empty for none' if spec.nullable else ''} (got {shown!r})"
        ) from None
    if spec.kind == "int":
        return round(value)
    return math.radians(value) if spec.degrees else value
