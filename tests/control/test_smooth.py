"""The smooth-control options (SPEC section 4b, docs/smooth-control.md) in the closed loop: the
composition evaluated on numbers and as native batches stays equal with them on."""

import pytest

from app.config.loader import load_config
from app.simulate import simulate
from tests.control.test_fused import OFF, ON, assert_same_run, assert_timed_alike


@pytest.mark.parametrize("anti_windup", ["conditional", "back-calculation"])
def test_fused_step_equals_the_step_by_step_loop_with_the_smooth_options(anti_windup):
    overrides = {
        "duration": 4.0,
        "vehicle.tau_max": 2000,
        "fttsmc.discretization": "implicit",
        "fttsmc.anti_windup": anti_windup,
    }
    step_by_step = simulate(load_config("case2", {**overrides, **OFF}))
    fused = simulate(load_config("case2", {**overrides, **ON}))
    assert_same_run(step_by_step, fused)
    assert_timed_alike(step_by_step, fused)
    saturated = (step_by_step.log.tau_cmd != step_by_step.log.tau).any()
    assert saturated, "the limit must bind for the anti-windup to act"
