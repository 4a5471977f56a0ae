"""From a request's scenario (preset or config, controller, solver, overrides) to a validated RunConfig."""

from __future__ import annotations

from typing import Any

from app.api.errors import config_errors, field_errors
from app.api.schemas import ScenarioRequest
from app.config.loader import ConfigError, apply_overrides, get_preset, validate
from app.config.schema import RunConfig
from app.control.registry import CONTROLLERS


def base_config(request: ScenarioRequest) -> RunConfig:
    """The preset or the given config, before overrides; an unknown preset is a bad field (422)."""
    try:
        return get_preset(request.preset) if request.preset is not None else validate(request.config or {})
    except ConfigError as exc:
        if request.preset is not None:
            raise field_errors(422, [(("preset",), message) for _, message in exc.errors], "value_error") from None
        raise config_errors(exc) from None


def resolve(
    request: ScenarioRequest, controller: str | None = None, controller_loc: tuple[str | int, ...] = ("controller",)
) -> RunConfig:
    """The validated config of a request, or an :class:`ApiError` naming each bad field.

    The ``controller`` and ``solver`` shorthands apply after the dotted overrides; an error in one
    is reported where the request gave it (``controller_loc``, ``solver``)."""
    cfg = with_overrides(base_config(request), dict(request.overrides))
    for loc, field, value in ((controller_loc, "controller", controller), (("solver",), "solver.name", request.solver)):
        if value is None:
            continue
        try:
            cfg = apply_overrides(cfg, {field: value})
        except ConfigError as exc:
            raise field_errors(422, [(loc, message) for _, message in exc.errors], "config_error") from None
    require_available(cfg, controller_loc)
    return cfg


def with_overrides(
    cfg: RunConfig, overrides: dict[str, Any], prefix: tuple[str | int, ...] = ("overrides",)
) -> RunConfig:
    """``cfg`` with dotted overrides applied and the controller checked to be available."""
    try:
        cfg = apply_overrides(cfg, overrides) if overrides else cfg
    except ConfigError as exc:
        raise config_errors(exc, prefix) from None
    require_available(cfg, (*prefix, "controller") if "controller" in overrides else ("controller",))
    return cfg


def require_available(cfg: RunConfig, loc: tuple[str | int, ...] = ("controller",)) -> None:
    if cfg.controller not in CONTROLLERS:
        why = f"controller {cfg.controller!r} is not available in this build; choose one of {sorted(CONTROLLERS)}"
        raise field_errors(422, [(loc, why)], "config_error")
