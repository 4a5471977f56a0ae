"""Units at the user's edge, read in one place for every entry point (CLI, REST, forms, files).

An angle field takes radians (a number) or a string with its unit: ``"3deg"``, ``"0.05rad"``,
``"0.05"``. The config validation itself reads them (see :data:`Angle`), so ``--set
constraints.docking.roll_max=2deg``, ``{"constraints.docking.roll_max": "2deg"}`` in a REST body,
a YAML file and the dashboard's form all mean the same radians.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any

from pydantic import BeforeValidator

_ANGLE = re.compile(r"^\s*(?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(?P<unit>deg|rad)?\s*$")


def angle(value: Any) -> Any:
    """Radians from ``value``: a string ``"<number>deg"`` or ``"<number>[rad]"``; anything else is
    left to the field's own validation (a number passes, a wrong type is refused there)."""
    if not isinstance(value, str):
        return value
    match = _ANGLE.match(value)
    if match is None:
        raise ValueError(f"not an angle: {value!r} (give radians, or degrees as '3deg')")
    number = float(match["number"])
    return math.radians(number) if match["unit"] == "deg" else number


Angle = Annotated[float, BeforeValidator(angle)]  # rad; "3deg" accepted
