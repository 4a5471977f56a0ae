"""The actuator models (app.sim.actuators) and their allocation (app.sim.allocation), alone and in the loop."""

import casadi as ca
import numpy as np
import pytest

from app.config.loader import ConfigError, load_config
from app.sim.actuators import ACTUATIONS, MAX_ACTUATORS, actuator_step, effectiveness
from app.sim.params import VEHICLES
from app.sim.plant import plant_step
from app.simulate import simulate

FINS = ACTUATIONS["remus-fins"]
T = 0.01
STILL = np.zeros(3)


def _x(u: float) -> np.ndarray:
    x = np.zeros(12)
    x[6] = u
    return x


def _step(act, state, tau_cmd, x):
    out = actuator_step(act, T, (1.0,) * 6)(act=state, tau_cmd=tau_cmd, x=x, v_c=STILL)
    return {name: np.asarray(value).ravel() for name, value in out.items()}


def _B(act, u: float) -> np.ndarray:
    u_r = ca.SX.sym("u_r")
    return np.asarray(ca.Function("B", [u_r], [effectiveness(act, u_r)])(u))


@pytest.mark.parametrize("kind", sorted(ACTUATIONS))
def test_at_rest_the_fins_give_no_force(kind):
    act = ACTUATIONS[kind]
    fins = slice(1, 1 + len(act.fins))
    assert np.abs(_B(act, 0.0)[:, fins]).max() == 0.0
    state = np.zeros(act.n)
    state[fins] = act.delta_max  # every fin hard over, propeller and thrusters at rest
    tau = _step(act, state, np.zeros(6), _x(0.0))["tau"]
    assert np.abs(tau).max() < 1e-9, f"a vehicle at rest with its fins deflected is pushed by {tau}"


def test_the_fins_give_prestero_coefficients_at_speed():
    B = _B(FINS, 2.0)
    rudders, sterns = B[:, 1:3].sum(axis=1), B[:, 3:5].sum(axis=1)  # a pair deflected together, per rad
    assert rudders[1] == pytest.approx(9.64 * 4) and rudders[5] == pytest.approx(-6.15 * 4)
    assert sterns[2] == pytest.approx(-9.64 * 4) and sterns[4] == pytest.approx(-6.15 * 4)
    assert abs(rudders[3]) < 1e-12 and abs(sterns[3]) < 1e-12, "a pair deflected together gives no roll"


def test_no_fin_goes_past_its_angle_or_rate_limit():
    rng = np.random.default_rng(1)
    state = np.zeros(FINS.n)
    fins = slice(1, 1 + len(FINS.fins))
    for _ in range(400):
        tau_cmd = rng.normal(0.0, 60.0, 6)
        out = _step(FINS, state, tau_cmd, _x(rng.uniform(-0.5, 2.5)))
        nxt = out["act_next"]
        moved = np.abs(nxt[fins] - state[fins]).max()
        assert moved <= FINS.fin_rate * T * (1 + 1e-12), f"a fin moved {moved:.3e} rad in one sample"
        assert np.abs(nxt[fins]).max() <= FINS.delta_max * (1 + 1e-12)
        assert abs(nxt[0]) <= FINS.propeller.n_max * (1 + 1e-12)
        assert np.isnan(out["act_cmd"][FINS.n :]).all() and out["act_cmd"].size == MAX_ACTUATORS
        state = nxt


@pytest.mark.parametrize("kind", sorted(ACTUATIONS))
def test_the_allocation_reproduces_a_feasible_command(kind):
    act = ACTUATIONS[kind]
    rng = np.random.default_rng(2)
    state = rng.uniform(-0.5, 0.5, act.n) * act.limits
    u = 1.5
    lo_hi = []
    for _ in range(20):
        effort = _reachable_effort(act, state, rng)
        tau = _B(act, u) @ effort
        out = _step(act, state, tau, _x(u))
        lo_hi.append(np.abs(out["tau"] - tau).max())
    assert max(lo_hi) < 1e-5, f"a feasible command missed by up to {max(lo_hi):.2e} N (N m)"


def _reachable_effort(act, state, rng) -> np.ndarray:
    """An effort the actuators reach within the sample from ``state``: within their rate and lag."""
    p = act.propeller
    a = 1 - np.exp(-T / p.T_n)
    n_next = state[0] + a * rng.uniform(-p.n_max - state[0], p.n_max - state[0])
    fins = state[1 : 1 + len(act.fins)] + rng.uniform(-1, 1, len(act.fins)) * act.fin_rate * T
    fins = np.clip(fins, -act.delta_max, act.delta_max)
    thrusters = []
    for i, thruster in enumerate(act.thrusters):
        f, a_f = state[1 + len(act.fins) + i], 1 - np.exp(-T / thruster.T_f)
        thrusters.append(f + a_f * rng.uniform(-thruster.f_max - f, thruster.f_max - f))
    return np.concatenate([[p.k_thrust * n_next * abs(n_next)], fins, thrusters])


