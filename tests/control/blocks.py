"""A control block's sample on its own, as the composition calls it (app.control.algorithm1): its
buffer evaluated on the inputs, and its carried state advanced to what the sample returns."""

from typing import Any

import numpy as np
from numpy.typing import NDArray


def step(block: Any, **inputs: NDArray[np.float64]) -> NDArray[np.float64]:
    """The command ``tau`` (6,) of one sample of ``block`` (FTTSMC, SMC) on ``inputs``; each entry of
    its ``state`` takes the sample's ``<name>_next``."""
    out = block.buffer(**inputs)
    for name, array in block.state.items():
        array[:] = out[f"{name}_next"]
    tau: NDArray[np.float64] = out["tau"].copy()
    return tau
