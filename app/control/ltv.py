"""The LTV reading of the kinematic prediction (SPEC section 3b, beyond the paper).

Velocities over the horizon are exact and affine in the increments (Eq. 20 with ``u = 0`` past
``Nc``): ``nu_i = nu_prev + sum_{l <= min(i, Nc-1)} u_l``. Poses are rolled out with ``J``
re-evaluated at each predicted pose, ``eta_{i+1} = eta_i + T J(eta_i) nu_i`` (Eq. 1 sampled as in
Eq. 21), around the nominal increments ``Ubar`` (the previous solution shifted, Remark 6) and
linearised there, Gauss-Newton style: ``eta_{i+1}(U) ~ eta_{i+1}(Ubar) + S_{i+1} (U - Ubar)``.

The sensitivities follow one horizon sample at a time,
``S_{i+1} = S_i + T d(J nu)/d eta S_i + T J(eta_i) d nu_i / dU``, in one small per-sample
function folded over the horizon (``mapaccum``), which also accumulates the Gauss-Newton
Hessian and gradient of the weighted pose cost: the generated code stays a few thousand
operations and compiles in seconds, where differentiating the whole rolled-out prediction does
not. The term ``d(J nu)/d eta`` is what lets the angular increments move the predicted
positions: the MPC can turn the vehicle instead of crabbing.

Structure used for speed: the attitude depends only on the angular increments (``J2`` depends on
the attitude alone, Eq. 5), so ``S`` is kept as ``S_pos`` (3, 6 Nc) and ``S_ang`` (3, 3 Nc) over the
angular columns only; the symmetric Hessian is built one triangle at a time.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.sim.model import J1, J2


def increment_masks(Np: int, Nc: int) -> NDArray[np.float64]:
    """``mask[l, i] = 1`` when the increment ``u_l`` is part of the velocity ``nu_i``, (Nc, Np)."""
    i = np.arange(Np)[None, :]
    return (np.arange(Nc)[:, None] <= np.minimum(i, Nc - 1)).astype(float)


def angular_columns(Nc: int) -> list[int]:
    """Columns of ``vec(U)`` that hold angular increments ``p, q, r``."""
    return [6 * l + a for l in range(Nc) for a in (3, 4, 5)]


def upper_index(n: int) -> list[tuple[int, int]]:
    """``(row, column)`` of the upper triangle of an (n, n) matrix, in the order it is stored."""
    return [(a, b) for a in range(n) for b in range(a, n)]


def full_from_upper(n: int) -> NDArray[np.int64]:
    """Index into the upper-triangle vector for every entry of the full (n, n) matrix, column-major."""
    position = {ab: k for k, ab in enumerate(upper_index(n))}
    return np.array([position[min(a, b), max(a, b)] for b in range(n) for a in range(n)])


def _upper_quadratic(S: ca.SX, w: ca.SX) -> ca.SX:
    """The upper triangle of ``S' diag(w) S`` (half the operations of the full product)."""
    WS = S * ca.repmat(w, 1, S.shape[1])
    return ca.vertcat(*[ca.dot(S[:, a], WS[:, b]) for a, b in upper_index(S.shape[1])])


