"""The stg_pilqr policy: the TVLG PILQR learned, as buffers K [T, 7, 21], k [T, 7], chol Σ [T, 7, 7].

The time-dependent policy of the paper's Eq. (10), learned by PILQR (Chebotar et al., arXiv 1703.03078).
"""

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor

from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.utils.lerobot_policy import TimeIndexedPolicyMixin
from lerobot_policy_stg_pilqr.configuration_stg_pilqr import StgPilqrConfig
from lerobot_policy_stg_pilqr.keys import PILQR_STATE


class StgPilqrPolicy(TimeIndexedPolicyMixin, PreTrainedPolicy):
    """u_t = K_t x_t + k_t at step t of an episode (``reset()`` sets t = 0); zeros past the horizon.

    The mean of π_t(a_t | s_t) = N(K_t s_t + k_t, Σ_t), Eq. (10) of the paper.

    ``config.sample`` adds chol Σ_tᵀ ε (exploration); evaluation sends the mean.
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
            raise ValueError(f"TVLG T={tvlg.T} dU={tvlg.dU} dX={tvlg.dX} does not match the config "
                             f"(horizon={config.horizon}, action_dim={config.action_dim}, state_dim={config.state_dim})")
        policy = cls(config)
        policy.K.copy_(torch.as_tensor(tvlg.K))
        policy.k.copy_(torch.as_tensor(tvlg.k))
        policy.chol.copy_(torch.as_tensor(tvlg.chol))
        return policy

    def to_tvlg(self) -> TVLG:
        chol = self.chol.double().cpu().numpy()
        return TVLG(self.K.double().cpu().numpy(), self.k.double().cpu().numpy(), chol.transpose(0, 2, 1) @ chol)

    def action_at(self, t: int, batch: dict[str, Tensor]) -> Tensor:
        if PILQR_STATE not in batch:
            raise KeyError(f"{PILQR_STATE} missing from the batch (keys {sorted(batch)}): load the policy's saved "
                           "preprocessor (make_pre_post_processors with pretrained_path), it assembles the state")
        x = batch[PILQR_STATE].to(self.K.dtype)
        u = x @ self.K[t].T + self.k[t]
        if self.config.sample:
            u = u + torch.randn_like(u) @ self.chol[t]
        return u

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        """Negative log-likelihood of a batch's actions under the controller at its frame indices."""
        idx = self.frame_steps(batch)
        x = batch[PILQR_STATE].to(self.K.dtype)
        mean = torch.einsum("bij,bj->bi", self.K[idx], x) + self.k[idx]
        dist = torch.distributions.MultivariateNormal(mean, scale_tril=self.chol[idx].transpose(-1, -2))
        loss = -dist.log_prob(batch["action"].to(self.K.dtype)).mean()
        return loss, {"nll": loss.item()}
