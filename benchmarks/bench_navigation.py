"""Figures of the acoustic navigation at its datasheet defaults (docs/navigation.md), printed.

1. Dead reckoning: the estimator alone on a 1 km straight transit at 1.5 m/s, the USBL off, launched
   at a known point: the drift at the end as a share of the distance, over seeds.
2. Fixes at the datasheet rate on the same transit into the station: the estimate error 30 m from
   the station and 1 m from it, and the filter's consistency: the share of samples (after the first
   fix) at which each horizontal axis's true error is within twice the filter's own 1-sigma
   (95.4 % for a consistent filter).
3. remus-dock (acoustic navigation, the current estimated) against itself with perfect navigation:
   docked, the miss, the estimate error at the trigger and at the entry plane, and the power of the
   commanded sway, heave, pitch and yaw above ``metrics.thruster_bandwidth_hz``.

Run: ``python -m benchmarks.bench_navigation [--seeds N]``.
"""

from __future__ import annotations

import argparse
import platform

import numpy as np
from numpy.typing import NDArray

from app.config.loader import load_config
from app.config.schema import NavigationConfig
from app.sim.navigation import LAUNCH, PING, initial_state, navigation_noise, navigation_step
from app.simulate import simulate

T, SPEED, DISTANCE = 0.01, 1.5, 1000.0
STATION = np.zeros(3)
START = np.array([-DISTANCE - 1.0, 0.0, 0.0])  # the transit ends 1 m short of the station
AXES = {"sway": 1, "heave": 2, "pitch": 4, "yaw": 5}


def transit(cfg: NavigationConfig, fixes: bool) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """True positions, estimates and the filter's 1-sigma per axis along the transit, heading north."""
    steps = round(DISTANCE / SPEED / T)
    f = navigation_step(cfg, STATION, T)
    noise = navigation_noise(cfg, steps, T)
    if not fixes:
        noise[:, PING] = 0.0
    nav = initial_state(cfg, np.r_[START, 0, 0, 0], noise[0, LAUNCH])
    truth = START + np.outer(np.arange(steps) * T * SPEED, [1.0, 0.0, 0.0])
    estimate, sigma = np.zeros((steps, 3)), np.zeros((steps, 3))
    v_c = np.zeros(3)
    for k in range(steps):
        x = np.r_[truth[k], 0, 0, 0, SPEED, 0, 0, 0, 0, 0]
        out = f(x, noise[k], nav, v_c)
        estimate[k], nav, sigma[k] = np.ravel(out[0])[:3], np.ravel(out[2]), np.ravel(out[6])
    return truth, estimate, sigma


def dead_reckoning(seeds: int) -> None:
    drift = []
    for seed in range(seeds):
        cfg = NavigationConfig(kind="acoustic", seed=seed, initial_error=0.0)
        truth, estimate, _ = transit(cfg, fixes=False)
        drift.append(100 * np.linalg.norm(estimate[-1] - truth[-1]) / np.linalg.norm(truth[-1] - truth[0]))
    d = np.array(drift)
    print(f"dead reckoning, 1 km at 1.5 m/s, USBL off, {seeds} seeds: drift {d.mean():.2f} % of distance "
          f"(median {np.median(d):.2f} %, min {d.min():.2f} %, max {d.max():.2f} %)", flush=True)  # fmt: skip


def with_fixes(seeds: int) -> None:
    at30, at1, inside = [], [], []
    for seed in range(seeds):
        cfg = NavigationConfig(kind="acoustic", seed=seed)
        truth, estimate, sigma = transit(cfg, fixes=True)
        error = estimate - truth
        distance = np.linalg.norm(truth - STATION, axis=1)
        at30.append(np.linalg.norm(error[np.argmin(np.abs(distance - 30.0))]))
        at1.append(np.linalg.norm(error[-1]))
        after = slice(round(2.0 / T), None)  # from 2 s: the first fix has arrived
        inside.append(np.mean(np.abs(error[after, :2]) <= 2 * sigma[after, :2]))
    print(f"with fixes at {NavigationConfig().usbl_rate:g} Hz, {seeds} seeds: error 30 m out {np.mean(at30):.3f} m "
          f"(max {np.max(at30):.3f}), 1 m out {np.mean(at1) * 100:.1f} cm (max {np.max(at1) * 100:.1f}); "
          f"consistency: |error| within 2 sigma per horizontal axis {100 * np.mean(inside):.1f} % of samples "
          f"(95.4 % expected; per seed {100 * np.min(inside):.1f}-{100 * np.max(inside):.1f} %)", flush=True)  # fmt: skip


