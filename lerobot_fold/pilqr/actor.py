"""The TVLG as a TorchRL policy: a `TensorDictModule` that reads the state and step count and writes its
noise."""

from __future__ import annotations

import numpy as np
import torch
from tensordict.nn import TensorDictModule
from torch import nn

from lerobot_fold.pilqr.tvlg import TVLG, check_finite
from lerobot_fold.utils.validation import require_integer


class TVLGActor(nn.Module):
    """u = K_t x + k_t + C_tᵀ ε, t = the env's ``step_count`` (clamped to the horizon); returns (u, ε).

    A draw from the paper's Eq. (10), ε kept because PILQR (Chebotar et al., arXiv 1703.03078) replays it.
    ε is drawn from the actor's generator (seeded ``seed``, `reseed`), or read from ``noise`` [T, dU] (one
    rollout's, `round_noise`); ``deterministic=True`` sends the mean action (ε = 0), as in evaluation.
    """

    def __init__(
        self, policy: TVLG, seed: int = 0, deterministic: bool = False, noise: np.ndarray | None = None
    ):
        super().__init__()
        if not isinstance(policy, TVLG):
            raise ValueError(f"TVLGActor policy must be a TVLG, got {type(policy).__name__}")
        self.register_buffer("K", torch.empty(0))
        self.register_buffer("k", torch.empty(0))
        self.register_buffer("chol", torch.empty(0))
        self.load_policy(policy)
        if noise is not None and tuple(np.shape(noise)) != (policy.T, policy.dU):
            raise ValueError(
                f"noise of shape {np.shape(noise)}: one rollout's ε is [T, dU] = [{policy.T}, {policy.dU}]"
            )
        if noise is not None:
            check_finite(
                "TVLGActor noise",
                np.asarray(noise, dtype=np.float64),
                hint="give the ε a rollout was sampled with",
            )
        self.noise = None if noise is None else torch.as_tensor(noise, dtype=torch.float64)
        self.deterministic = deterministic
        self.generator = torch.Generator().manual_seed(seed)

    def load_policy(self, policy: TVLG) -> None:
        if not isinstance(policy, TVLG):
            raise ValueError(f"TVLGActor.load_policy takes a TVLG, got {type(policy).__name__}")
        self.K = torch.as_tensor(policy.K)
        self.k = torch.as_tensor(policy.k)
        self.chol = torch.as_tensor(policy.chol)

    def reseed(self, seed: int) -> None:
        self.generator.manual_seed(seed)

    def forward(
        self, observation: torch.Tensor, step_count: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        x = observation.to(torch.float64)
        t = step_count.reshape(x.shape[:-1]).long().clamp(0, self.K.shape[0] - 1)
        u = torch.einsum("...ij,...j->...i", self.K[t], x) + self.k[t]
        if self.deterministic:
            eps = torch.zeros_like(u)
        elif self.noise is not None:
            eps = self.noise[t]
        else:
            eps = torch.randn(u.shape, generator=self.generator, dtype=torch.float64)
        if not self.deterministic:
            u = u + torch.einsum("...j,...ji->...i", eps, self.chol[t])
        return u.to(observation.dtype), eps.to(observation.dtype)


def round_noise(seed: int, width: int, horizon: int, action_dim: int) -> np.ndarray:
    """The exploration noise ε [width, horizon, dU] of a round of ``width`` rollouts seeded ``seed``: the
    draws an actor seeded ``seed`` makes stepping the ``width`` envs together, one [width, dU] per step."""
    require_integer("round_noise", 1, width=width, horizon=horizon, action_dim=action_dim)
    generator = torch.Generator().manual_seed(seed)
    steps = [
        torch.randn((width, action_dim), generator=generator, dtype=torch.float64) for _ in range(horizon)
    ]
    return torch.stack(steps, 1).numpy()


def tvlg_module(actor: TVLGActor) -> TensorDictModule:
    return TensorDictModule(actor, in_keys=["observation", "step_count"], out_keys=["action", "noise"])
