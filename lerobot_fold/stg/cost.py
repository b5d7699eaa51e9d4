"""The paper's Eq. (1): the structural dissimilarity of a demonstration graph and a robot graph.

    L(G^E_t, G^R_t) = Σ_{i ∈ Ve, j ∈ Vb} w_ij · F_ij · ‖(v^E_i − v^E_j) − (v^R_i − v^R_j)‖₂

over the edges between the end-effector vertices Ve and the board vertices Vb, both graphs in their
own board frame (so the two workspaces may differ). ``F`` are the edge flags the refined flow sets
(Sec. III-B): all True is the pure STG of Table I.
"""

from __future__ import annotations

import numpy as np


def _vertices(name: str, value) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim < 2 or array.shape[-1] != 3 or array.shape[-2] < 1:
        raise ValueError(f"{name} must hold 3-D vertices [..., n >= 1, 3], got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(
            f"{name} contains NaN or inf vertices; a lost vertex must carry its last estimate "
            "(see docs/stg.md), never a NaN"
        )
    return array


def graph_cost(demo_ee, demo_board, robot_ee, robot_board, weights=None, flags=None) -> np.ndarray:
    """Eq. (1) of the paper, one cost per leading index.

    Args:
        demo_ee, robot_ee: end-effector vertices [..., n_e, 3] (metres, each graph in its board frame).
        demo_board, robot_board: board vertices [..., n_b, 3].
        weights: w_ij [n_e, n_b] (default ones), finite and >= 0.
        flags: F_ij, bool [..., n_e, n_b] broadcastable to the leading axes (default all True: pure STG).

    Returns:
        float64 [...]: Σ_ij w_ij F_ij ‖(v^E_i − v^E_j) − (v^R_i − v^R_j)‖₂ (the norm, not its square).

    Raises:
        ValueError naming the argument: vertices that are not [..., n, 3], NaN or inf, demonstration and
        robot graphs of different shapes, weights or flags of the wrong shape.
    """
    demo_ee, demo_board = _vertices("demo_ee", demo_ee), _vertices("demo_board", demo_board)
    robot_ee, robot_board = _vertices("robot_ee", robot_ee), _vertices("robot_board", robot_board)
    if robot_ee.shape != demo_ee.shape:
        raise ValueError(
            f"robot_ee {robot_ee.shape} must have demo_ee's shape {demo_ee.shape}: both graphs "
            "have the same structure at the same time step (Sec. II)"
        )
    if robot_board.shape != demo_board.shape:
        raise ValueError(f"robot_board {robot_board.shape} must have demo_board's shape {demo_board.shape}")
    if demo_ee.shape[:-2] != demo_board.shape[:-2]:
        raise ValueError(f"demo_ee {demo_ee.shape} and demo_board {demo_board.shape} must share leading axes")
    n_e, n_b = demo_ee.shape[-2], demo_board.shape[-2]
    w = np.ones((n_e, n_b)) if weights is None else np.asarray(weights, dtype=np.float64)
    if w.shape != (n_e, n_b) or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError(
            f"weights must be finite, >= 0 and of shape ({n_e}, {n_b}) (n_e x n_b), got {w.shape}"
        )
    # edge vectors v_i - v_j, [..., n_e, n_b, 3]
    demo_edges = demo_ee[..., :, None, :] - demo_board[..., None, :, :]
    robot_edges = robot_ee[..., :, None, :] - robot_board[..., None, :, :]
    terms = w * np.linalg.norm(demo_edges - robot_edges, axis=-1)
    if flags is not None:
        f = np.asarray(flags)
        if f.dtype != np.bool_:
            raise ValueError(f"flags must be boolean (F_ij in {{0, 1}}), got dtype {f.dtype}")
        try:
            terms = np.where(np.broadcast_to(f, terms.shape), terms, 0.0)
        except ValueError:
            raise ValueError(
                f"flags {f.shape} must broadcast to the edges' shape {terms.shape} (leading axes, n_e, n_b)"
            ) from None
    return terms.sum(axis=(-2, -1))
