"""A monotonic clock inside CasADi graphs, to time a solve within a native batch (app.control.fused).

``clock(x) -> (t, x)``: the time in seconds (``CLOCK_MONOTONIC``) and its input passed through.
Threading a value through it orders the reading in the graph: a solver fed the passed-through
value runs after the first reading, and a reading fed the solver's output runs after the solve.
CasADi cannot express a clock; it is a few lines of C in CasADi's external-function API, compiled
and linked like any other library (app.sim.compiled).
"""

from __future__ import annotations

import casadi as ca

from app.sim.compiled import compiled_source

NAME = "uuv_clock"
SOURCE = f"""\
#include <time.h>
typedef long long int casadi_int;
typedef double casadi_real;
static const casadi_int scalar[5] = {{1, 1, 0, 1, 0}}; /* 1x1 dense: rows, columns, column starts, row */

int {NAME}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {{
  struct timespec now;
  clock_gettime(CLOCK_MONOTONIC, &now);
  if (res[0]) res[0][0] = (casadi_real)now.tv_sec + 1e-9 * (casadi_real)now.tv_nsec;
  if (res[1]) res[1][0] = arg[0] ? arg[0][0] : 0;
  return 0;
}}
casadi_int {NAME}_n_in(void) {{ return 1; }}
casadi_int {NAME}_n_out(void) {{ return 2; }}
const casadi_int* {NAME}_sparsity_in(casadi_int i) {{ return i == 0 ? scalar : 0; }}
const casadi_int* {NAME}_sparsity_out(casadi_int i) {{ return i < 2 ? scalar : 0; }}
int {NAME}_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, casadi_int* sz_w) {{
  if (sz_arg) *sz_arg = 1;
  if (sz_res) *sz_res = 2;
  if (sz_iw) *sz_iw = 0;
  if (sz_w) *sz_w = 0;
  return 0;
}}
"""


def native_clock() -> ca.Function | None:
    """The clock, or None where nothing can be compiled (see :func:`app.sim.compiled.can_compile`)."""
    return compiled_source(NAME, SOURCE)
