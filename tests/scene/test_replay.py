"""Replays on one time base: several jobs (a comparison's controllers) sampled differently or
ended early are shown together at any replay time; the charts' time cursor."""

from __future__ import annotations

import math

import numpy as np

from app.scene.charts import with_cursor
from app.scene.replay import Track, aligned, time_base, track_from_series


def track(label: str, dt: float, end: float, offset: float = 0.0) -> Track:
    t = np.round(np.arange(0.0, end + dt / 2, dt), 9)
    eta = np.column_stack([t + offset, 2 * t, -t, 0.01 * t, 0.02 * t, 0.03 * t])
    return Track(label, label, t, eta, 0.1 * t + offset, np.where(t < 1.0, 0.0, 2.0))


def test_each_vehicle_shows_its_last_sample_and_an_early_end_holds_its_pose():
    full, short = track("pmpc-fttsmc", 0.01, 2.0), track("mpc", 0.02, 1.2, offset=5.0)
    for t in (0.0, 0.005, 0.37, 1.19, 1.2):
        assert full.index_at(t) == math.floor(round(t / 0.01, 9))
        assert short.index_at(t) == math.floor(round(t / 0.02, 9))
        assert short.eta_at(t)[0] <= t + 5.0 + 1e-12 and short.eta_at(t)[0] > t + 5.0 - 0.02
    assert np.array_equal(short.eta_at(1.9), short.eta[-1]), "a run that ended early stays where it stopped"
    assert np.array_equal(full.eta_at(-1.0), full.eta[0])
    assert len(full.path_until(0.5)) == 51 and np.array_equal(full.path_until(0.5)[-1], full.eta[50, :3])


def test_one_time_base_for_all_tracks_with_gaps_after_an_early_end():
    full, short = track("a", 0.01, 2.0), track("b", 0.02, 1.2, offset=5.0)
    times = time_base([full, short], most=10_000)
    assert np.all(np.diff(times) > 0) and times[0] == 0.0 and times[-1] == 2.0
    assert len(times) == len(full.t), "the coarser track's times are among the finer one's"
    error = aligned(short, times, short.error)
    inside = times <= 1.2
    assert np.all(np.isnan(error[~inside])), "no value after a track ends: its chart line stops"
    expected = short.error[np.floor(np.round(times[inside] / 0.02, 9)).astype(int)]
    assert np.array_equal(error[inside], expected), "each time holds the last sample at or before it"
    assert len(time_base([full, short], most=300)) <= 300


def test_track_from_stored_series_drops_samples_without_a_pose():
    data = {
        "t": [0.0, 0.1, 0.2],
        **{n: [0.0, None, 3.0] for n in ("x", "y", "z")},
        **{n: [0.0, 0.0, 0.1] for n in ("phi", "theta", "psi")},
        "x_d": [0.0, 0.0, 0.0],
        "y_d": [0.0, 0.0, 0.0],
        "z_d": [0.0, 0.0, 0.0],
        "phase": [0, 0, 1],
    }
    tr = track_from_series("mpc", "job", data)
    assert list(tr.t) == [0.0, 0.2] and tr.eta.shape == (2, 6)
    assert math.isclose(tr.error[-1], math.sqrt(27.0)), tr.error


def test_the_cursor_is_a_vertical_line_at_the_replay_time():
    t = np.linspace(0.0, 1.0, 11)
    y = t**2
    x, held, cursor = with_cursor([t, y], 0.43)
    assert np.all(np.diff(x) >= 0), "uPlot needs sorted times"
    at = np.nonzero(x == 0.43)[0]
    assert len(at) == 2 and list(cursor[at]) == [0.0, 1.0], (x, cursor)
    assert np.all(np.isnan(np.delete(cursor, at))), "the cursor series is drawn only at the replay time"
    assert np.all(held[at] == y[4]), "the data series hold their last value at the cursor (no gap)"
    assert np.array_equal(np.delete(held, at), y)
    x, _, cursor = with_cursor([t, y], None)
    assert np.array_equal(x, t) and np.all(np.isnan(cursor)), "no replay: no cursor"
