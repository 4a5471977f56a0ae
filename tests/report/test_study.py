"""The study measures: the Wilson interval against published values, the percentile envelope on
series whose percentiles are known exactly, the entry plane's axes as a right-handed frame."""

from __future__ import annotations

import numpy as np
import pytest

from app.report.study import (
    common_funnel_radius,
    envelope,
    plane_axes,
    plane_offset,
    sensitivity,
    success,
    wilson_interval,
)
from app.sim.dock import Station

# Newcombe, "Two-sided confidence intervals for the single proportion", Stat. Med. 17 (1998), Table II,
# method 3 (Wilson's score interval, no continuity correction), to 4 decimals
NEWCOMBE = [
    ((81, 263), (0.2553, 0.3662)),
    ((15, 148), (0.0624, 0.1605)),
    ((0, 20), (0.0, 0.1611)),
    ((1, 29), (0.0061, 0.1718)),
]


@pytest.mark.parametrize(("counts", "expected"), NEWCOMBE)
def test_wilson_interval_matches_published_values(counts, expected):
    low, high = wilson_interval(*counts)
    assert (round(low, 4), round(high, 4)) == expected, f"{counts}: ({low:.5f}, {high:.5f}), published {expected}"


def test_wilson_interval_at_the_ends_has_its_closed_form():
    """At 0 of n the upper end is z^2 / (n + z^2); at n of n the interval mirrors it; never outside [0, 1]."""
    z2 = 1.959963984540054**2
    assert wilson_interval(0, 10) == (0.0, pytest.approx(z2 / (10 + z2), abs=1e-12))
    low, high = wilson_interval(10, 10)
    assert high == pytest.approx(1.0, abs=1e-12) and low == pytest.approx(10 / (10 + z2), abs=1e-12)
    for n in (1, 7, 200):
        for k in range(n + 1):
            lo, hi = wilson_interval(k, n)
            assert 0.0 <= lo <= k / n + 1e-12 and k / n - 1e-12 <= hi <= 1.0, (k, n, lo, hi)


def test_wilson_interval_refuses_impossible_counts():
    for k, n in ((1, 0), (-1, 5), (6, 5)):
        with pytest.raises(ValueError, match="successes"):
            wilson_interval(k, n)


def test_success_counts_only_runs_with_a_verdict():
    rate = success([True, False, None, True, True])
    assert rate is not None and (rate.runs, rate.docked, rate.rate) == (4, 3, 0.75)
    assert (rate.low, rate.high) == wilson_interval(3, 4)
    assert success([None, None]) is None and success([]) is None


def test_envelope_of_linear_series_is_their_percentiles():
    """Runs e_c(t) = c (1 + t), c = 1..100, sampled at times of their own (41 or 23 over 10 s): linear
    between samples, so the envelope at any common time is numpy's percentile of c times (1 + t)."""
    c = np.arange(1.0, 101.0)
    times = {0: np.linspace(0.0, 10.0, 41), 1: np.linspace(0.0, 10.0, 23)}
    band = envelope([(10.0, k * (1 + times[int(k) % 2])) for k in c], size=57)
    assert band is not None and band.t.size == 57
    scale = 1 + band.t
    for q, values in zip((5, 50, 95), (band.p5, band.p50, band.p95)):
        np.testing.assert_allclose(values, np.percentile(c, q) * scale, rtol=1e-12, err_msg=f"p{q}")
    assert band.t[0] == 0.0 and band.t[-1] == 10.0 and (band.runs == 100).all()


def test_envelope_of_runs_on_the_same_times_is_on_those_times():
    own = np.linspace(0.0, 21.0, 200)
    band = envelope([(21.0, k * np.ones(200)) for k in (1.0, 2.0, 3.0)], size=57)
    assert band is not None
    np.testing.assert_array_equal(band.t, own)
    np.testing.assert_allclose(band.p50, 2.0)
    np.testing.assert_allclose(band.p5, 1.1)  # numpy's linear percentile of 1, 2, 3 at 5 %: 1 + 0.05 (3 - 1)


def test_envelope_counts_a_short_run_only_while_it_ran():
    """Two runs to 10 s at error 1 and 3, one that stopped at 4 s at error 100: before 4 s the median is
    3, after it the two long runs' median, 2."""
    t = np.linspace(0.0, 10.0, 11)
    band = envelope([(10.0, np.ones(11)), (10.0, 3 * np.ones(11)), (4.0, np.full(5, 100.0))], size=11)
    assert band is not None
    np.testing.assert_array_equal(band.runs, [3] * 5 + [2] * 6)
    np.testing.assert_allclose(band.p50, [3.0] * 5 + [2.0] * 6)
    np.testing.assert_allclose(band.t, t)
    assert envelope([]) is None


def test_envelope_skips_a_run_where_its_error_is_not_finite():
    band = envelope([(2.0, np.array([1.0, np.nan, 1.0])), (2.0, np.array([2.0, 2.0, 2.0]))], size=3)
    assert band is not None
    np.testing.assert_array_equal(band.runs, [2, 1, 2])
    assert band.p50[1] == 2.0


def test_plane_axes_are_right_and_down_of_the_approach():
    """Approaching east (+y in NED), right is south (-x) and down is +z; any axis gives a right-handed
    orthonormal frame (axis, right, down) with right horizontal."""
    east = Station(np.array([2.0, 20.0, -14.0]), np.array([0.0, 1.0, 0.0]))
    right, down = plane_axes(east)
    np.testing.assert_allclose(right, [-1.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(down, [0.0, 0.0, 1.0], atol=1e-15)
    assert plane_offset(east, [1.5, 20.0, -13.8]) == pytest.approx([0.5, 0.2])
    rng = np.random.default_rng(0)
    for axis in [*rng.normal(size=(20, 3)), np.array([0.0, 0.0, 1.0])]:
        axis = axis / np.linalg.norm(axis)
        right, down = plane_axes(Station(np.zeros(3), axis))
        frame = np.vstack([axis, right, down])
        np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(frame) == pytest.approx(1.0) and abs(right[2]) < 1e-12


def test_common_funnel_radius():
    assert common_funnel_radius([0.4, 0.4]) == 0.4
    assert common_funnel_radius([0.4, 0.5]) is None and common_funnel_radius([]) is None


def test_a_verdict_that_flips_under_the_perturbation_is_sensitive():
    verdicts = [True, False, True, None, False, None]
    perturbed = [True, True, False, None, None, True]
    assert sensitivity(verdicts, perturbed) == [False, True, True, None, True, None], (
        "a flip either way is sensitive; a twin without a verdict is a flip; a run without one has nothing to flip"
    )
    with pytest.raises(ValueError):
        sensitivity([True], [True, False])
