"""The smoothness measures of app.sim.metrics on forces whose answers are known."""

import numpy as np

from app.config.presets import CASE2
from app.sim.metrics import smoothness_measures
from app.sim.phases import Phase
from app.sim.runner import RunLog

T = CASE2.T


def phases(n: int, k_T1: int, k_T2: int) -> np.ndarray:
    """The phase of each of ``n`` samples switched by time at ``k_T1`` and ``k_T2`` (Eqs. 29-31)."""
    phase = np.full(n, Phase.SEARCH, dtype=np.int8)
    phase[k_T1:k_T2] = Phase.TRANSITION
    phase[k_T2:] = Phase.DOCKING
    return phase


def log_of(tau: np.ndarray, k_T1: int, k_T2: int) -> RunLog:
    n = tau.shape[0]
    t = np.arange(n, dtype=np.float64) * T
    log = RunLog(t=t, p_d=np.zeros((n, 3)), tau_d=np.zeros((n, 6)), phase=phases(n, k_T1, k_T2),
                 path_attitude=np.zeros((n, 2)))  # fmt: skip
    log.tau[:] = tau
    log.n = n
    return log


def test_power_above_the_bandwidth_is_a_sine_above_it_and_nothing_below():
    n = 1000  # 10 s: whole periods of both sines
    t = np.arange(n) * T
    tau = np.zeros((n, 6))
    tau[:, 0] = 3.0 * np.sin(2 * np.pi * 10.0 * t)  # above the 2 Hz default
    tau[:, 1] = 5.0 * np.sin(2 * np.pi * 0.5 * t) + 7.0  # below, with an offset
    tau[:, 2] = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)  # the period-2 cycle: at Nyquist
    m = smoothness_measures(log_of(tau, n, n), CASE2)
    power = m["high_band_power"]
    assert abs(power[0] - 4.5) < 1e-9, f"A sine of amplitude 3 has mean square 4.5 above the cut-off, got {power[0]}"
    assert power[1] < 1e-18, f"nothing of a 0.5 Hz sine lies above 2 Hz, got {power[1]}"
    assert abs(power[2] - 1.0) < 1e-9, f"a +-1 alternation is all above the cut-off, got {power[2]}"
    assert abs(m["high_band_rms_N"] - np.sqrt(5.5)) < 1e-9


def test_variation_per_axis_and_phase_adds_up_to_the_total():
    rng = np.random.default_rng(0)
    tau = rng.normal(size=(300, 6))
    m = smoothness_measures(log_of(tau, 100, 200), CASE2)
    total = np.abs(np.diff(tau, axis=0)).sum(axis=0)
    assert np.allclose(m["variation_N"], total)
    by_phase = m["variation_by_phase_N"]
    assert set(by_phase) == {"search", "transition", "docking"}
    assert np.allclose(np.sum([by_phase[p] for p in by_phase], axis=0), total)
    assert np.allclose(by_phase["search"], np.abs(np.diff(tau[:100], axis=0)).sum(axis=0))  # changes ending in it
