"""What the process's environment sets for its runs: ``UUV_PERTURB``.

``UUV_PERTURB=1e-9`` (metres) is the default of ``initial.perturbation`` (app.config.schema) in this
process: every config that does not give the field itself (a preset, a file, a request, a record
made before the field existed) takes it, so every run of a test suite starts 1e-9 m off its pose,
a stand-in for another CPU's rounding. The config holds the value, so a run's record says it and
repeats the run anywhere; a record that gives the field keeps its own value (running a stored
record again under ``UUV_PERTURB`` sets nothing and adds nothing). Read once, when the schema is
imported; unset or empty, the default is 0 and every run is as it was.
"""

from __future__ import annotations

import math
import os

PERTURB = "UUV_PERTURB"
PERTURBATION_MAX = 1e-3  # m: initial.perturbation's bound, a perturbation, not a new start


class EnvironmentValueError(ValueError):
    """An environment variable this process reads holds a value it cannot take."""


def perturbation() -> float:
    """``UUV_PERTURB`` in metres (0 when unset or empty); :class:`EnvironmentValueError` naming it
    when it is not a number in ``[0, PERTURBATION_MAX]``."""
    text = os.environ.get(PERTURB, "").strip()
    if not text:
        return 0.0
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0.0 <= value <= PERTURBATION_MAX:  # NaN fails too
        raise EnvironmentValueError(
            f"{PERTURB}={text!r}: must be a number of metres from 0 to {PERTURBATION_MAX:g} "
            "(initial.perturbation's default for every run of this process; unset it for none)"
        )
    return value
