"""What the non-gradient LeRobot policies of this project (``fold_replay``, ``stg_pilqr``) share.

Both act by the step t of the episode, hold the commanded pose past their horizon and are not
trained by gradient descent: `TrajectoryPolicyConfigMixin` answers LeRobot's config interface for
them, `TimeIndexedPolicyMixin` the policy interface (and a damaged ``model.safetensors`` named).
"""

from pathlib import Path

import torch
from lerobot.configs import NormalizationMode
from lerobot.optim.optimizers import AdamConfig
from torch import Tensor


def identity_normalization() -> dict[str, NormalizationMode]:
    """No normalisation of images, states or actions: the controllers act on metres and radians."""
    return dict.fromkeys(("VISUAL", "STATE", "ENV", "ACTION"), NormalizationMode.IDENTITY)


class TrajectoryPolicyConfigMixin:
    """A policy that acts on the current observation only and is not trained by gradient descent.

    Put it before ``PreTrainedConfig`` in the bases: no delta indices, a zero-rate Adam preset
    (LeRobot's interface asks for one), no scheduler.
    """

    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig(lr=0.0)

    def get_scheduler_preset(self) -> None:
        return None


class TimeIndexedPolicyMixin:
    """A policy whose action at step t of an episode is `action_at(t, batch)` (``reset()`` sets t = 0).

    Put it before ``PreTrainedPolicy`` in the bases; the config needs ``horizon`` and ``action_dim``.
    Past the horizon it sends zero deltas: the commanded pose is held.
    """

    _t: int = 0

    @classmethod
    def _load_as_safetensor(cls, model, model_file: str, map_location: str, strict: bool):
        """LeRobot's weights loader (``from_pretrained``); a missing or damaged ``model.safetensors``
        raises an error naming the file and what to do instead of safetensors' own."""
        from safetensors import SafetensorError

        todo = "re-train the policy or restore the file"
        if not Path(model_file).is_file():
            raise FileNotFoundError(f"the policy folder has no weights: {model_file} is missing; {todo}")
        try:
            return super()._load_as_safetensor(model, model_file, map_location, strict)
        except SafetensorError as exc:
            raise ValueError(f"the policy weights {model_file} are damaged ({exc}): {todo}") from exc

    def action_at(self, t: int, batch: dict[str, Tensor]) -> Tensor:
        """The (B, action_dim) action at step ``t`` < horizon."""
        raise NotImplementedError

    def get_optim_params(self) -> dict:
        return {}

    def reset(self) -> None:
        self._t = 0

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        t = self._t
        if t < self.config.horizon:
            action = self.action_at(t, batch)
        else:
            n = next(v.shape[0] for v in batch.values() if isinstance(v, Tensor) and v.ndim > 0)
            action = torch.zeros(n, self.config.action_dim, device=next(self.buffers()).device)
        self._t = t + 1
        return action

    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        return self.select_action(batch).unsqueeze(1)

    def frame_steps(self, batch: dict[str, Tensor]) -> Tensor:
        """The step t of every sample of a dataset batch (its frame index, clamped to the horizon)."""
        return batch["frame_index"].long().clamp(max=self.config.horizon - 1).view(-1)
