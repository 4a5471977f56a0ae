"""remus-dock on a REMUS 100's propeller and fins (docs/actuators.md, "remus-dock on its fins"): steered
through heading and pitch, it follows the mission within the actuators' limits. Whether it docks is
decided by the rounding (docs/actuators.md measures it), so no test asserts the verdict."""

import numpy as np
import pytest

from app.config.loader import load_config
from app.sim.actuators import ACTUATIONS
from app.simulate import simulate

FINS = ACTUATIONS["remus-fins"]
TOP_SPEED = 2.5  # m/s, a REMUS 100's (docs/actuators.md)
NEAR_THE_PATH = 10.0  # m: the paper's controller on the same fins ends 99.5 m off; the preset within 7 m (measured)


@pytest.mark.slow
@pytest.mark.outcome
def test_remus_dock_fins_follows_the_mission_forward_within_the_fins_limits():
    result = simulate(load_config("remus-dock-fins"))
    cfg, m, log = result.config, result.metrics, result.log
    assert result.status == "succeeded", result.reason
    assert m["final_error_m"] <= NEAR_THE_PATH, f"ends {m['final_error_m']:.1f} m off the path"
    surge = log.x[: log.n, 6]
    assert surge.max() <= TOP_SPEED, f"surge up to {surge.max():.2f} m/s"
    assert surge.min() >= -0.1, f"backs up at {surge.min():.2f} m/s"
    fins = log.act[: log.n, 1 : 1 + len(FINS.fins)]
    assert np.abs(fins).max() <= FINS.delta_max * (1 + 1e-12), "a fin past its angle limit"
    moved = np.abs(np.diff(fins, axis=0)).max()
    assert moved <= FINS.fin_rate * cfg.T * (1 + 1e-12), f"a fin moved {moved:.3e} rad in one sample"
