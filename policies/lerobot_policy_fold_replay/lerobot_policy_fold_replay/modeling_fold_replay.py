"""The replay policy: u_t = k_t (a time-varying policy whose feedback gains are zero)."""

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor

from lerobot_policy_fold_replay.configuration_fold_replay import FoldReplayConfig


class FoldReplayPolicy(PreTrainedPolicy):
    """Sends ``actions[t]`` at step t of an episode (``reset()`` sets t to 0), zeros past the horizon."""

    config_class = FoldReplayConfig
    name = "fold_replay"

    def __init__(self, config: FoldReplayConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.register_buffer("actions", torch.zeros(config.horizon, config.action_dim))
        # Episodes each step of the mean was averaged over (for inspection).
        self.register_buffer("counts", torch.zeros(config.horizon))
        self._t = 0

    @classmethod
    def from_actions(cls, config: FoldReplayConfig, actions: Tensor, counts: Tensor) -> "FoldReplayPolicy":
        policy = cls(config)
        policy.actions.copy_(actions)
        policy.counts.copy_(counts)
        return policy

    def get_optim_params(self) -> dict:
        return {}

    def reset(self) -> None:
        self._t = 0

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        n = next(v.shape[0] for v in batch.values() if isinstance(v, Tensor))
        if self._t < self.config.horizon:
            a = self.actions[self._t]
        else:
            a = torch.zeros(self.config.action_dim, device=self.actions.device)
        self._t += 1
        return a.unsqueeze(0).expand(n, -1).clone()

    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        return self.select_action(batch).unsqueeze(1)

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        """Mean squared error of the replayed actions against a batch's actions at its frame indices."""
        idx = batch["frame_index"].long().clamp(max=self.config.horizon - 1).view(-1)
        loss = torch.nn.functional.mse_loss(self.actions[idx], batch["action"])
        return loss, {"mse": loss.item()}
