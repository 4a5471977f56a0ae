"""The ocean current (SPEC section 4c): through the relative velocity, never as an added force."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.config.loader import ConfigError, load_config
from app.prepare import Shape
from app.sim import compiled as native
from app.sim.cache import CACHE
from app.sim.model import VehicleModel, current_effect, current_velocity, state_derivative
from app.sim.params import PAPER_REMUS
from app.sim.plant import Plant, plant_step_function, rk4
from app.simulate import ocean_current, simulate

MODEL = VehicleModel(PAPER_REMUS)
states = st.lists(st.floats(-3, 3), min_size=12, max_size=12).map(np.array)
_x, _tau = ca.SX.sym("x", 12), ca.SX.sym("tau", 6)


def _derivative(v_c):
    return ca.Function("f", [_x, _tau], [state_derivative(PAPER_REMUS, _x, _tau, ca.SX.zeros(6), v_c)])


STILL, NO_CURRENT = _derivative(None), _derivative(np.zeros(3))
SWIRL = _derivative(current_velocity(0.5, 1.0))


@settings(max_examples=100, deadline=None)
@given(x=states, tau=st.lists(st.floats(-100, 100), min_size=6, max_size=6).map(np.array))
def test_a_zero_current_is_still_water(x, tau):
    """The current's form of Eq. 2 (C_RB on nu, C_A and D on nu_r) reduces to Eqs. 7-9 at nu_c = 0."""
    still, zero = np.asarray(STILL(x, tau)).ravel(), np.asarray(NO_CURRENT(x, tau)).ravel()
    assert np.allclose(still, zero, rtol=1e-12, atol=1e-9), f"differ by {np.abs(still - zero).max():.2e}"


def _still_water_step(T, substeps):
    x, tau, tau_d = ca.SX.sym("x", 12), ca.SX.sym("tau", 6), ca.SX.sym("tau_d", 6)
    x_next = rk4(lambda x: state_derivative(PAPER_REMUS, x, tau, tau_d), x, T, substeps)
    return ca.Function("still_water_step", [x, tau, tau_d], [x_next])


STILL_STEP, STEP = _still_water_step(0.01, 4), plant_step_function(MODEL, 0.01, 4)


@settings(max_examples=100, deadline=None)
@given(
    x=states,
    tau=st.lists(st.floats(-100, 100), min_size=6, max_size=6).map(np.array),
    tau_d=st.lists(st.floats(-10, 10), min_size=6, max_size=6).map(np.array),
)
def test_the_plant_with_its_current_an_input_runs_still_water_to_the_bit(x, tau, tau_d):
    """At ``v_c = 0`` every term the current adds (app.sim.model.current_forces) is an exact zero: the
    plant step, whose current is an input, gives the still-water model's numbers bit for bit."""
    still = np.asarray(STILL_STEP(x, tau, tau_d)).ravel()
    plant = np.asarray(STEP(x, tau, tau_d, np.zeros(3))).ravel()
    assert np.array_equal(plant, still), f"differ by {np.abs(plant - still).max():.2e}"


@settings(max_examples=100, deadline=None)
@given(x=states)
def test_the_current_only_drags_relative_velocity(x):
    """Moving with the water (nu_r = 0, no rotation) the current exerts nothing: the kinematics alone move
    the vehicle, at the current's ground velocity."""
    v_c = current_velocity(0.5, 1.0)
    x = x.copy()
    x[9:] = 0.0
    x[6:9] = MODEL.J(x[:6])[:3, :3].T @ v_c  # the body velocity of the water
    f = np.asarray(SWIRL(x, np.zeros(6))).ravel()
    assert np.allclose(f[6:], 0.0, atol=1e-9), f"nu_dot = {f[6:]} when drifting with the water"
    assert np.allclose(f[:3], v_c, atol=1e-12), f"ground velocity {f[:3]} != current {v_c}"


def test_a_vehicle_at_rest_comes_to_move_with_the_current():
    """No thrust, no disturbance: the damping of the relative velocity carries the vehicle along."""
    v_c = current_velocity(0.3, np.radians(30))
    plant = Plant(MODEL, 0.01, 16, np.zeros(12), current=tuple(v_c))
    zero = np.zeros(6)
    for _ in range(3000):  # 30 s
        plant.step(zero, zero)
    ground = MODEL.J(plant.eta)[:3, :3] @ plant.nu[:3]
    assert np.linalg.norm(ground - v_c) < 1e-5, f"ground velocity {ground} after 30 s, current {v_c}"
    assert np.abs(plant.nu[3:]).max() < 1e-5, f"still turning: {plant.nu[3:]}"


