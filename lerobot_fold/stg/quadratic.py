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


def _finite(name: str, value, shape: str, ndim: int) -> np.ndarray:
    """``value`` as float64 with ``ndim`` axes and no NaN or inf; ``ValueError`` naming it otherwise."""
    array = np.asarray(value, dtype=np.float64)
    if array.ndim != ndim or 0 in array.shape:
        raise ValueError(f"{name} must be {shape}, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} contains NaN or inf")
    return array


def _edge_weights(name: str, value, n: int) -> np.ndarray:
    """w_j [n] (None: ones), finite and >= 0."""
    if value is None:
        return np.ones(n)
    w = np.asarray(value, dtype=np.float64)
    if w.shape != (n,) or not (np.all(np.isfinite(w)) and np.all(w >= 0)):
        raise ValueError(f"{name} must be [{n}] finite weights >= 0, got shape {w.shape}")
    return w


def _edge_flags(name: str, value, T: int, n: int) -> np.ndarray:
    """F_j broadcast to bool [T, n] (None: all True)."""
    if value is None:
        return np.ones((T, n), bool)
    try:
        return np.broadcast_to(np.asarray(value, bool), (T, n))
    except ValueError:
        raise ValueError(f"{name} {np.shape(value)} must broadcast to [T, n] = ({T}, {n})") from None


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
    x0 = _finite("x0", x0, "[T, dX]", 2)
    T, dim = x0.shape
    demo_ee = _finite("demo_ee", demo_ee, f"({T}, 3)", 2)
    demo_anchors = _finite("demo_anchors", demo_anchors, f"({T}, n_b, 3)", 3)
    n_b = demo_anchors.shape[1]
    for name, where, size in (("ee", ee, 3), ("anchors", anchors, 3 * n_b)):
        if not isinstance(where, slice) or len(range(dim)[where]) != size or (where.step or 1) != 1:
            raise ValueError(
                f"{name}={where!r} must be a slice of {size} consecutive entries of x (dX = {dim})"
                + (f" for the {n_b} anchors in demo_anchors" if name == "anchors" else "")
            )
    if demo_ee.shape != (T, 3) or demo_anchors.shape != (T, n_b, 3):
        raise ValueError(
            f"demo_ee {demo_ee.shape} must be ({T}, 3) and demo_anchors {demo_anchors.shape} "
            f"({T}, n_b, 3) with the {anchors.stop - anchors.start} anchor entries of x = 3 n_b"
        )
    if not (np.isfinite(alpha) and alpha > 0):
        raise ValueError(f"alpha={alpha} must be finite and > 0 (m²)")
    w = _edge_weights("weights", weights, n_b)
    F = _edge_flags("flags", flags, T, n_b)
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
    for name, vertices in (("demo_fixed", demo_fixed), ("robot_fixed", robot_fixed)):
        if not np.all(np.isfinite(vertices)):
            raise ValueError(f"{name} contains NaN or inf vertices")
    w = _edge_weights("fixed_weights", fixed_weights, m)
    F = _edge_flags("fixed_flags", fixed_flags, T, m)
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
    x0, value, grad, hess = (np.asarray(a, dtype=np.float64) for a in (x0, value, grad, hess))
    if x0.ndim != 2:
        raise ValueError(f"quadratic_model x0 must be [T, dX], got shape {x0.shape}")
    T, dim = x0.shape
    if value.shape != (T,) or grad.shape != (T, dim) or hess.shape != (T, dim, dim):
        raise ValueError(
            f"quadratic_model needs value [{T}], grad [{T}, {dim}] and hess [{T}, {dim}, {dim}] for x0 "
            f"{x0.shape}, got value {value.shape}, grad {grad.shape}, hess {hess.shape}"
        )
    c = grad - np.einsum("tij,tj->ti", hess, x0)
    cc = value - np.einsum("ti,ti->t", grad, x0) + 0.5 * np.einsum("ti,tij,tj->t", x0, hess, x0)
    return hess, c, cc
