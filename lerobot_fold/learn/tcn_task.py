"""PILQR on a fold with the TCN baseline's cost (the paper's Sec. IV-B; Sermanet et al., arXiv 1704.06888).

The robot camera's frame is compared with the demonstration video's frame of the same step in the
time-contrastive embedding (`lerobot_fold.baselines.tcn`):

    l_t = w_tcn · (−R_t) + ½ w_action ‖u_t‖²,   R_t = −α‖z^E_t − z^R_t‖² − β√(γ + ‖z^E_t − z^R_t‖²)

z^E_t embeds the video frame that step t imitates (`FoldImitation.video_frame`: the graph costs'
timeline, lead-in and lead-out included), z^R_t the robot camera's frame before the action. The state,
horizon, env and initial controller are the graph costs' (`fold_imitation`), so Table I's columns
differ in their cost alone, and the learned controller is an ``stg_pilqr`` policy like theirs. The
embedding is not a function of the state that LQR can expand: the LQR step's model regresses the
sampled costs on the plate's pose in the state (`fit_quadratic_cost`, ridge-regularised; the joint
angles and anchors are near-collinear with it, and ten rollouts cannot fit a quadratic in all 21
entries), the action's known curvature added, and PI2 takes the residual, as PILQR splits a
black-box cost (Chebotar et al., arXiv 1703.03078).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Unbounded
from torchrl.envs import Transform

from lerobot_fold.baselines.tcn import TCN, embed, tcn_reward
from lerobot_fold.baselines.tcn_data import multiview_episodes, tcn_frame
from lerobot_fold.geometry.action import ACTION_DIM
from lerobot_fold.learn.demo_graph import DemoGraph
from lerobot_fold.learn.graph_task import imitation_task
from lerobot_fold.learn.imitation import fold_imitation
from lerobot_fold.learn.robot_graph import camera_keys, crashed
from lerobot_fold.pilqr.cost import QuadraticCost, fit_quadratic_cost
from lerobot_fold.pilqr.sampling import TrainingTask
from lerobot_fold.stg.state import FOLD_STATE_DIM, state_slices
from lerobot_fold.utils.validation import require_non_negative, require_positive

# The state entries the LQR step's cost model is fitted on: the plate's position and quaternion.
PLATE_ENTRIES = (state_slices()["plate_position"], state_slices()["plate_orientation"])


@dataclass
class TcnCostWeights:
    """Weights of the TCN per-step loss. Args: tcn: per unit of −R (the graph costs' 10 per metre of
    Eq. (1) by default); action: per unit² of ½‖u‖² (the graph costs')."""

    tcn: float = 10.0
    action: float = 1.0

    def __post_init__(self):
        require_positive("TcnCostWeights", tcn=self.tcn)
        require_non_negative("TcnCostWeights", action=self.action)


class TcnCost:
    """The per-step TCN loss of one fold against the demonstration's embeddings ``z_demo`` [T, D], one
    per controller step: a `StepCost` of the robot camera's embedding (`TcnEmbedding`)."""

    observation_keys = ("tcn_embedding",)

    def __init__(self, z_demo: np.ndarray, task: str, weights: TcnCostWeights, ridge: float = 1.0):
        self.z_demo, self.task, self.weights, self.ridge = (
            np.asarray(z_demo, np.float64),
            task,
            weights,
            ridge,
        )

    @property
    def horizon(self) -> int:
        return len(self.z_demo)

    def step_cost(self, t: int, observation, u: np.ndarray) -> float:
        """l_t of the robot frame's embedding ``observation["tcn_embedding"]`` [D] and the action u [7]."""
        return self.embedding_loss(t, observation["tcn_embedding"], u)

    def embedding_loss(self, t: int, z_robot: np.ndarray, u: np.ndarray) -> float:
        """l_t of the robot frame's embedding [D] and the action u [7]."""
        w = self.weights
        return float(
            -w.tcn * tcn_reward(self.z_demo[t], np.asarray(z_robot, np.float64)) + 0.5 * w.action * u @ u
        )

    def model(self, X: np.ndarray, U: np.ndarray, costs: np.ndarray) -> QuadraticCost:
        """The LQR step's model: the sampled costs less the action term, regressed on the plate's pose
        in the states X [N, T, 21] (diagonal quadratic, `fit_quadratic_cost` with ``ridge`` in
        standardised units), plus the action term, which is known."""
        residual = costs - 0.5 * self.weights.action * np.sum(U**2, axis=-1)
        idx = np.r_[PLATE_ENTRIES]
        pose = fit_quadratic_cost(X[..., idx], U[..., :0], residual, ridge=self.ridge)
        n = FOLD_STATE_DIM + ACTION_DIM
        C, c = np.zeros((self.horizon, n, n)), np.zeros((self.horizon, n))
        C[:, idx[:, None], idx[None, :]], c[:, idx] = pose.C, pose.c
        C[:, FOLD_STATE_DIM:, FOLD_STATE_DIM:] = self.weights.action * np.eye(ACTION_DIM)
        return QuadraticCost(C, c, pose.cc)


class TcnEmbedding(Transform):
    """The time-contrastive embedding ``tcn_embedding`` [D] of the robot camera's frame, at a reset and
    at each step (after a crashed step the last one is repeated, as the env repeats its frame)."""

    def __init__(self, model: TCN, camera: str = "workspace"):
        self.rgb = camera_keys(camera)["rgb"]
        super().__init__(in_keys=[self.rgb], out_keys=["tcn_embedding"])
        self.model = model.eval()

    def _embed(self, td: TensorDictBase) -> TensorDictBase:
        c = self.model.config
        frame = tcn_frame(td[self.rgb].numpy(), c.image_height, c.image_width)
        return td.set("tcn_embedding", torch.as_tensor(embed(self.model, frame[None])[0]))

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._embed(tensordict_reset)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        if crashed(next_tensordict):
            return next_tensordict.set("tcn_embedding", tensordict["tcn_embedding"].clone())
        return self._embed(next_tensordict)

    def transform_observation_spec(self, observation_spec):
        observation_spec["tcn_embedding"] = Unbounded(
            shape=(self.model.config.embedding_dim,), dtype=torch.float32, device=observation_spec.device
        )
        return observation_spec


def demonstration_embeddings(model: TCN, repo_id: str, root: str | Path, episode: int = 0) -> np.ndarray:
    """The embedding [N, D] of every frame of episode ``episode`` of the demonstration dataset at
    ``root`` (its one RGB camera: the demonstrator's; depth streams are left out)."""
    from lerobot_fold.utils.datasets import open_local_dataset

    ds = open_local_dataset(repo_id, root)
    cameras = [
        k
        for k, f in ds.meta.features.items()
        if k.startswith("observation.images.")
        and f.get("dtype") in ("video", "image")
        and tuple(f["shape"])[-1] == 3
    ]
    if len(cameras) != 1:
        raise ValueError(
            f"the demonstration at {root} has RGB cameras {cameras}: the TCN cost embeds one video, "
            "the demonstrator's (record it with one camera)"
        )
    if not 0 <= episode < ds.meta.total_episodes:
        raise ValueError(
            f"the demonstration at {root} has {ds.meta.total_episodes} episode(s), not --demo.episode"
            f"={episode}"
        )
    c = model.config
    (frames,) = multiview_episodes(
        repo_id,
        root,
        (cameras[0].removeprefix("observation.images."),),
        c.image_height,
        c.image_width,
        progress=False,
        episodes=[episode],
    )
    return embed(model, frames[:, 0])


def make_tcn_task(
    demo: DemoGraph,
    z_video: np.ndarray,
    model: TCN,
    weights: TcnCostWeights,
    init_std: np.ndarray,
    **imitation,
) -> TrainingTask:
    """A `TrainingTask` for the demonstration's fold with the TCN cost: ``z_video`` [N, D] embeds the
    demonstration video's N frames (`demonstration_embeddings`), ``demo`` is the same video's graph (for
    the timeline, the robot's start and the initial controller: `fold_imitation`, whose keyword
    arguments ``imitation`` are)."""
    if len(z_video) != len(demo):
        raise ValueError(
            f"the demonstration's embeddings cover {len(z_video)} frames and its graph {len(demo)}: "
            "embed the same episode that was encoded"
        )
    setup = fold_imitation(demo, init_std, **imitation)
    loss = TcnCost(np.asarray(z_video)[setup.video_frame], demo.task, weights)
    return imitation_task(
        setup,
        f"{demo.task}_tcn{setup.name_suffix}",
        loss,
        observations=lambda: [TcnEmbedding(model, setup.camera)],
    )