def test_the_heading_takes_degrees_and_a_zero_speed_is_no_current():
    cfg = load_config("case2", {"current.speed": 0.2, "current.heading": "90deg"})
    assert cfg.current.heading == pytest.approx(np.pi / 2)
    assert ocean_current(cfg.current) == pytest.approx((0.0, 0.2, 0.0), abs=1e-15)
    assert ocean_current(load_config("case2").current) is None  # still water: the paper's plant, bit for bit
    with pytest.raises(ConfigError, match="current.speed"):
        load_config("case2", {"current.speed": -1})


@pytest.mark.outcome
def test_the_observer_absorbs_the_current_into_the_lumped_disturbance():
    """case2-smooth in a 0.2 m/s cross current, no other disturbance: the FTRBFDO (Eq. 32), which knows
    only the still-water model, estimates the current's effect (``M`` times the change of ``nu_dot`` it
    causes) as its lumped disturbance: after 5 s its error is a small part of that effect (6 %). Not
    case2: its FTTSMC chatters, and its estimate's error is a draw of the rounding there (11 % to 26 %
    of the effect when the current's speed moves by 1e-12 m/s). The figure (of case2) is
    docs/current/observer.png (docs/current/observer_figure.py)."""
    overrides = {"current.speed": 0.2, "current.heading": "90deg", "disturbance.kind": "none"}
    cfg = load_config("case2-smooth", overrides)
    result = simulate(cfg)
    assert result.status == "succeeded", result.reason
    effect_fn = ca.Function("effect", [_x], [current_effect(PAPER_REMUS, _x, current_velocity(0.2, np.pi / 2))])
    after = slice(500, result.log.n)
    effect = np.asarray(effect_fn.map(result.log.n)(result.log.x.T)).T[after]
    recorded = result.log.tau_c[after]  # the record's truth for the job page's disturbance chart
    assert np.allclose(recorded, effect, rtol=1e-9, atol=1e-9), f"tau_c off by {np.abs(recorded - effect).max():.2e}"
    error = result.log.tau_d_hat[after] - effect
    effect_rms, error_rms = np.sqrt((effect**2).sum(1).mean()), np.sqrt((error**2).sum(1).mean())
    assert effect_rms > 100, f"the current's effect is only {effect_rms:.1f} N rms: the test would prove nothing"
    assert error_rms < 0.1 * effect_rms, f"estimate off by {error_rms:.1f} N rms of an effect of {effect_rms:.1f} N"


def test_neither_the_current_nor_the_navigation_seed_is_a_shape_of_its_own_to_prepare():
    """A worker that prepared case2 in one current has prepared it in any, still water included
    (app.prepare); acoustic navigation is a shape of its own, its seed is not."""
    still = Shape.of(load_config("case2"))
    assert Shape.of(load_config("case2", {"current.speed": 0.2, "current.heading": 1.0})) == still
    acoustic = Shape.of(load_config("case2", {"navigation.kind": "acoustic"}))
    assert acoustic != still
    assert Shape.of(load_config("case2", {"navigation.kind": "acoustic", "navigation.seed": 5})) == acoustic


@pytest.mark.parametrize("fused", ["on", "off"])
def test_a_run_in_another_current_and_navigation_seed_builds_nothing(fused):
    """The current is the plant's input and the seed draws the estimator's noise: a second run in one
    process with another heading, speed and seed compiles no library and builds no graph (counted by
    app.sim.compiled and app.sim.cache), natively batched or step by step; and it does run in its own
    current (the vehicle ends elsewhere)."""
    base = {"duration": 2.0, "navigation.kind": "acoustic", "solver.fused": fused}
    first = simulate(load_config("case2", {**base, "current.speed": 0.3, "current.heading": "30deg"}))
    libraries, graphs, builds = native.LIBRARIES.copy(), native.GRAPHS.copy(), CACHE.builds.copy()
    other = {"current.speed": 0.5, "current.heading": "-120deg", "navigation.seed": 3}
    second = simulate(load_config("case2", {**base, **other}))
    assert first.status == second.status == "succeeded", (first.reason, second.reason)
    assert native.LIBRARIES == libraries, f"compiled again: {dict(native.LIBRARIES - libraries)}"
    assert native.GRAPHS == graphs, f"built again: {dict(native.GRAPHS - graphs)}"
    assert CACHE.builds == builds, f"built again: {dict(CACHE.builds - builds)}"
    apart = np.linalg.norm(second.log.x[second.log.n - 1, :3] - first.log.x[first.log.n - 1, :3])
    assert apart > 0.05, f"the runs end {apart:.3f} m apart: the second current did not reach the plant"
