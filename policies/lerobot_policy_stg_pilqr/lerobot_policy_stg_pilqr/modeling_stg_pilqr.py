"""The stg_pilqr policy: the TVLG PILQR learned, as buffers K [T, 7, 21], k [T, 7], chol Σ [T, 7, 7].

The time-dependent policy of the paper's Eq. (10), learned by PILQR (Chebotar et al., arXiv 1703.03078).
"""

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import OBS_STATE
from torch import Tensor

from lerobot_fold.geometry.action import board_to_base_maps
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.utils.lerobot_policy import TimeIndexedPolicyMixin
from lerobot_policy_stg_pilqr.configuration_stg_pilqr import StgPilqrConfig
from lerobot_policy_stg_pilqr.keys import BOARD_POSE, PILQR_STATE


class StgPilqrPolicy(TimeIndexedPolicyMixin, PreTrainedPolicy):
    """u_t = K_t x_t + k_t at step t of an episode (``reset()`` sets t = 0); zeros past the horizon.

    The mean of π_t(a_t | s_t) = N(K_t s_t + k_t, Σ_t), Eq. (10) of the paper.

    ``config.sample`` adds chol Σ_tᵀ ε (exploration); evaluation sends the mean. With
    ``config.action_frame="board"`` u_t is a board-frame delta, sent in the base frame through the board
    pose the stg_encoder perceived (``observation.stg.board_pose``).
    """

    config_class = StgPilqrConfig
    name = "stg_pilqr"

    def __init__(self, config: StgPilqrConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        T, dU, dX = config.horizon, config.action_dim, config.state_dim
        self.register_buffer("K", torch.zeros(T, dU, dX))
        self.register_buffer("k", torch.zeros(T, dU))
        self.register_buffer("chol", torch.eye(dU).repeat(T, 1, 1) * 1e-3)

    @classmethod
    def from_tvlg(cls, config: StgPilqrConfig, tvlg: TVLG) -> "StgPilqrPolicy":
        if (tvlg.T, tvlg.dU, tvlg.dX) != (config.horizon, config.action_dim, config.state_dim):
            raise ValueError(
                f"TVLG T={tvlg.T} dU={tvlg.dU} dX={tvlg.dX} does not match the config "
                f"(horizon={config.horizon}, action_dim={config.action_dim}, state_dim={config.state_dim})"
            )
        policy = cls(config)
        policy.K.copy_(torch.as_tensor(tvlg.K))
        policy.k.copy_(torch.as_tensor(tvlg.k))
        policy.chol.copy_(torch.as_tensor(tvlg.chol))
        return policy

    def to_tvlg(self) -> TVLG:
        chol = self.chol.double().cpu().numpy()
        return TVLG(
            self.K.double().cpu().numpy(), self.k.double().cpu().numpy(), chol.transpose(0, 2, 1) @ chol
        )

    def action_at(self, t: int, batch: dict[str, Tensor]) -> Tensor:
        if PILQR_STATE not in batch:
            raise KeyError(
                f"{PILQR_STATE} missing from the batch (keys {sorted(batch)}): load the policy's saved "
                "preprocessor (make_pre_post_processors with pretrained_path), it assembles the state"
            )
        x = batch[PILQR_STATE].to(self.K.dtype)
        u = x @ self.K[t].T + self.k[t]
        if self.config.sample:
            u = u + torch.randn_like(u) @ self.chol[t]
        if self.config.action_frame == "board":
            u = torch.einsum("bij,bj->bi", self.board_to_base(batch), u)
        return u

    def board_to_base(self, batch: dict[str, Tensor]) -> Tensor:
        """[B, 7, 7]: each batch entry's board-frame action as its base-frame action (`board_to_base_maps`,
        through the perceived board pose, at the plate's quaternion in ``observation.state``)."""
        missing = [k for k in (BOARD_POSE, OBS_STATE) if k not in batch]
        if missing:
            raise KeyError(
                f"{missing} missing from the batch (keys {sorted(batch)}): a board-frame stg_pilqr "
                "policy needs the robot's state and the stg_encoder step of its saved preprocessor, run "
                "on the camera stream (an already-encoded dataset has no board pose)"
            )
        poses = batch[BOARD_POSE].double().cpu().numpy().reshape(-1, 7)
        maps = board_to_base_maps(
            [Pose(p[:3], p[3:]) for p in poses], batch[OBS_STATE].double().cpu().numpy()
        )
        return torch.as_tensor(maps, dtype=self.K.dtype, device=self.K.device)

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        """Negative log-likelihood of a batch's actions under the controller at its frame indices."""
        idx = self.frame_steps(batch)
        x = batch[PILQR_STATE].to(self.K.dtype)
        mean = torch.einsum("bij,bj->bi", self.K[idx], x) + self.k[idx]
        action = batch["action"].to(self.K.dtype)
        if self.config.action_frame == "board":  # the map is orthogonal: the same likelihood in either frame
            action = torch.einsum("bji,bj->bi", self.board_to_base(batch), action)
        dist = torch.distributions.MultivariateNormal(mean, scale_tril=self.chol[idx].transpose(-1, -2))
        loss = -dist.log_prob(action).mean()
        return loss, {"nll": loss.item()}
