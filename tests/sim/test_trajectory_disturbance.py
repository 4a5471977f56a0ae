import numpy as np

from app.config.schema import DisturbanceConfig, TrajectoryConfig
from app.sim.disturbance import disturbance_series
from app.sim.trajectory import desired_positions


def test_eq54_disturbance_at_defaults():
    t = np.linspace(0, 10, 101)
    d = disturbance_series(DisturbanceConfig(), t)
    expected = 10 * np.column_stack(
        [
            np.sin(t),
            np.cos(t),
            np.sin(t + np.pi / 3),
            np.cos(t + np.pi / 3),
            np.sin(t + np.pi / 6),
            np.cos(t + np.pi / 6),
        ]
    )
    assert np.allclose(d, expected)
    assert np.allclose(disturbance_series(DisturbanceConfig(amplitude=20.0), t), 2 * expected)


def test_spiral_eq55():
    t = np.array([0.0, 1.0, 2.5])
    p = desired_positions(TrajectoryConfig(kind="spiral"), t)
    assert np.allclose(p, np.column_stack([10 * np.sin(t), 10 * np.cos(t) - 10, -t]))


def test_search_dock_is_continuous_and_literal_jumps():
    t = np.array([13.99, 14.0, 14.01, 20.0])
    default = desired_positions(TrajectoryConfig(kind="search-dock"), t)
    literal = desired_positions(TrajectoryConfig(kind="search-dock-literal"), t)
    x_end = 10 * np.exp(-1.4) * np.sin(14.0)
    assert np.allclose(default[1:, 0], x_end), "the docking line must start where the search path ends"
    assert abs(default[1, 0] - default[0, 0]) < 0.05
    assert np.allclose(literal[1:, 0], 14.0) and np.allclose(literal[:, 2][1:], -14.0)
    assert np.allclose(default[:, 1], t), "y_d = t in both phases (Eqs. 56-57)"
