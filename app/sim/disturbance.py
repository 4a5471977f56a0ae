"""Ocean disturbance tau_d (Eq. 54) sampled at the control instants."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from app.config.schema import DisturbanceConfig
from app.sim import libm


def disturbance_series(cfg: DisturbanceConfig, t: NDArray[np.float64]) -> NDArray[np.float64]:
    """``tau_d(t_k)`` for each sample, (N, 6): ``A_i sin(w t + phase_i)`` (Eq. 54 at the defaults).

    The plant holds each sample over ``[t_k, t_k + T)``, so this array is exactly what acted.
    """
    if cfg.kind == "none":
        return np.zeros((t.size, 6))
    amplitude = np.asarray(cfg.amplitude, dtype=np.float64)
    phases = np.asarray(cfg.phases, dtype=np.float64)
    series: NDArray[np.float64] = amplitude * libm.sin(cfg.frequency * t[:, None] + phases)
    return series
