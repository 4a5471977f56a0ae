"""Control allocation: the generalized force ``tau`` (6,) the controller commands, shared among the
actuators by a weighted least squares within their limits (app.sim.actuators).

``min_v (B v - tau)^T W (B v - tau) + eps sum_i (v_i / s_i)^2  subject to  lower <= v <= upper``: the
efforts ``v`` (n,) whose force ``B v`` comes nearest the command in the weights ``W`` (per axis), among
those the actuators reach by the end of the sample; the small regularisation, relative to each
effort's full scale ``s``, picks one where several give the same force (at rest the fins give
nothing). A box-constrained QP of a few variables, solved by daqp inside the graph, so it runs in
the compiled closed loop (app.control.fused) as in the staged one. Where the command is feasible
the allocation reproduces it to the regularisation (``eps`` relative to the efforts' scales); where
not, the weights decide what is given up.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

EPS = 1e-6  # the regularisation's weight, relative to the efforts' full scales


def allocate(
    B: ca.MX, tau: ca.MX, lower: ca.MX, upper: ca.MX, weights: NDArray[np.float64], scale: NDArray[np.float64]
) -> ca.MX:
    """The efforts (n,) of the weighted least squares above for the effectiveness ``B`` (6, n), the
    command ``tau`` (6,) and the box ``[lower, upper]`` (n,), ``weights`` (6,) and ``scale`` (n,);
    daqp's point clipped into the box (it is there to the solver's tolerance)."""
    n = B.shape[1]
    W = ca.DM(np.diag(weights))
    H = 2 * (ca.mtimes([B.T, W, B]) + ca.DM(np.diag(EPS / scale**2)))
    g = -2 * ca.mtimes([B.T, W, tau])
    qp = ca.conic(
        "allocation_qp",
        "daqp",
        {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity(0, n)},
        {"error_on_fail": False, "print_problem": False},
    )
    sol = qp(h=H, g=g, a=ca.MX(0, n), lba=ca.MX(0, 1), uba=ca.MX(0, 1), lbx=lower, ubx=upper)
    return ca.fmin(ca.fmax(sol["x"], lower), upper)
