"""Fresh solver memory for every run: a run repeats to the bit whatever ran before it in the process.

CasADi keeps what a function carries from call to call in memory objects pooled per Function: a
buffer (app.sim.buffered) checks one out for its life, a graph checks its nested functions' out for
each call, and a memory given back is handed to the next caller as it was left (nothing resets one;
they are freed with their Function). Solvers leave there what decides their next solve: qpOASES
hot starts from the working set it last saw (CasADi's interface initialises a memory on its first
solve and hot starts after), OSQP keeps its workspace (its iterate, its adapted step size). The
process's cache (app.sim.cache) keeps the solvers from run to run, so a run in a service worker, a
study's process or a test would start from whatever the runs before it left.

So a function that holds solver memory is made :func:`renewable`, and within :func:`run_memory` (a
run's setup in app.simulate.simulate) a buffer of it evaluates the run's own instance, made once
per run and shared by all the run's buffers of that function, as all a fresh process's buffers
share the function itself: the sub-problems that share a solver share its memory as in a first
run, and the instances end with the run. Graphs are still built and keyed on the cached function
(a buffer's ``fn``); one that must run on the run's solvers is built from its buffers'
``evaluates`` (app.control.fused: the batch in the virtual machine, with its qpOASES backup). A
buffer made within :func:`run_memory` of a function that embeds a solver but is not renewable is
refused: no solver memory outlives its run unnoticed.

An instance is ``build()`` where given (the QP solvers: CasADi 3.8's qpOASES deserialiser drops
``printLevel``, and a copy would print every iteration), else a copy deserialised from the
function's serialization (ipopt's). daqp carries nothing between solves (each one zeroes its
working set and sets up and frees its workspace), nor does ipopt (CasADi runs ``OptimizeTNLP``,
which builds its algorithm anew): both are renewed all the same, and the native batches' generated
code, whose static pools hold daqp's memories only, needs nothing. Cost per run (2-core AMD EPYC,
load average 5): 8-12 ms for a PMPC's three QP solver functions, 75 ms for ipopt's, 0.5 s for the
``mpc`` baseline's NLP (docs/speed.md).
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from functools import partial

import casadi as ca

SOLVERS = ("Conic", "Nlpsol")  # CasADi's classes whose plugins keep solver state in their memory
Build = Callable[[], ca.Function]
# How to make a run's own instance of each renewable function (never holding the function itself)
_RENEW: weakref.WeakKeyDictionary[ca.Function, Build] = weakref.WeakKeyDictionary()
_EMBEDS: weakref.WeakKeyDictionary[ca.Function, bool] = weakref.WeakKeyDictionary()  # embeds a solver
# The run's instances by the function they stand for (its node's hash; the function is kept beside
# its instance, so the hash names it for the whole run); None outside a run's setup.
_RUN: ContextVar[dict[int, tuple[ca.Function, ca.Function]] | None] = ContextVar("run_memory", default=None)


def renewable(fn: ca.Function, build: Build | None = None) -> ca.Function:
    """``fn``, whose buffers evaluate an instance of their run's own: ``build()`` (the same function
    made anew; it must not hold ``fn``) or a copy deserialised from ``fn``."""
    if build is None:
        serialized = fn.serialize()
        build = partial(ca.Function.deserialize, serialized)
    _RENEW[fn] = build
    return fn


@contextmanager
def run_memory() -> Iterator[None]:
    """A run's setup: the buffers made within evaluate the run's own instances of renewable functions."""
    token = _RUN.set({})
    try:
        yield
    finally:
        _RUN.reset(token)


def evaluated(fn: ca.Function) -> ca.Function:
    """What a buffer of ``fn`` evaluates: within :func:`run_memory`, the run's instance of a
    renewable ``fn``; ``fn`` itself otherwise. Raises for ``fn`` embedding a solver that is not renewable."""
    instances = _RUN.get()
    if instances is None:
        return fn
    build = _RENEW.get(fn)
    if build is None:
        if fn not in _EMBEDS:
            _EMBEDS[fn] = any(f.is_a(kind, True) for f in (fn, *fn.find_functions()) for kind in SOLVERS)
        if _EMBEDS[fn]:
            raise RuntimeError(f"{fn.name()} embeds a solver but is not renewable: its memory would outlive the run")
        return fn
    if hash(fn) not in instances:
        instances[hash(fn)] = (fn, build())
    return instances[hash(fn)][1]
