"""The paper's PILQR state for a fold (Sec. III-C), assembled from the env's observations.

x = [plate position (3), joint angles (6), anchor points (2 x 3), plate-to-anchor distances (2),
plate quaternion (4)]: the paper's 3 + n_joints + 3 n_anchor + n_anchor entries, followed by the
plate orientation (our addition: the rotating phase is judged on it). Positions in metres and the
quaternion (w, x, y, z) in the board frame, joint angles in radians.
"""

from __future__ import annotations

import numpy as np
import torch

from lerobot_fold.geometry.layout import AGENT_POS, AGENT_POS_DIM, GRAPH_STATE, GRAPH_STATE_DIM, N_ANCHORS

STATE_KEYS = ("plate_position", "joint_angles", "anchor_points", "anchor_distances", "plate_orientation")
STATE_SIZES = {
    "plate_position": 3,
    "joint_angles": 6,
    "anchor_points": 3 * N_ANCHORS,
    "anchor_distances": N_ANCHORS,
    "plate_orientation": 4,
}
FOLD_STATE_DIM = sum(STATE_SIZES.values())  # 21


def state_names() -> tuple[str, ...]:
    """The name of each entry of x, in order (``plate_position.x``, ``joint_angles.0``, ...)."""
    labels = {
        "plate_position": "xyz",
        "plate_orientation": ("qw", "qx", "qy", "qz"),
        "anchor_points": [f"{k}.{a}" for k in range(N_ANCHORS) for a in "xyz"],
    }
    return tuple(
        f"{key}.{label}"
        for key in STATE_KEYS
        for label in labels.get(key, [str(i) for i in range(STATE_SIZES[key])])
    )


def state_slices() -> dict[str, slice]:
    """Where each entry sits in x."""
    out, i = {}, 0
    for key in STATE_KEYS:
        out[key] = slice(i, i + STATE_SIZES[key])
        i += STATE_SIZES[key]
    return out


def _parts(agent_pos, graph_state, norm) -> dict:
    """The named entries from ``agent_pos`` and ``graph_state`` arrays (numpy or torch; ``norm`` over the
    last axis)."""
    if (
        agent_pos.ndim < 1
        or graph_state.ndim < 1
        or agent_pos.shape[-1] != AGENT_POS_DIM
        or graph_state.shape[-1] != GRAPH_STATE_DIM
        or tuple(agent_pos.shape[:-1]) != tuple(graph_state.shape[:-1])
    ):
        raise ValueError(
            f"the fold state needs observation.state / agent_pos (..., {AGENT_POS_DIM}) and "
            f"observation.environment_state (..., {GRAPH_STATE_DIM}) of the same leading axes, got "
            f"{tuple(agent_pos.shape)} and {tuple(graph_state.shape)}"
        )
    plate = graph_state[..., GRAPH_STATE["plate_position"]]
    anchors = graph_state[..., GRAPH_STATE["anchors"]]
    return {
        "plate_position": plate,
        "joint_angles": agent_pos[..., AGENT_POS["joint_angles"]],
        "anchor_points": anchors,
        "anchor_distances": norm(anchors.reshape(*anchors.shape[:-1], N_ANCHORS, 3) - plate[..., None, :]),
        "plate_orientation": graph_state[..., GRAPH_STATE["plate_quat"]],
    }


def state_parts(agent_pos: np.ndarray, graph_state: np.ndarray) -> dict[str, np.ndarray]:
    """The named state entries (float32) from one ``agent_pos`` and ``environment_state``."""
    return _parts(
        np.asarray(agent_pos, np.float32),
        np.asarray(graph_state, np.float32),
        lambda v: np.linalg.norm(v, axis=-1),
    )


def assemble_state(agent_pos: torch.Tensor, graph_state: torch.Tensor) -> torch.Tensor:
    """x [B, FOLD_STATE_DIM] from batched ``observation.state`` and ``observation.environment_state``."""
    parts = _parts(agent_pos, graph_state, lambda v: torch.linalg.norm(v, dim=-1))
    return torch.cat([parts[k] for k in STATE_KEYS], dim=-1)
