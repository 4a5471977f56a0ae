"""The plant integrator converges, open loop and closed loop."""

import numpy as np
import pytest

from app.config.loader import load_config
from app.sim.model import VehicleModel
from app.sim.params import PAPER_REMUS
from app.sim.plant import Plant
from app.simulate import simulate

CLOSED_LOOP_TOLERANCE_M = 0.02  # halving the sub-step moves the first 2 s of case2 by less than this


def _open_loop(substeps: int) -> np.ndarray:
    """5 s of the stiff regime: 10 m/s sway with the paper's quadratic damping, varying forces."""
    model = VehicleModel(PAPER_REMUS)
    plant = Plant(model, T=0.01, substeps=substeps, x0=np.r_[np.zeros(6), [5.0, 10.0, 1.0, 0.2, 0.1, 0.3]])
    for k in range(500):
        t = k * 0.01
        tau = np.array([500 * np.sin(t), 1.2e5 * np.cos(0.5 * t), 800, 5 * np.sin(2 * t), 200, 300 * np.cos(t)])
        plant.step(tau, np.zeros(6))
    return plant.x.copy()


def test_rk4_substeps_converge_with_fourth_order():
    x4, x8, x16 = (_open_loop(n) for n in (4, 8, 16))
    d4, d8 = np.abs(x4 - x8).max(), np.abs(x8 - x16).max()
    assert d8 < 1e-5, f"8 and 16 sub-steps differ by {d8:.2e}"
    assert d4 / d8 > 8, f"difference ratio {d4 / d8:.1f} on halving the step, expected about 16 (4th order)"


@pytest.mark.outcome
def test_halving_the_substep_changes_a_closed_loop_run_within_tolerance():
    cfg = load_config("case2", {"duration": 2.0})
    default = simulate(cfg)
    halved = simulate(load_config("case2", {"duration": 2.0, "vehicle.substeps": 2 * cfg.vehicle.substeps}))
    diff = np.abs(default.log.x[:, :3] - halved.log.x[:, :3]).max()
    assert diff < CLOSED_LOOP_TOLERANCE_M, f"positions moved by {diff:.4f} m when the sub-step was halved"
