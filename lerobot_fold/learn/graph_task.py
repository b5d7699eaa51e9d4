"""PILQR on a fold with the paper's cost: Eq. (1) between the demonstration's graph and the robot's.

The demonstration is an STG-encoded LeRobot dataset (`lerobot-fold-encode` of a demonstrator's video:
the graph from its pixels, the plate from its ArUco cube); the robot's graph comes from its own
camera and kinematics, frame by frame, through `StgGraphTransform` (a TorchRL transform running the
same `StgEncoder` as the ``stg_encoder`` policy step). The per-step loss (the paper's Eq. (8)):

    l_t = w_graph · Eq1(G^E_t, G^R_t; F^E_t) + ½ w_action ‖u_t‖²
          (+ ½ w_rotation ‖q_t − q^E_t‖², off by default)

with the demonstration's refined-flow flags F^E_t (``cost=graph``) or every edge kept (``cost=stg``,
pure STG). The demonstration graph is resampled to the controller's horizon by `resample_index`. The
LQR step's cost model is Eq. (1)'s local quadratic expansion (`graph_cost_expansion`) around the
batch's mean state; the board vertices that are not state entries are held where the demonstration
has them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Unbounded
from torchrl.envs import ExcludeTransform, Transform

from lerobot_fold.geometry.action import ACTION_DIM, ACTION_FRAMES, ACTION_NAMES, delta_between, frame_to_base
from lerobot_fold.geometry.layout import AGENT_POS
from lerobot_fold.geometry.transforms import Pose, slerp
from lerobot_fold.learn.rollout_env import TrainingRollout, fold_rollout_record
from lerobot_fold.pilqr.cost import QuadraticCost
from lerobot_fold.pilqr.trainer import TrainingTask
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.sim.env import FoldEnv, FoldEnvOptions
from lerobot_fold.stg.cost import graph_cost
from lerobot_fold.stg.encoder import (
    STG_PREFIX,
    StgEncoder,
    StgEncoderConfig,
    decode_frame,
    in_hemisphere,
    quat_reference_of,
)
from lerobot_fold.stg.graph import SpatioTemporalGraph, resample_index
from lerobot_fold.stg.quadratic import graph_cost_expansion, quadratic_model
from lerobot_fold.stg.sources import BOARD_IDS, GraphSourceConfig, anchor_mask
from lerobot_fold.stg.state import FOLD_STATE_DIM, STATE_KEYS, STATE_SIZES, state_names, state_slices
from lerobot_fold.utils.validation import require_choice, require_non_negative, require_positive

GRAPH_COSTS = ("graph", "stg")
# Initial controllers: hold the pose, or follow the demonstration video's plate motion.
GRAPH_INITS = ("hold", "video")
N_BOARD = len(BOARD_IDS)
# The lead-out's plate step per frame (the action limit is 5 cm).
LEAD_OUT_STEP_M = 0.04
# The folded panel "moves" once its perceived free edge is this far from where the video first saw it.
PANEL_MOVE_M = 0.005
# A board-frame controller's quaternion step changes sign with the plate's board-frame w
# (`frame_to_base`): refused for a demonstration whose plate comes this near w = 0 in the board frame.
BOARD_FRAME_MIN_W = 0.2


@dataclass
class DemoGraph:
    """The demonstration's graph per frame, board frame: plate [N, 3] and quaternion [N, 4], board
    vertices [N, 16, 3], flags F [N, 16], and ``measured`` [N]: whether the plate vertex of that
    frame is costed: it comes from a sighting of the marker (or from interpolating between two
    sightings), or from the lead-out (`with_lead_out`)."""

    task: str
    ee: np.ndarray
    quat: np.ndarray
    board: np.ndarray
    flags: np.ndarray
    measured: np.ndarray

    def __len__(self) -> int:
        return len(self.ee)

    @classmethod
    def from_graph(cls, graph: SpatioTemporalGraph, task: str) -> DemoGraph:
        """A recorded graph, its lost plate vertices between sightings interpolated
        (`SpatioTemporalGraph.interpolate_lost_ee`), except across a gap from above the board's top to
        under it, which descends first and then slides in (`_descend_then_slide`); those before the
        first sighting and after the last stay unmeasured."""
        age = graph.stack("ee_age")[:, 0]
        seen = np.flatnonzero(age == 0)
        if not len(seen):
            raise ValueError("the demonstration's marker is never seen: its graph has no end-effector vertex")
        measured = np.zeros(len(graph), bool)
        measured[seen[0]:seen[-1] + 1] = True
        filled = graph.interpolate_lost_ee()
        ee = filled.stack("ee")[:, 0]
        for a, b in zip(seen[:-1], seen[1:], strict=True):
            if b - a > 1 and ee[a, 2] > 0.0 >= ee[b, 2]:
                ee[a + 1:b] = _descend_then_slide(ee[a], ee[b], np.arange(1, b - a) / (b - a))
        return cls(task, ee, filled.stack("ee_quat")[:, 0], filled.stack("board"), filled.stack("flags")[:, 0],
                   measured)

    @classmethod
    def from_dataset(cls, repo_id: str, root: str | Path, episode: int = 0,
                     task: str | None = None) -> DemoGraph:
        """Episode ``episode`` of an STG-encoded dataset (``observation.stg.*``, `lerobot-fold-encode`)."""
        from lerobot_fold.stg.dataset_transform import task_of
        from lerobot_fold.utils.datasets import read_local_frames

        # the graph is in the encoded columns: the videos are not read
        ds = read_local_frames(repo_id, root, episodes=[episode], arg="--demo.root")
        keys = [f"{STG_PREFIX}.{k}" for k in ("ee", "board", "cloth", "flags", "age")]
        missing = [k for k in keys if k not in ds.meta.features]
        if missing:
            raise ValueError(f"the demonstration at {root} has no {missing}: encode it first with "
                             f"lerobot-fold-encode --dataset.root={root} --output_root=<new folder>")
        stg = {k: ds.columns[k] for k in keys}
        times = ds.columns["timestamp"].astype(np.float64)
        frames = tuple(decode_frame(t, {k: v[i] for k, v in stg.items()}) for i, t in enumerate(times))
        return cls.from_graph(SpatioTemporalGraph(frames), task_of(ds.task(), task))

    def quat_reference(self) -> tuple[float, float, float, float]:
        """The hemisphere reference of the plate quaternion for this fold: inside the orientations the
        marker measured (`quat_reference_of`), so that neither the video's nor the robot's quaternion
        changes sign during the fold."""
        return quat_reference_of(self.quat[self.measured])

    def in_hemisphere(self, reference) -> DemoGraph:
        """The same graph with every plate quaternion in ``reference``'s hemisphere."""
        return DemoGraph(self.task, self.ee, in_hemisphere(self.quat, reference), self.board, self.flags,
                         self.measured)

    def resample(self, steps: int) -> DemoGraph:
        """The graph at the controller's ``steps`` (`resample_index`: nearest frame, ends kept)."""
        i = resample_index(len(self), steps)
        return DemoGraph(self.task, self.ee[i], self.quat[i], self.board[i], self.flags[i], self.measured[i])

    def with_lead_in(self, start: Pose) -> DemoGraph:
        """The frames before the marker's first sighting (held at it: no measurement) replaced by the
        straight path from ``start`` (the robot's own plate, board frame) to that sighting, so that the
        initial controller gets there in the demonstrator's time; they stay unmeasured (no cost)."""
        first = int(np.argmax(self.measured))
        ee, quat = self.ee.copy(), self.quat.copy()
        for k in range(first):
            s = k / first
            ee[k] = (1 - s) * start.position + s * self.ee[first]
            quat[k] = slerp(start.quat, self.quat[first], s)
        return DemoGraph(self.task, ee, quat, self.board, self.flags, self.measured)

    def panel_motion_start(self, move_m: float = PANEL_MOVE_M) -> int:
        """The first frame at which the folded panel's perceived free edge (the anchor vertices) lies
        more than ``move_m`` from where the first frame saw it; the frame count if it never does."""
        require_positive("panel_motion_start", move_m=move_m)
        a = anchor_mask(self.task)
        moved = np.linalg.norm(self.board[:, a] - self.board[:1, a], axis=2).max(axis=1) > move_m
        return int(np.argmax(moved)) if moved.any() else len(self)

    def with_approach_anchors(self, move_m: float = PANEL_MOVE_M) -> DemoGraph:
        """The anchor edges (plate to the folded panel's free edge) kept on every frame before that
        panel first moves (`panel_motion_start`), besides the refined flow's flags. This reads Sec.
        III-A's rule ("in case no motions of the folding board occur when the end-effector is
        approaching the first contact point, we define the edge that will move in the nearest future
        as an anchor edge") with hindsight over the whole video: the online rule drops the anchors
        at the first flagged vertex, and the demonstrator's hand and the tool passing over corners
        flag some from the first frames on, so the approach and the insertion went uncosted."""
        start = self.panel_motion_start(move_m)
        flags = self.flags.copy()
        flags[:start] |= anchor_mask(self.task)
        return DemoGraph(self.task, self.ee, self.quat, self.board, flags, self.measured)

    def with_lead_out(self, home: Pose, step_m: float = LEAD_OUT_STEP_M) -> DemoGraph:
        """The frames after the marker's last sighting (held at it: no measurement) replaced by the
        straight path from that sighting back to ``home`` (the robot's start, board frame), one frame
        per ``step_m`` metres. The demonstrator walks out of view there; a robot returns to where it
        started, and its camera sees the folded garment only once the arm is clear of it. These frames
        are costed with every plate-board edge kept (F = 1) against the board as last seen: the
        retreat is the robot's own protocol, not something the video measured."""
        require_positive("with_lead_out", step_m=step_m)
        last = len(self) - 1 - int(np.argmax(self.measured[::-1]))
        steps = max(1, int(np.ceil(np.linalg.norm(home.position - self.ee[last]) / step_m)))
        s = np.arange(1, steps + 1) / steps
        ee = (1 - s[:, None]) * self.ee[last] + s[:, None] * home.position
        quat = np.stack([slerp(self.quat[last], home.quat, k) for k in s])
        keep = slice(0, last + 1)
        return DemoGraph(self.task, np.concatenate([self.ee[keep], ee]), np.concatenate([self.quat[keep], quat]),
                         np.concatenate([self.board[keep], np.repeat(self.board[last:last + 1], steps, 0)]),
                         np.concatenate([self.flags[keep], np.ones((steps, N_BOARD), bool)]),
                         np.concatenate([self.measured[keep], np.ones(steps, bool)]))


