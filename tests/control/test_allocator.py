import numpy as np

from app.control.allocator import hmpc_weight


def test_weight_profile_eq29():
    k_T1, k_T2 = 1400, 1600
    w = np.array([hmpc_weight(k, k_T1, k_T2) for k in range(1300, 1700)])
    assert np.all(w[:100] == 0.0) and np.all(w[300:] == 1.0)
    assert np.all(np.diff(w) >= 0), "w_H must not decrease"
    assert hmpc_weight(1500, k_T1, k_T2) == 0.5, "smoothstep is 1/2 at the midpoint"
    x = 0.25
    assert np.isclose(hmpc_weight(1450, k_T1, k_T2), 3 * x**2 - 2 * x**3)
    assert np.max(np.abs(np.diff(w))) < 1.6 / (k_T2 - k_T1), "smooth: the slope peaks at 1.5 / (k_T2 - k_T1)"


def test_equal_switch_times_are_a_step():
    assert hmpc_weight(1499, 1500, 1500) == 0.0
    assert hmpc_weight(1500, 1500, 1500) == 1.0
    assert hmpc_weight(10_000, 1500, 1500) == 1.0
