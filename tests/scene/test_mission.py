"""The mission as the scene draws it: under the range trigger the path's phases follow the sample the
trigger fired at (the plan before it does: where the path enters the signal range), the signal-range
sphere lights up once the vehicle is inside it, and an acoustic run's estimated path is drawn beside
the true one, live and in a replay."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from app.config.loader import apply_overrides, config_to_dict
from app.config.presets import PRESETS
from app.messages import final_message
from app.scene.nodes import SIGNAL_LIT, SIGNAL_OPACITY, planned_switching, run_switching
from app.scene.replay import track_from_series
from app.scene.session import Session
from app.sim.dock import station
from tests.scene.fakes import Client, Jobs, series

RANGE = {"allocator.trigger": "range", "allocator.signal_range": 12.0}
JOB = "0ebb994bebb14b66be2243f1acb2ede9"


def recording(s: Session) -> list[tuple[int, int]]:
    """The (k_T1, k_T2) the path is coloured by from now on, each time it is redrawn."""
    calls: list[tuple[int, int]] = []
    draw = s.nodes.set_switching

    def spy(k_T1: int, k_T2: int) -> float:
        calls.append((k_T1, k_T2))
        return draw(k_T1, k_T2)

    s.nodes.set_switching = spy  # type: ignore[method-assign]
    return calls


def frame(t: float, position: np.ndarray, phase: int, estimate: np.ndarray | None = None) -> dict[str, Any]:
    eta = [*map(float, position), 0.0, 0.0, 0.0]
    hat = eta if estimate is None else [*map(float, estimate), 0.0, 0.0, 0.0]
    zeros = [0.0] * 6
    return {
        "type": "frame", "t": t, "eta": eta, "eta_hat": hat, "nu": zeros, "p_d": eta[:3], "psi_path": None,
        "tau": zeros, "tau_min": zeros, "tau_max": zeros, "tau_cmd": zeros, "tau_d": zeros, "tau_d_hat": zeros,
        "w_H": 0.0, "phase": phase, "iterations": {"H": None, "S": None}, "solve_ms": {"H": 0.1, "S": 0.05},
        "error": 0.0, "wall": None,
    }  # fmt: skip


def test_before_it_fires_the_path_is_coloured_from_where_it_enters_the_signal_range():
    cfg = apply_overrides(PRESETS["case2"], RANGE)
    s = Session(Client(), Jobs())
    s.show_config(cfg)
    reference, dock = s.nodes.reference, station(cfg)
    assert dock is not None
    k_T1, k_T2 = planned_switching(cfg, reference, dock)
    distance = np.linalg.norm(reference - dock.position, axis=1)
    assert distance[k_T1] <= 12.0 < distance[k_T1 - 1], f"the path enters the 12 m range at {k_T1}, not before"
    assert k_T2 - k_T1 == cfg.allocator.k_T2 - cfg.allocator.k_T1, "the prescribed transition kept (Eq. 31)"
    assert s.nodes.signal_range is not None and s.nodes.signal_range.radius == pytest.approx(12.0)
    timed = PRESETS["case2"]
    assert planned_switching(timed, reference, station(timed)) == (1400, 1600), "the time trigger: as configured"


def test_a_live_run_recolours_the_path_where_the_trigger_fired_and_lights_the_sphere():
    """Frames outside the range, then one past the search phase inside it: the path is redrawn from
    that frame's sample, and exactly from k_T1_used when the run ends; the sphere lights when entered."""
    cfg = apply_overrides(PRESETS["case2"], RANGE)
    jobs = Jobs()
    s = Session(Client(), jobs)
    s.show_config(cfg)
    dock = station(cfg)
    assert dock is not None
    outside, inside = dock.position + [0.0, -20.0, 0.0], dock.position + [0.0, -11.0, 0.0]
    metrics = {"k_T1_used": 1093, "samples": cfg.steps}
    jobs.streams[JOB] = [frame(9.0, outside, 0), frame(10.96, inside, 1), final_message("succeeded", "", metrics)]
    calls = recording(s)
    sphere = s.nodes.signal_range
    assert sphere is not None
    s.job_id = JOB
    s._follow(JOB, s.generation, cfg)  # the stream read on this thread
    span = cfg.allocator.k_T2 - cfg.allocator.k_T1
    assert calls == [(1096, 1096 + span), (1093, 1093 + span)], calls
    assert s.nodes.signal_lit and s.nodes.signal_range is not None, "lit: the vehicle is inside the range"
    s.nodes.light_signal(outside)
    assert s.nodes.signal_range.opacity == SIGNAL_OPACITY and not s.nodes.signal_lit
    s.nodes.light_signal(inside)
    assert s.nodes.signal_range.opacity == SIGNAL_LIT, "the sphere lights up when entered"
    assert run_switching(cfg, None, cfg.steps) == (cfg.steps, cfg.steps), "never fired: search all along"


def test_an_acoustic_run_draws_its_estimated_path_beside_the_true_one():
    cfg = apply_overrides(PRESETS["case2"], {"navigation.kind": "acoustic"})
    s = Session(Client(), Jobs())
    s.show_config(cfg)
    points = [np.array([k * 0.1, 0.0, -1.0]) for k in range(5)]
    for k, p in enumerate(points):
        s.show_frame(frame(k * 0.01, p, 0, estimate=p + [0.0, 0.05, 0.0]), cfg)
    s.nodes.show_trail()
    vehicle = s.nodes.vehicle
    drawn = np.asarray(vehicle.estimate.points)
    assert drawn.shape == (4, 2, 3) and np.allclose(drawn[:, 0, 1], 0.05), "the estimate, 5 cm beside the truth"
    assert np.allclose(np.asarray(vehicle.trail.points)[:, 0, 1], 0.0)

    perfect = PRESETS["case2"]
    s.show_config(perfect)
    s.nodes.clear_trail()
    for k, p in enumerate(points):
        s.show_frame(frame(k * 0.01, p, 0), perfect)
    s.nodes.show_trail()
    assert len(vehicle.estimate.points) == 0, "perfect navigation: nothing beside the trail"


def test_a_replay_draws_the_estimate_and_colours_the_path_as_the_run_had_it():
    config = config_to_dict(apply_overrides(PRESETS["case2"], {**RANGE, "navigation.kind": "acoustic"}))
    jobs = Jobs()
    columns = series(config, samples=80)
    for axis, name in enumerate(("x", "y", "z", "phi", "theta", "psi")):  # the estimate 2 cm off in y
        columns[f"eta_hat_{axis + 1}"] = [v + 0.02 * (axis == 1) for v in columns[name]]
    jobs.timeseries = lambda job_id, every: columns
    jobs.store(JOB, config, metrics={"k_T1_used": 1093, "samples": 2100})
    s = Session(Client(), jobs)
    calls = recording(s)
    assert s.load_job(JOB)
    assert calls[-1] == (1093, 1293), f"coloured by the run's own start of the transition: {calls}"
    assert "enters the signal range (12 m" in s.panel.transition.content, s.panel.transition.content
    s.seek(0.5)
    drawn = np.asarray(s.nodes.vehicle.estimate.points)
    assert len(drawn) == 50 and np.allclose(drawn[:, 0, 1] - np.asarray(s.nodes.vehicle.trail.points)[:, 0, 1], 0.02)
    same = {**columns, **{f"eta_hat_{i + 1}": columns[n] for i, n in enumerate(("x", "y", "z", "phi", "theta", "psi"))}}
    assert track_from_series("a", JOB, same).estimate is None, "an estimate equal to the truth is not drawn"