def _descend_then_slide(start: np.ndarray, end: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at fractions ``s`` of the path length from ``start`` (above the board's top, z > 0) down to
    ``end``'s height, then across to ``end`` (under it): how a plate last seen above the board and seen
    again under a panel got there. The straight line between the two sightings cuts through the
    panel's free edge, which the plate cannot pass."""
    corner = np.array([start[0], start[1], end[2]])
    down, across = start[2] - end[2], np.linalg.norm(end[:2] - start[:2])
    at = s[:, None] * (down + across)
    first = start + np.minimum(at, down) / max(down, 1e-12) * (corner - start)
    return first + np.clip(at - down, 0.0, None) / max(across, 1e-12) * (end - corner)


@dataclass
class GraphCostWeights:
    """Weights of the per-step loss. Args:
    graph: per metre of Eq. (1).
    action: per unit² of ½‖u‖² (> 0 keeps the LQR step's action block positive definite).
    rotation: per unit² of ½‖q − q^E‖², the plate quaternion against the demonstration's (not in
        Eq. (1); 0, off, by default).
    smoothing_m: the cost model's smoothing of each edge norm, sqrt(‖r‖² + smoothing_m²).
    """

    graph: float = 10.0
    action: float = 1.0
    rotation: float = 0.0
    smoothing_m: float = 0.01

    def __post_init__(self):
        require_non_negative("GraphCostWeights", graph=self.graph, action=self.action, rotation=self.rotation)
        require_positive("GraphCostWeights", smoothing_m=self.smoothing_m)


class GraphCost:
    """The per-step loss of one fold against one demonstration graph (already resampled to T)."""

    def __init__(self, demo: DemoGraph, weights: GraphCostWeights, use_flags: bool = True):
        self.demo, self.weights, self.use_flags = demo, weights, use_flags
        self.anchors = anchor_mask(demo.task)

    @property
    def task(self) -> str:
        return self.demo.task

    @property
    def horizon(self) -> int:
        return len(self.demo)

    def flags(self, t: int) -> np.ndarray:
        """F of step t: the demonstration's (refined), or all kept (pure STG); none where it is unmeasured."""
        f = self.demo.flags[t] if self.use_flags else np.ones(N_BOARD, bool)
        return f & self.demo.measured[t]

    def step_cost(self, t: int, robot_ee: np.ndarray, robot_board: np.ndarray, quat: np.ndarray,
                  u: np.ndarray) -> float:
        """l_t for the robot's plate [3], board vertices [16, 3], plate quaternion [4] and action u [7]."""
        d = self.demo
        eq1 = graph_cost(d.ee[t][None], d.board[t], robot_ee[None], robot_board, flags=self.flags(t)[None])
        w = self.weights
        return float(w.graph * eq1 + 0.5 * w.action * u @ u
                     + 0.5 * w.rotation * np.sum((quat - d.quat[t]) ** 2))

    def model(self, X: np.ndarray) -> QuadraticCost:
        """The LQR step's quadratic model around the mean of the rollouts' states X [N, T, 21]."""
        sl, w, d = state_slices(), self.weights, self.demo
        x0 = X.mean(axis=0)
        flags = np.stack([self.flags(t) for t in range(self.horizon)])
        others = ~self.anchors
        v, g, H = graph_cost_expansion(
            x0, sl["plate_position"], sl["anchor_points"], d.ee, d.board[:, self.anchors],
            flags=flags[:, self.anchors], alpha=w.smoothing_m**2, demo_fixed=d.board[:, others],
            robot_fixed=d.board[:, others], fixed_flags=flags[:, others])
        C, c, cc = quadratic_model(x0, w.graph * v, w.graph * g, w.graph * H)
        n = FOLD_STATE_DIM + ACTION_DIM
        CC, c_full = np.zeros((self.horizon, n, n)), np.zeros((self.horizon, n))
        CC[:, :FOLD_STATE_DIM, :FOLD_STATE_DIM], c_full[:, :FOLD_STATE_DIM] = C, c
        CC[:, FOLD_STATE_DIM:, FOLD_STATE_DIM:] = w.action * np.eye(ACTION_DIM)
        q = sl["plate_orientation"]
        CC[:, q, q] += w.rotation * np.eye(4)
        c_full[:, q] -= w.rotation * d.quat
        cc = cc + 0.5 * w.rotation * np.sum(d.quat**2, axis=1)
        return QuadraticCost(CC, c_full, cc)


def _gym_keys(camera: str) -> dict:
    """Where a `FoldEnv` with ``flat_keys=True`` puts ``camera``'s stream, under TorchRL's `GymWrapper`."""
    return {"rgb": ("pixels", camera), "depth": f"depth.{camera}", "intrinsics": f"intrinsics.{camera}",
            "extrinsics": f"extrinsics.{camera}"}


class StgGraphTransform(Transform):
    """The robot's graph from its camera in a TorchRL rollout: the PILQR state entries (`STATE_KEYS`) and
    the reward −l_t from Eq. (1) against the demonstration.

    Reads, from a `FoldEnv` with ``flat_keys=True`` under `GymWrapper`: ``("pixels", camera)``,
    ``depth.<camera>``, ``intrinsics.<camera>`` and ``extrinsics.<camera>`` (at a reset),
    ``agent_pos``, and at a step ``frame_index``, ``action`` and the previous entries. Writes each
    state entry, plus ``stg_ee`` [3], ``stg_quat`` [4] and ``stg_board`` [48] (the graph the next
    step's cost reads). The reward of step t is the loss of the state x_t before the action and of
    u_t (as PILQR pairs them); a NaN reward from the env (a crashed rollout) stays NaN and the last
    graph is repeated. One env, unbatched.

    ``action_frame="board"``: the controller's action is a delta pose in the board frame the camera
    perceives at the reset; the env is sent the same motion in the base frame (`frame_to_base`), and
    the rollout keeps the controller's action.
    """

    def __init__(self, cost: GraphCost, camera: str = "workspace", fps: float = 10.0, n_cloth: int = 16,
                 quat_reference=(1.0, 0.0, 0.0, 0.0), action_frame: str = "base"):
        require_choice("action_frame", action_frame, ACTION_FRAMES)
        self.keys = _gym_keys(camera)
        self.quat_reference = tuple(quat_reference)
        out = [*STATE_KEYS, "stg_ee", "stg_quat", "stg_board"]
        super().__init__(in_keys=[self.keys["rgb"], self.keys["depth"], "agent_pos"], out_keys=out)
        self.cost, self.fps, self.n_cloth = cost, fps, n_cloth
        self.action_frame = action_frame
        self.encoder: StgEncoder | None = None

    def _encode(self, td: TensorDictBase) -> TensorDictBase:
        if self.encoder is None:
            rgb = td[self.keys["rgb"]]
            # the robot's own flags are not computed: Eq. (1) takes the demonstration's
            config = StgEncoderConfig(graph=GraphSourceConfig(task=self.cost.task, n_cloth=self.n_cloth,
                                                              edge_flags=False),
                                      ee_source="kinematics", quat_reference=self.quat_reference)
            self.encoder = StgEncoder.from_calibration(td[self.keys["intrinsics"]].double().numpy(),
                                                       td[self.keys["extrinsics"]].double().numpy(),
                                                       rgb.shape[-2], rgb.shape[-3], config, self.fps)
        depth = td[self.keys["depth"]].numpy()
        (frame,) = self.encoder.update(td[self.keys["rgb"]].numpy(), depth.reshape(depth.shape[:2]),
                                       td["agent_pos"].double().numpy())
        x = frame[f"{STG_PREFIX}.state"]
        for key, part in state_slices().items():
            td.set(key, torch.as_tensor(x[part]))
        td.set("stg_ee", torch.as_tensor(frame[f"{STG_PREFIX}.ee"][:3]))
        td.set("stg_quat", torch.as_tensor(frame[f"{STG_PREFIX}.ee"][3:]))
        td.set("stg_board", torch.as_tensor(frame[f"{STG_PREFIX}.board"]))
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        self.encoder = None
        return self._encode(tensordict_reset)

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        """The controller's board-frame action as the base-frame action the env takes (`frame_to_base`
        through the board perceived at the reset, at the plate's current quaternion)."""
        if self.action_frame == "base":
            return tensordict
        if self.encoder is None:
            raise RuntimeError("a board-frame action before any reset: no board has been perceived yet")
        plate = tensordict["agent_pos"].double().numpy()[AGENT_POS["plate_quat"]]
        M = frame_to_base(self.encoder.board_pose, plate)
        action = tensordict["action"]
        return tensordict.set("action", torch.as_tensor(M @ action.double().numpy(), dtype=action.dtype))

    def step_cost(self, t: int, tensordict: TensorDictBase, u: np.ndarray) -> float:
        """l_t of the observation ``tensordict`` (the state x_t before the action) and the action u_t."""
        return self.cost.step_cost(t, tensordict["stg_ee"].double().numpy(),
                                   tensordict["stg_board"].double().numpy().reshape(N_BOARD, 3),
                                   tensordict["stg_quat"].double().numpy(), u)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        # with action_frame=board this is the action sent (M u): the same cost, M being orthogonal
        t = min(int(tensordict["frame_index"].reshape(-1)[0]), self.cost.horizon - 1)
        c = self.step_cost(t, tensordict, tensordict["action"].double().numpy())
        crashed = not torch.isfinite(next_tensordict["reward"]).all()
        next_tensordict.set("reward", torch.full_like(next_tensordict["reward"],
                                                      float("nan") if crashed else -c))
        if not crashed:
            return self._encode(next_tensordict)
        for key in self.out_keys:  # the env repeats its last observation: so does the graph
            next_tensordict.set(key, tensordict[key].clone())
        return next_tensordict

    def transform_observation_spec(self, observation_spec):
        sizes = {**STATE_SIZES, "stg_ee": 3, "stg_quat": 4, "stg_board": 3 * N_BOARD}
        for key, size in sizes.items():
            observation_spec[key] = Unbounded(shape=(size,), dtype=torch.float32,
                                              device=observation_spec.device)
        return observation_spec


def video_actions(demo: DemoGraph, board_pose: Pose | None) -> np.ndarray:
    """k_t from the video: the delta poses [T, 7] that move the plate along the demonstration's plate
    trajectory, mapped into the robot's base frame through the board it perceives, ``board_pose``
    (the last step holds). Base-frame deltas are fixed: in a rollout whose board lies elsewhere (seeds
    move it by up to 5 cm / 10 degrees) they are off by as much, which the learned feedback K_t has to
    take up. ``board_pose=None``: the deltas in the board frame itself (a board-frame controller, which
    each rollout maps through the board it perceives)."""
    frame = Pose(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])) if board_pose is None else board_pose
    poses = [frame @ Pose(p, q) for p, q in zip(demo.ee, demo.quat, strict=True)]
    deltas = [delta_between(a, b) for a, b in zip(poses[:-1], poses[1:], strict=True)]
    return np.array(deltas + [np.zeros(ACTION_DIM)])


