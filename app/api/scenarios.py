"""From a request's scenario (preset or config, controller, solver, overrides) to a validated RunConfig."""

from __future__ import annotations

from typing import Any

from app.api.errors import config_errors, field_errors
from app.api.schemas import ScenarioRequest
from app.config.loader import ConfigError, apply_overrides, get_preset, validate
from app.config.presets import PRESETS
from app.config.schema import RunConfig
from app.control.registry import CONTROLLERS


def scenario_overrides(request: ScenarioRequest, controller: str | None = None) -> dict[str, Any]:
    """The request's dotted overrides with the ``controller`` and ``solver`` shorthands folded in."""
    overrides = dict(request.overrides)
    if controller is not None:
        overrides["controller"] = controller
    if request.solver is not None:
        overrides["solver.name"] = request.solver
    return overrides


def base_config(request: ScenarioRequest) -> RunConfig:
    """The preset or the given config, before overrides; unknown presets are 404."""
    if request.preset is not None:
        if request.preset not in PRESETS:
            raise field_errors(
                404, [(("preset",), f"unknown preset {request.preset!r}; choose one of {sorted(PRESETS)}")], "not_found"
            )
        return get_preset(request.preset)
    try:
        return validate(request.config or {})
    except ConfigError as exc:
        raise config_errors(exc) from None


def resolve(request: ScenarioRequest, controller: str | None = None) -> RunConfig:
    """The validated config of a request, or an :class:`ApiError` naming each bad field."""
    cfg = base_config(request)
    return with_overrides(cfg, scenario_overrides(request, controller))


def with_overrides(
    cfg: RunConfig, overrides: dict[str, Any], prefix: tuple[str | int, ...] = ("overrides",)
) -> RunConfig:
    """``cfg`` with dotted overrides applied and the controller checked to be available."""
    try:
        cfg = apply_overrides(cfg, overrides) if overrides else cfg
    except ConfigError as exc:
        raise config_errors(exc, prefix) from None
    require_available(cfg)
    return cfg


def require_available(cfg: RunConfig) -> None:
    if cfg.controller not in CONTROLLERS:
        raise field_errors(
            422,
            [
                (
                    ("controller",),
                    f"controller {cfg.controller!r} is not available in this "
                    f"build; choose one of {sorted(CONTROLLERS)}",
                )
            ],
            "config_error",
        )
