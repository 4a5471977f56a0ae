"""Weight allocator of the PMPC (Eqs. 29-31) and the phase of each sample, with its trigger.

``allocator.trigger = time``: the transition runs from ``k_T1`` to ``k_T2``. ``range``: it starts at
the first sample whose navigated distance to the docking station is at most
``allocator.signal_range`` (paper section 2) and keeps the prescribed ``k_T2 - k_T1`` samples
(Eq. 31). Once fired, the trigger's sample is carried from sample to sample (``k_T1``, +inf until
then). One CasADi function of a sample, composed in app.control.algorithm1 and evaluated on
numbers or inside the native batches alike.
"""

from __future__ import annotations

import math

import casadi as ca

from app.config.schema import RunConfig
from app.sim.buffered import BufferedBlock
from app.sim.compiled import compiled, shape_key
from app.sim.dock import station

PARAMETERS = ("range_trigger", "k_T1_set", "k_T2_set", "signal_range", "station")


def allocator_function() -> ca.Function:
    """``(k, k_T1, position, range_trigger, k_T1_set, k_T2_set, signal_range, station) -> (w_H, k_T1_next,
    phase, distance, triggered)`` at sample ``k``: ``w_H`` of Eq. 29 (0 before ``k_T1``, the smoothstep
    ``3x^2 - 2x^3`` of Eq. 30 in between, 1 from ``k_T2`` on; ``k_T1 = k_T2`` is a step switch), the
    phase (app.sim.phases.Phase), the distance of ``position`` (3,) to the station, whether the range
    trigger fired at this sample. ``k_T1`` carries the range trigger's sample (+inf before)."""
    k, k_T1_prev, position = ca.SX.sym("k"), ca.SX.sym("k_T1"), ca.SX.sym("position", 3)
    range_trigger, k_T1_set, k_T2_set = ca.SX.sym("range_trigger"), ca.SX.sym("k_T1_set"), ca.SX.sym("k_T2_set")
    signal_range, station_at = ca.SX.sym("signal_range"), ca.SX.sym("station", 3)
    distance = ca.norm_2(position - station_at)
    fired_before = k_T1_prev <= k
    entered = ca.logic_and(ca.logic_not(fired_before), distance <= signal_range)
    k_fired = ca.if_else(fired_before, k_T1_prev, ca.if_else(entered, k, math.inf))
    k_T1 = ca.if_else(range_trigger, k_fired, k_T1_set)
    k_T2 = ca.if_else(range_trigger, k_T1 + (k_T2_set - k_T1_set), k_T2_set)
    x = (k - k_T1) / ca.fmax(k_T2 - k_T1, 1)
    w_H = ca.if_else(k < k_T1, 0, ca.if_else(k >= k_T2, 1, 3 * x**2 - 2 * x**3))
    phase = ca.if_else(k < k_T1, 0, ca.if_else(k < k_T2, 1, 2))
    triggered = ca.logic_and(range_trigger, entered)
    names_in = ["k", "k_T1", "position", *PARAMETERS]
    inputs = [k, k_T1_prev, position, range_trigger, k_T1_set, k_T2_set, signal_range, station_at]
    names_out = ["w_H", "k_T1_next", "phase", "distance", "triggered"]
    return ca.Function("allocator", inputs, [w_H, k_T1, phase, distance, triggered], names_in, names_out)


def allocator_step() -> ca.Function:
    """:func:`allocator_function` compiled, built only when its library is missing (kept in app.sim.cache)."""
    return compiled("allocator", allocator_function, shape_key(("app.control.allocator",)))


class WeightAllocator(BufferedBlock):
    """The allocator's sample function with its buffers, its parameters (read in place, so a live edit
    of the switching samples or the signal range applies from the next sample) and its carried trigger."""

    PARAMETERS = PARAMETERS
    STATE = ("k_T1",)  # the range trigger's sample, +inf until it fires

    def __init__(self, cfg: RunConfig) -> None:
        super().__init__(allocator_step())
        self.buffer.inputs["k_T1"][:] = math.inf
        self.configure(cfg)

    def configure(self, cfg: RunConfig) -> None:
        a, inputs = cfg.allocator, self.buffer.inputs
        inputs["range_trigger"][:] = a.trigger == "range"
        inputs["k_T1_set"][:], inputs["k_T2_set"][:] = a.k_T1, a.k_T2
        inputs["signal_range"][:] = a.signal_range
        s = station(cfg)
        inputs["station"][:] = s.position if s is not None else math.nan