def robot_start(task: str, garment: str, seed: int, camera: str = "workspace",
                variation: str = "none") -> tuple[Pose, Pose]:
    """What the robot knows at the first frame of a reset with ``seed`` (its world under ``variation``): the
    board pose its camera sees (T_base_board) and its plate in that board frame (from its kinematics)."""
    env = FoldEnv(task=task, garment=garment, seed=seed, cameras=(camera,), flat_keys=True, variation=variation)
    try:
        obs, _ = env.reset(seed=seed)
        rgb = obs["pixels"][camera]
        encoder = StgEncoder.from_calibration(obs[f"intrinsics.{camera}"], obs[f"extrinsics.{camera}"],
                                              rgb.shape[1], rgb.shape[0],
                                              StgEncoderConfig(graph=GraphSourceConfig(task=task),
                                                               ee_source="kinematics"))
        (frame,) = encoder.update(rgb, obs[f"depth.{camera}"][..., 0], obs["agent_pos"])
        ee = frame[f"{STG_PREFIX}.ee"].astype(np.float64)
        return encoder.board_pose, Pose(ee[:3], ee[3:])
    finally:
        env.close()


@dataclass
class FoldImitation:
    """What a task that imitates a fold's demonstration video shares, whatever its cost: the
    demonstration graph on the controller's horizon (lead-in, lead-out, quaternion hemisphere), the
    video frame each controller step imitates, the steps of the lead-out's return to the start
    (``lead_out`` [T]), the board the robot sees at its start, the env and the initial controller."""

    demo: DemoGraph
    video_frame: np.ndarray
    board_pose: Pose
    quat_reference: tuple
    options: FoldEnvOptions
    camera: str
    init: str
    init_std: np.ndarray
    lead_out: np.ndarray
    action_frame: str = "base"

    @property
    def horizon(self) -> int:
        return len(self.demo)

    @property
    def fps(self) -> float:
        return 1.0 / self.options.control_dt

    @property
    def name_suffix(self) -> str:
        """What a training task's name adds for the action frame and the worlds' variation (a checkpoint of
        one frame or variation is not resumed in another)."""
        frame = "" if self.action_frame == "base" else f"_{self.action_frame}"
        return frame + ("" if self.options.variation == "none" else f"_{self.options.variation}")

    def initial(self) -> TVLG:
        """The initial controller: hold (K = 0, k = 0), or video (`video_actions`, in the action frame)."""
        board = self.board_pose if self.action_frame == "base" else None
        k = video_actions(self.demo, board) if self.init == "video" else None
        return TVLG.initial(self.horizon, FOLD_STATE_DIM, ACTION_DIM, std=self.init_std, k=k)