def high_band(tau: NDArray[np.float64], cut_hz: float) -> NDArray[np.float64]:
    """Per axis, the mean square of ``tau`` (n, 6) above ``cut_hz`` (one-sided, by Parseval)."""
    n = tau.shape[0]
    spectrum = np.abs(np.fft.rfft(tau - tau.mean(axis=0), axis=0)) ** 2
    weights = np.full(spectrum.shape[0], 2.0)
    weights[0] = 1.0
    if n % 2 == 0:
        weights[-1] = 1.0
    above = np.fft.rfftfreq(n, T) > cut_hz
    return (weights[above, None] * spectrum[above]).sum(axis=0) / n**2


def remus_dock(seeds: int) -> None:
    perfect = simulate(load_config("remus-dock", {"navigation.kind": "perfect"}))
    cut = perfect.config.metrics.thruster_bandwidth_hz
    base = high_band(perfect.log.tau_cmd[: perfect.log.n], cut)
    print(f"remus-dock, perfect navigation: docked {perfect.metrics['docked']}, "
          f"power of tau_cmd above {cut:g} Hz (N^2, N^2 m^2) " + ", ".join(f"{a} {base[i]:.3g}" for a, i in AXES.items()), flush=True)  # fmt: skip
    for seed in range(seeds):
        run = simulate(load_config("remus-dock", {"navigation.seed": seed}))
        log, m = run.log, run.metrics
        power = high_band(log.tau_cmd[: log.n], cut)
        error = np.linalg.norm(log.eta_hat[: log.n, :3] - log.x[: log.n, :3], axis=1)
        crossing = round(m["dock_time_s"] / T) if m.get("dock_time_s") is not None else log.n - 1
        trigger = next((e.k for e in run.events if e.kind == "signal_range_entered"), None)
        v_c = np.array([0.2, 0.0])
        current_error = np.linalg.norm(log.v_c_hat[: log.n, :2] - v_c, axis=1)
        ratios = ", ".join(f"{a} {power[i] / base[i]:.2f}x" for a, i in AXES.items())
        print(f"  seed {seed}: {run.status}, docked {m['docked']} ({m.get('dock_reason')}), "
              f"miss {1e3 * (m.get('dock_miss_m') or float('nan')):.1f} mm, "
              f"estimate error at the trigger {error[trigger] if trigger is not None else float('nan'):.3f} m, "
              f"at the entry plane {100 * error[crossing]:.1f} cm, current error at the end {100 * current_error[-1]:.2f} cm/s, "
              f"rejected {sum(e.kind == 'usbl_fix_rejected' for e in run.events)}, "
              f"lost {sum(e.kind == 'usbl_reply_lost' for e in run.events)}; high-band power / perfect: {ratios}", flush=True)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--dock-seeds", type=int, default=5)
    parser.add_argument("--only", choices=("dead-reckoning", "fixes", "remus-dock"), help="one of the three")
    args = parser.parse_args()
    print(f"machine: {platform.node()} ({platform.processor() or platform.machine()})", flush=True)
    if args.only in (None, "dead-reckoning"):
        dead_reckoning(args.seeds)
    if args.only in (None, "fixes"):
        with_fixes(args.seeds)
    if args.only in (None, "remus-dock"):
        remus_dock(args.dock_seeds)


if __name__ == "__main__":
    main()