@cache
def sample_function(T: float, Nc: int, mask: tuple[float, ...]) -> ca.Function:
    """One horizon sample of the linearised rollout and of the Gauss-Newton cost.

    ``mask`` (Nc,) says which increments make up this sample's velocity ``nu_i`` (all of them
    from sample ``Nc - 1`` on); it is built in, so that its zeros and ones cost nothing.
    Accumulated: pose ``eta_i`` (6,), ``S_pos`` (3, 6 Nc), ``S_ang`` (3, 3 Nc), the upper triangle
    ``H`` of the Hessian and the gradient ``g`` (6 Nc,) of ``sum_i ||eta_{i+1}(U) - target_i||^2_W``.
    Per sample: the reference position ``p_d`` (3,) and path tangent ``d`` (3,). Shared:
    ``nu_prev`` (6,), ``Ubar`` (6 Nc,), ``W`` (6,) = ``[Q, roll_weight, heading_weight x 2]``.
    Also out: the rows of ``z, roll, pitch`` in ``vec(U)`` (3, 6 Nc) and their offsets (3,).
    """
    n_u = 6 * Nc
    upper = upper_index(n_u)
    eta, S_pos, S_ang = ca.SX.sym("eta", 6), ca.SX.sym("S_pos", 3, n_u), ca.SX.sym("S_ang", 3, 3 * Nc)
    H, g = ca.SX.sym("H", len(upper)), ca.SX.sym("g", n_u)
    p_d, d = ca.SX.sym("p_d", 3), ca.SX.sym("d", 3)
    nu_prev, U_bar, W = ca.SX.sym("nu_prev", 6), ca.SX.sym("Ubar", n_u), ca.SX.sym("W", 6)
    m = np.asarray(mask, dtype=float)

    nu = nu_prev + ca.mtimes(ca.reshape(U_bar, 6, Nc), ca.DM(m))
    J1k, J2k = J1(eta), J2(eta)
    v_dot, a_dot = ca.mtimes(J1k, nu[:3]), ca.mtimes(J2k, nu[3:])  # Eq. 1 in its two blocks
    ang = angular_columns(Nc)
    lin = [c for c in range(n_u) if c not in ang]
    E = ca.DM(np.kron(m[None, :], np.eye(3)))  # d v_i / d U_lin and d omega_i / d U_ang, (3, 3 Nc)

    eta_next = eta + T * ca.vertcat(v_dot, a_dot)
    dv = ca.mtimes(ca.jacobian(v_dot, eta)[:, 3:], S_ang)  # the turn: attitude moves the positions
    S_pos_next = S_pos + T * (_embed(dv, ang, n_u) + _embed(ca.mtimes(J1k, E), lin, n_u))
    S_ang_next = S_ang + T * (ca.mtimes(ca.jacobian(a_dot, eta)[:, 3:], S_ang) + ca.mtimes(J2k, E))

    offset_pos = eta_next[:3] - ca.mtimes(S_pos_next, U_bar)
    offset_ang = eta_next[3:] - ca.mtimes(S_ang_next, U_bar[ang])
    psi_bar = eta_next[5]
    heading = ca.atan2(d[1], d[0])
    target_ang = ca.vertcat(
        0.0,  # roll
        ca.atan2(-d[2], ca.sqrt(d[0] ** 2 + d[1] ** 2)),  # pitch of the tangent, nose up positive (Eq. 4)
        psi_bar + ca.atan2(ca.sin(heading - psi_bar), ca.cos(heading - psi_bar)),  # unwrapped near psi_bar
    )
    W2 = 2 * W
    H_terms = [H[k] + q for k, q in enumerate(ca.vertsplit(_upper_quadratic(S_pos_next, W2[:3])))]
    position = {ab: k for k, ab in enumerate(upper)}
    for (a, b), q in zip(upper_index(3 * Nc), ca.vertsplit(_upper_quadratic(S_ang_next, W2[3:])), strict=True):
        H_terms[position[ang[a], ang[b]]] += q
    g_ang = _embed(ca.mtimes(S_ang_next.T, W2[3:] * (offset_ang - target_ang)).T, ang, n_u).T
    g_next = g + ca.mtimes(S_pos_next.T, W2[:3] * (offset_pos - p_d)) + g_ang
    S_ang_full = _embed(S_ang_next, ang, n_u)
    rows = ca.vertcat(S_pos_next[2, :], S_ang_full[0, :], S_ang_full[1, :])
    offsets = ca.vertcat(offset_pos[2], offset_ang[0], offset_ang[1])
    return ca.Function(
        "ltv_sample",
        [eta, S_pos, S_ang, H, g, p_d, d, nu_prev, U_bar, W],
        [eta_next, S_pos_next, S_ang_next, ca.vertcat(*H_terms), g_next, rows, offsets],
        ["eta", "S_pos", "S_ang", "H", "g", "p_d", "d", "nu_prev", "Ubar", "W"],
        ["eta_next", "S_pos_next", "S_ang_next", "H_next", "g_next", "rows", "offsets"],
    )