def fold_imitation(demo: DemoGraph, init_std: np.ndarray, horizon: int | None = None, garment: str = "tshirt",
                   init: str = "video", camera: str = "workspace", seed: int = 0, lead_out: bool = True,
                   quat_reference=None, approach_anchors: bool = False,
                   action_frame: str = "base", variation: str = "none") -> FoldImitation:
    """The `FoldImitation` of ``demo``: the frames before the demonstration's first sighting of the
    marker become the lead-in from the robot's start (`DemoGraph.with_lead_in`); with ``lead_out``
    those after its last sighting become the return to that start (`DemoGraph.with_lead_out`, whose
    steps imitate the video's remaining frames spread over them); with ``approach_anchors`` the anchor
    edges are kept until the folded panel moves (`DemoGraph.with_approach_anchors`). ``horizon``: T
    (default: that graph's length). ``quat_reference``: the plate quaternion's hemisphere in the state
    and the cost (default: `DemoGraph.quat_reference`); a policy of this task must encode with the
    same. ``action_frame``: where the controller's actions are (`ACTION_FRAMES`). ``variation``: the
    training worlds' generalisation condition (`lerobot_fold.sim.variations`)."""
    require_choice("init", init, GRAPH_INITS)
    require_choice("action_frame", action_frame, ACTION_FRAMES)
    if action_frame == "board":
        require_board_frame(demo)
    reference = demo.quat_reference() if quat_reference is None else quat_reference
    board_pose, start = robot_start(demo.task, garment, seed, camera, variation)
    if approach_anchors:
        demo = demo.with_approach_anchors()
    led = demo.with_lead_in(start)
    if lead_out:
        led = led.with_lead_out(start)
    frames = imitated_frames(demo.measured, len(led))
    T = horizon or len(led)
    steps = resample_index(len(led), T)
    options = FoldEnvOptions(task=demo.task, garment=garment, cameras=(camera,), flat_keys=True,
                             max_episode_steps=T + 10, variation=variation)
    last = len(demo) - 1 - int(np.argmax(demo.measured[::-1]))  # the video's last sighting
    returning = steps > last if lead_out else np.zeros(T, bool)
    return FoldImitation(led.resample(T).in_hemisphere(reference), frames[steps], board_pose, tuple(reference),
                         options, camera, init, np.asarray(init_std, np.float64), returning, action_frame)


