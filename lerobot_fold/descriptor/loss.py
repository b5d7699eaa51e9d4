"""The pixel-wise contrastive loss of Dense Object Nets, in the paper's form and the reference code's.

Eq. (2) of the paper (Sec. III-A-2); Dense Object Nets: Florence et al., arXiv 1806.08756.

For descriptor images D_a, D_b (D x H x W) and pixel pairs: matches (u_a, u_b) pull together with
``||D_a(u_a) - D_b(u_b)||²``; non-matches push apart with a hinge at margin ξ:

- ``paper``:      max(0, ξ - ||d_a - d_b||)²        (the paper's Eq. (2))
- ``reference``:  max(0, ξ - ||d_a - d_b||²)        (pytorch-dense-correspondence's default)

Hard-negative scaling (as the reference code): the non-match term is averaged over the hard negatives
only (those with a non-zero hinge), so it does not fade as most negatives become easy.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

VARIANTS = ("paper", "reference")


@dataclass(frozen=True)
class ContrastiveLossConfig:
    """Args:
    variant: ``paper`` or ``reference`` (see the module docstring).
    margin: ξ of Eq. (2) of the paper.
    non_match_weight: weight of the non-match term against the match term.
    hard_negative_scaling: average the non-match term over hard negatives (else over all).
    """

    variant: str = "paper"
    margin: float = 0.5
    non_match_weight: float = 1.0
    hard_negative_scaling: bool = True

    def __post_init__(self):
        if self.variant not in VARIANTS:
            raise ValueError(f"variant={self.variant!r}; choose one of {VARIANTS}")
        if self.margin <= 0:
            raise ValueError(f"margin={self.margin} must be > 0")


def gather(descriptors: torch.Tensor, uv: torch.Tensor) -> torch.Tensor:
    """Descriptors (N x D) at integer pixels ``uv`` (N x 2, u column, v row) of one D x H x W image."""
    u, v = uv[:, 0].long(), uv[:, 1].long()
    return descriptors[:, v, u].T


def pixelwise_contrastive_loss(
    d_a: torch.Tensor,
    d_b: torch.Tensor,
    matches_a: torch.Tensor,
    matches_b: torch.Tensor,
    non_matches_a: torch.Tensor,
    non_matches_b: torch.Tensor,
    config: ContrastiveLossConfig = ContrastiveLossConfig(),
) -> tuple[torch.Tensor, dict]:
    """Loss of one image pair (D x H x W descriptor images; pixel lists N x 2 as (u, v)) and its parts.

    Eq. (2) of the paper: matches by its first case, non-matches by its second (``variant``).
    """
    match_dist2 = (gather(d_a, matches_a) - gather(d_b, matches_b)).pow(2).sum(-1)
    match_loss = match_dist2.mean() if len(match_dist2) else d_a.sum() * 0.0
    diff = gather(d_a, non_matches_a) - gather(d_b, non_matches_b)
    if config.variant == "paper":
        hinge = torch.clamp(config.margin - diff.pow(2).sum(-1).clamp_min(1e-12).sqrt(), min=0.0).pow(2)
    else:
        hinge = torch.clamp(config.margin - diff.pow(2).sum(-1), min=0.0)
    hard = (hinge > 0).sum()
    if config.hard_negative_scaling:
        non_match_loss = hinge.sum() / hard.clamp_min(1)
    else:
        non_match_loss = hinge.mean() if len(hinge) else d_a.sum() * 0.0
    loss = match_loss + config.non_match_weight * non_match_loss
    return loss, {
        "match": float(match_loss.detach()),
        "non_match": float(non_match_loss.detach()),
        "hard_negatives": int(hard),
        "non_matches": int(len(hinge)),
    }