def test_a_command_beyond_the_actuators_is_clipped_within_their_limits():
    state = np.zeros(FINS.n)
    state[1:] = FINS.delta_max
    state[0] = FINS.propeller.n_max
    out = _step(FINS, state, np.array([500.0, 300.0, -300.0, 50.0, 80.0, -80.0]), _x(2.0))
    assert np.all(np.abs(out["act_next"]) <= FINS.limits * (1 + 1e-12))
    B = _B(FINS, 2.0)
    greatest = np.abs(B) @ np.concatenate([[FINS.propeller.k_thrust * FINS.propeller.n_max**2], FINS.limits[1:]])
    assert np.all(np.abs(out["tau"]) <= greatest + 1e-9), "the force given exceeds what the actuators can give"
    assert out["tau"][0] == pytest.approx(FINS.propeller.k_thrust * FINS.propeller.n_max**2)


def test_the_mpc_baseline_refuses_an_actuation_naming_the_field():
    with pytest.raises(ConfigError, match="vehicle.actuation"):
        load_config("case2", {"controller": "mpc", "vehicle.actuation": "remus-fins"})


FINS_DOCK = {"vehicle.actuation": "remus-fins", "duration": 4.0, "allocator.trigger": "time"}


def test_fused_and_staged_agree_on_fins():
    """Both evaluations carry the actuators' state alike, across a live edit (where a batch ends)."""
    edits = [{"k": 170, "overrides": {"fttsmc.k1": 0.5}}]
    staged = simulate(load_config("remus-dock", {**FINS_DOCK, "solver.fused": "off", "edits": edits}))
    fused = simulate(load_config("remus-dock", {**FINS_DOCK, "solver.fused": "on", "edits": edits}))
    assert [e.kind for e in fused.events].count("config_updated") == 1
    assert staged.status == fused.status == "succeeded", (staged.reason, fused.reason)
    for name in ("x", "tau", "tau_cmd", "act_cmd", "act"):
        a, b = getattr(staged.log, name), getattr(fused.log, name)
        assert np.allclose(a, b, rtol=0, atol=1e-9, equal_nan=True), f"{name} differs by {np.nanmax(np.abs(a - b)):.2e}"
    assert not np.isnan(fused.log.act[:, : FINS.n]).any()
    assert fused.log.actuators == FINS.names


@pytest.mark.slow
def test_remus_dock_on_fins_never_passes_a_remus_top_speed():
    result = simulate(load_config("remus-dock", {"vehicle.actuation": "remus-fins"}))
    assert result.status == "succeeded", result.reason
    u = result.log.x[:, 6]
    assert u.max() <= 2.5, f"surge speed reached {u.max():.2f} m/s"
    at_limit = result.metrics["actuator_at_limit"]
    assert set(at_limit) == set(FINS.names) and all(0.0 <= v <= 1.0 for v in at_limit.values())


def test_at_full_revolutions_the_vehicle_reaches_a_remus_top_speed():
    """The propeller alone, commanded all ahead from rest (its force in surge alone), against the plant's
    surge drag (Table 1): a REMUS 100's 2.3-2.5 m/s (2.38 m/s by hand, docs/actuators.md)."""
    plant = plant_step(VEHICLES["paper"], T, 4)
    x, state = np.zeros(12), np.zeros(FINS.n)
    for _ in range(round(40.0 / T)):
        out = _step(FINS, state, np.array([1e3, 0, 0, 0, 0, 0]), x)
        state = out["act_next"]
        x = np.asarray(plant(x=x, tau=out["tau"] * [1, 0, 0, 0, 0, 0], tau_d=np.zeros(6), v_c=STILL)["x_next"]).ravel()
    assert state[0] == pytest.approx(FINS.propeller.n_max, rel=1e-6)
    assert 2.3 <= x[6] <= 2.5, f"top speed {x[6]:.3f} m/s"


def test_at_rest_the_hover_thrusters_give_sway_heave_pitch_and_yaw_apart():
    """remus-hover at rest: sway without yaw, yaw without sway, heave and pitch, within the tunnel
    thrusters' few newtons (reached over a few lags: the command held)."""
    hover = ACTUATIONS["remus-hover"]
    state = np.zeros(hover.n)
    tau_cmd = np.array([0.0, 3.0, -2.0, 0.0, 1.0, -1.5])
    for _ in range(round(2.0 / T)):  # ten thruster time constants
        out = _step(hover, state, tau_cmd, _x(0.0))
        state = out["act_next"]
    assert np.abs(out["tau"] - tau_cmd).max() < 1e-3, f"gave {out['tau']} for {tau_cmd}"
    assert np.all(np.abs(state[1 + len(hover.fins) :]) <= 5.0 + 1e-12)