def require_board_frame(demo: DemoGraph) -> None:
    """``ValueError`` if a board-frame controller cannot imitate ``demo``: where the plate's board-frame
    quaternion nears w = 0 (a half turn against the board, the right fold's), the sign that
    `frame_to_base` takes from the plate flips with noise, and each flip reverses a quaternion step."""
    w = np.abs(demo.quat[demo.measured, 0])
    if w.size and w.min() < BOARD_FRAME_MIN_W:
        raise ValueError(f"--action_frame=board: the demonstration's plate turns to |w| = {w.min():.2f} in the "
                         f"board frame (below {BOARD_FRAME_MIN_W}), where a board-frame quaternion step changes "
                         "sign with noise; train this fold with --action_frame=base")


def imitated_frames(measured: np.ndarray, length: int) -> np.ndarray:
    """The video frame [length] that each frame of a graph with its lead-out (`DemoGraph.with_lead_out`)
    stands for, the video's marker sightings ``measured`` [N]: itself up to the last sighting, then the
    video's remaining frames spread over the lead-out (``length == N``: the video's own frames)."""
    n = len(measured)
    if length == n:
        return np.arange(n)
    last = n - 1 - int(np.argmax(measured[::-1]))
    if length <= last:
        raise ValueError(f"a lead-out graph of {length} frames ends before the video's last sighting (frame {last})")
    spread = np.linspace(last, n - 1, length - last)[1:]
    return np.concatenate([np.arange(last + 1), np.round(spread).astype(int)])


