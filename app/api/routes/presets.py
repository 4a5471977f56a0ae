"""GET /api/presets and /api/presets/{name}: the scenarios, with every field's unit, bounds and description."""

from __future__ import annotations

from functools import lru_cache
from typing import Any

from fastapi import APIRouter
from pydantic import TypeAdapter

from app.api.errors import not_found
from app.api.schemas import FieldInfo, PresetPublic, PresetsPublic, PresetSummary, errors
from app.config.loader import config_to_dict
from app.config.presets import PRESETS
from app.config.schema import RunConfig

router = APIRouter(prefix="/presets", tags=["presets"])

_BOUNDS = {
    "minimum": "minimum",
    "maximum": "maximum",
    "exclusiveMinimum": "exclusive_minimum",
    "exclusiveMaximum": "exclusive_maximum",
}


@lru_cache(maxsize=1)
def config_schema() -> dict[str, Any]:
    return TypeAdapter(RunConfig).json_schema()


def _resolve(node: dict[str, Any], defs: dict[str, Any]) -> dict[str, Any]:
    """``node`` with a ``$ref`` (direct or in ``allOf``) replaced by its definition, own keys kept."""
    ref = node.get("$ref") or next((n["$ref"] for n in node.get("allOf", []) if "$ref" in n), None)
    if ref is None:
        return node
    return {**defs[ref.rsplit("/", 1)[-1]], **{k: v for k, v in node.items() if k not in ("$ref", "allOf")}}


def _leaf(name: str, node: dict[str, Any], value: Any) -> FieldInfo:
    options = node.get("anyOf", [node])
    concrete = next((o for o in options if o.get("type") != "null"), node)
    bounds_node = concrete.get("items", concrete) if concrete.get("type") == "array" else concrete
    return FieldInfo(
        field=name,
        value=value,
        type=concrete.get("type", "string" if "enum" in concrete else "any"),
        unit=node.get("unit"),
        description=node.get("description"),
        choices=concrete.get("enum") or ([concrete["const"]] if "const" in concrete else None),
        length=concrete.get("minItems") if concrete.get("type") == "array" else None,
        **{ours: bounds_node[theirs] for theirs, ours in _BOUNDS.items() if theirs in bounds_node},
    )


def describe_fields(schema: dict[str, Any], data: dict[str, Any], prefix: str = "") -> list[FieldInfo]:
    """Every leaf of the config tree with its current value, unit, bounds and description."""
    defs = config_schema().get("$defs", {})
    fields: list[FieldInfo] = []
    for name, raw in _resolve(schema, defs).get("properties", {}).items():
        node = _resolve(raw, defs)
        if "properties" in node:
            fields += describe_fields(node, data[name], f"{prefix}{name}.")
        else:
            fields.append(_leaf(f"{prefix}{name}", node, data[name]))
    return fields


@router.get("", response_model=PresetsPublic)
async def list_presets() -> PresetsPublic:
    data = [PresetSummary(name=name, description=cfg.description) for name, cfg in PRESETS.items()]
    return PresetsPublic(data=data, count=len(data))


@router.get("/{name}", response_model=PresetPublic, responses=errors(404))
async def read_preset(name: str) -> PresetPublic:
    cfg = PRESETS.get(name)
    if cfg is None:
        raise not_found(f"no preset {name!r}; choose one of {sorted(PRESETS)}")
    data = config_to_dict(cfg)
    return PresetPublic(
        name=name,
        description=cfg.description,
        config=data,
        fields=describe_fields(config_schema(), data),
        json_schema=config_schema(),
    )
