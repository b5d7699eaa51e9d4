"""A local quadratic model of Eq. (1) in the controller's state, for PILQR's LQR step.

Eq. (1) sums edge norms ‖r_ij‖, with r_ij = (v^E_i − v^E_j) − (v^R_i − v^R_j) linear in the state x
(the robot's end-effector and anchor vertices are entries of x, Sec. III-C). A norm has no curvature
along r and a kink at 0, so, as gps does for its l1/l2 cost terms, each norm is smoothed to
ρ(r) = sqrt(‖r‖² + α) (α in m²; ρ → ‖r‖ as α → 0) and expanded to second order around x0:

    ρ(x) ≈ ρ0 + gᵀ (x − x0) + ½ (x − x0)ᵀ H (x − x0),   g = −Dᵀ r0 / ρ0,   H = Dᵀ (I − r0 r0ᵀ / ρ0²) D / ρ0

where D maps x to the robot edge vector v^R_i − v^R_j. H is positive semi-definite.
"""

from __future__ import annotations

import numpy as np


def _edge_rows(dim: int, ee: slice, anchor: slice, j: int) -> np.ndarray:
    """D [3, dim]: the state's robot edge vector ee - anchor_j."""
    D = np.zeros((3, dim))
    D[:, ee] = np.eye(3)
    D[:, anchor.start + 3 * j : anchor.start + 3 * j + 3] -= np.eye(3)
    return D


def _add_edge(
    r: np.ndarray,
    D: np.ndarray,
    scale: np.ndarray,
    alpha: float,
    value: np.ndarray,
    grad: np.ndarray,
    hess: np.ndarray,
) -> None:
    """Add one edge's smoothed norm, scale_t sqrt(‖r_t‖² + α), to value, gradient and Hessian in place
    (r [T, 3] the residual at x0, D [3, dX] how x moves the robot's edge vector)."""
    rho = np.sqrt(np.sum(r**2, axis=1) + alpha)
    value += scale * rho
    grad -= (scale / rho)[:, None] * (r @ D)
    inner = np.eye(3)[None] - r[:, :, None] * r[:, None, :] / rho[:, None, None] ** 2
    hess += (scale / rho)[:, None, None] * np.einsum("ai,tab,bj->tij", D, inner, D)


def graph_cost_expansion(
    x0: np.ndarray,
    ee: slice,
    anchors: slice,
    demo_ee: np.ndarray,
    demo_anchors: np.ndarray,
    weights: np.ndarray | None = None,
    flags: np.ndarray | None = None,
    alpha: float = 1e-6,
    demo_fixed: np.ndarray | None = None,
    robot_fixed: np.ndarray | None = None,
    fixed_weights: np.ndarray | None = None,
    fixed_flags: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value, gradient and Hessian in x of the smoothed Eq. (1) along a trajectory, one end-effector vertex.

    Args:
        x0: states [T, dX] to expand around; ``ee`` (3 entries) and ``anchors`` (3 n_b entries) are
            where the robot's end-effector and anchor vertices sit in x (board frame, metres).
        demo_ee: the demonstration's end-effector vertex per step [T, 3]; demo_anchors: [T, n_b, 3].
        weights: w_j [n_b] (default ones). flags: F_j bool [T, n_b] (default all True).
        alpha: smoothing (m²), > 0.
        demo_fixed, robot_fixed: [T, m, 3], the board vertices that are not entries of x (Eq. (1) sums
            over every board vertex; the state holds only the anchors): the robot's are held at these
            positions, so their edges depend on x through the end-effector vertex alone.
        fixed_weights [m] and fixed_flags bool [T, m]: their w_j and F_j (default ones / all True).

    Returns:
        value [T], gradient [T, dX], Hessian [T, dX, dX] of Σ_j w_j F_j sqrt(‖r_j‖² + α).
    """
    x0 = np.asarray(x0, dtype=np.float64)
    T, dim = x0.shape
    demo_ee, demo_anchors = np.asarray(demo_ee, np.float64), np.asarray(demo_anchors, np.float64)
    n_b = demo_anchors.shape[1]
    if (
        demo_ee.shape != (T, 3)
        or demo_anchors.shape != (T, n_b, 3)
        or anchors.stop - anchors.start != 3 * n_b
    ):
        raise ValueError(
            f"demo_ee {demo_ee.shape} must be ({T}, 3) and demo_anchors {demo_anchors.shape} "
            f"({T}, n_b, 3) with the {anchors.stop - anchors.start} anchor entries of x = 3 n_b"
        )
    if not alpha > 0:
        raise ValueError(f"alpha={alpha} must be > 0 (m²)")
    w = np.ones(n_b) if weights is None else np.asarray(weights, np.float64)
    F = np.ones((T, n_b), bool) if flags is None else np.broadcast_to(np.asarray(flags, bool), (T, n_b))
    value, grad, hess = np.zeros(T), np.zeros((T, dim)), np.zeros((T, dim, dim))
    for j in range(n_b):
        D = _edge_rows(dim, ee, anchors, j)
        _add_edge((demo_ee - demo_anchors[:, j]) - x0 @ D.T, D, w[j] * F[:, j], alpha, value, grad, hess)
    if demo_fixed is None and robot_fixed is None:
        return value, grad, hess
    demo_fixed, robot_fixed = np.asarray(demo_fixed, np.float64), np.asarray(robot_fixed, np.float64)
    m = demo_fixed.shape[1] if demo_fixed.ndim == 3 else -1
    if demo_fixed.shape != (T, m, 3) or robot_fixed.shape != (T, m, 3):
        raise ValueError(
            f"demo_fixed {demo_fixed.shape} and robot_fixed {robot_fixed.shape} must both be ({T}, m, 3)"
        )
    w = np.ones(m) if fixed_weights is None else np.asarray(fixed_weights, np.float64)
    F = (
        np.ones((T, m), bool)
        if fixed_flags is None
        else np.broadcast_to(np.asarray(fixed_flags, bool), (T, m))
    )
    D = np.zeros((3, dim))
    D[:, ee] = np.eye(3)
    for j in range(m):
        _add_edge(
            (demo_ee - demo_fixed[:, j] + robot_fixed[:, j]) - x0 @ D.T,
            D,
            w[j] * F[:, j],
            alpha,
            value,
            grad,
            hess,
        )
    return value, grad, hess


def quadratic_model(
    x0: np.ndarray, value: np.ndarray, grad: np.ndarray, hess: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(C, c, cc) with l(x) = cc + ½ xᵀ C x + xᵀ c equal to the expansion around x0 (per step)."""
    c = grad - np.einsum("tij,tj->ti", hess, x0)
    cc = value - np.einsum("ti,ti->t", grad, x0) + 0.5 * np.einsum("ti,tij,tj->t", x0, hess, x0)
    return hess, c, cc