def imitation_task(setup: FoldImitation, name: str, transform: Callable[[], Transform],
                   cost_model) -> TrainingTask:
    """A `TrainingTask` on ``setup``'s env whose state and reward come from ``transform()`` (a
    `StgGraphTransform` or a subclass); ``cost_model``: the trainer's (X, U, costs) -> `QuadraticCost`."""
    camera = setup.camera

    def make_env():
        return TrainingRollout(FoldEnv(setup.options))

    def transforms():  # encoded: no depth in the rollouts (the trainer drops the RGB unless it records it)
        return [transform(), ExcludeTransform(f"depth.{camera}")]

    board_names = tuple(f"{b}.{axis}" for b in BOARD_IDS for axis in "xyz")
    record = fold_rollout_record(setup.demo.task, setup.fps, camera, {
        "observation.stg.plate_position": ("stg_ee", ("x", "y", "z")),
        "observation.stg.plate_quat": ("stg_quat", ("qw", "qx", "qy", "qz")),
        "observation.stg.board": ("stg_board", board_names)})
    return TrainingTask(name, make_env, STATE_KEYS, setup.horizon, cost_model, setup.initial,
                        success_key="is_success", transforms=transforms, record=record,
                        state_names=state_names(), action_names=ACTION_NAMES)


def make_graph_task(demo: DemoGraph, cost: str, weights: GraphCostWeights, init_std: np.ndarray,
                    horizon: int | None = None, garment: str = "tshirt", init: str = "video",
                    camera: str = "workspace", seed: int = 0, lead_out: bool = True,
                    quat_reference=None, approach_anchors: bool = False,
                    action_frame: str = "base", variation: str = "none") -> TrainingTask:
    """A `TrainingTask` for the demonstration's fold with the graph cost (``graph``: refined Eq. (1);
    ``stg``: pure STG) on the robot's own camera, on `fold_imitation`'s horizon, env, initial
    controller (``init``: hold, or video, `video_actions`) and action frame."""
    require_choice("cost", cost, GRAPH_COSTS)
    setup = fold_imitation(demo, init_std, horizon=horizon, garment=garment, init=init, camera=camera, seed=seed,
                           lead_out=lead_out, quat_reference=quat_reference, approach_anchors=approach_anchors,
                           action_frame=action_frame, variation=variation)
    loss = GraphCost(setup.demo, weights, use_flags=cost == "graph")

    def transform():
        return StgGraphTransform(loss, camera=camera, fps=setup.fps, quat_reference=setup.quat_reference,
                                 action_frame=setup.action_frame)

    return imitation_task(setup, f"{demo.task}_{cost}{setup.name_suffix}", transform, lambda X, U, c: loss.model(X))