def _embed(block: ca.SX, columns: list[int], n: int) -> ca.SX:
    """``block`` (m, len(columns)) placed in the given columns of an (m, n) zero matrix."""
    out = ca.SX.zeros(block.shape[0], n)
    for j, c in enumerate(columns):
        out[:, c] = block[:, j]
    return out


def path_tangents(p_ref: ca.MX) -> ca.MX:
    """``p_d(k+i+1) - p_d(k+i)`` per horizon sample (3, Np), extrapolated linearly past the end."""
    Np = p_ref.shape[1]
    if Np == 1:
        return ca.MX.zeros(3, 1)
    last = 2 * p_ref[:, Np - 1] - p_ref[:, Np - 2]
    return ca.horzcat(p_ref[:, 1:], last) - p_ref


@dataclass(frozen=True)
class Rollout:
    """The linearised prediction of one step, as MX expressions (see :func:`rollout`)."""

    poses: ca.MX  # (6, Np): eta(k+i|k) at the nominal, i = 1..Np
    S_pos: list[ca.MX]  # per sample, (3, 6 Nc): d p(k+i|k) / d vec(U)
    S_ang: list[ca.MX]  # per sample, (3, 3 Nc): d attitude(k+i|k) / d (angular increments)
    H: ca.MX  # (6 Nc, 6 Nc): Gauss-Newton Hessian of the weighted pose cost
    g: ca.MX  # (6 Nc,): its gradient at U = 0 of the linearised cost
    rows: ca.MX  # (3, 6 Nc Np): per sample, the rows of z, roll and pitch in vec(U)
    offsets: ca.MX  # (3, Np): their affine parts


def rollout(
    eta: ca.MX,
    nu_prev: ca.MX,
    U_bar: ca.MX,
    p_ref: ca.MX,
    W: ca.MX,
    T: float,
    Np: int,
    Nc: int,
    drift: ca.MX | None = None,
) -> Rollout:
    """The sample function over the horizon: the first ``Nc - 1`` samples one by one (their
    velocities use fewer increments), the rest folded with ``mapaccum``. ``U_bar`` (6 Nc,). The
    attitude targets follow the path tangents less ``drift`` (3,: the water's displacement over a
    sample, ``pmpc.heading_reference = water``), the direction of the path through the water."""
    n_u = 6 * Nc
    masks = increment_masks(Np, Nc)
    state = [eta, ca.MX.zeros(3, n_u), ca.MX.zeros(3, 3 * Nc), ca.MX.zeros(n_u * (n_u + 1) // 2), ca.MX.zeros(n_u)]
    tangents = path_tangents(p_ref) if drift is None else path_tangents(p_ref) - ca.repmat(drift, 1, Np)
    head = min(Nc - 1, Np)
    stacked: list[list[ca.MX]] = [[] for _ in range(7)]
    for i in range(head):
        out = sample_function(T, Nc, tuple(masks[:, i]))(*state, p_ref[:, i], tangents[:, i], nu_prev, U_bar, W)
        state = list(out[:5])
        for column, value in zip(stacked, out, strict=True):
            column.append(value)
    if Np > head:
        fold = sample_function(T, Nc, (1.0,) * Nc).mapaccum(
            "ltv_rollout", Np - head, [0, 1, 2, 3, 4], [0, 1, 2, 3, 4], {}
        )
        out = fold(*state, p_ref[:, head:], tangents[:, head:], nu_prev, U_bar, W)
        for column, value in zip(stacked, out, strict=True):
            column.append(value)
    poses, S_pos, S_ang, H, g, rows, offsets = (ca.horzcat(*column) for column in stacked)
    H_upper = H[:, -1]
    return Rollout(
        poses=poses,
        S_pos=ca.horzsplit(S_pos, n_u),
        S_ang=ca.horzsplit(S_ang, 3 * Nc),
        H=ca.reshape(H_upper[full_from_upper(n_u).tolist()], n_u, n_u),
        g=g[:, -1],
        rows=rows,
        offsets=offsets,
    )
