"""The descriptor's training settings (`DescriptorTrainConfig`): data, pairs, loss, optimiser, checkpoints."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot_fold.descriptor.augmentation import AugmentConfig
from lerobot_fold.descriptor.loss import ContrastiveLossConfig
from lerobot_fold.perception.descriptor_network import DescriptorNetConfig
from lerobot_fold.utils.validation import (
    require_at_least,
    require_choice,
    require_in_range,
    require_non_negative,
    require_positive,
)

PRECISIONS = ("fp32", "bf16")
LOGGERS = ("csv", "tensorboard")


@dataclass
class DescriptorTrainConfig:
    """Args:
    steps: optimiser steps; pairs_per_step: image pairs per step.
    matches, non_matches_per_match: pixels per pair (the reference uses ~150 non-matches per match).
    min_non_match_px: a non-match lies at least this far from the true match.
    masked_non_match_share: share of non-matches drawn from view B's board region (the reference's
        masked non-matches: other board points, the ones a board match is confused with); the rest
        are drawn over the whole image (background non-matches) or near the match.
    local_non_match_share, local_radius_px: share of non-matches drawn within ``local_radius_px`` of
        the true match (and beyond ``min_non_match_px``): they push neighbouring pixels apart, which
        is what makes a match precise to a few pixels.
    cross_scene: share of pairs taken across two scenes (board matches only).
    lr, weight_decay, lr_decay, lr_decay_every: Adam and its step decay.
    checkpoint_every, log_every: in steps.
    seed; device: cpu (default) or cuda; threads: torch CPU threads (0 keeps torch's default).
    precision: fp32 (default) or bf16: the trunk under ``torch.autocast`` in bfloat16 (the head and
        the loss stay float32). The trunk about 2x, a step 1.6x as fast on a CPU with AMX; slower
        without bfloat16 instructions.
    logger: csv or tensorboard.
    init_weights: start from these weights (a .safetensors file or its folder; ``shipped`` for the
        shipped descriptor) instead of a random initialisation: fine-tuning on new views.
    augment: colour jitter and similarity warps of each view (`augmentation.AugmentConfig`).
    """

    steps: int = 1200
    pairs_per_step: int = 2
    matches: int = 400
    non_matches_per_match: int = 150
    min_non_match_px: float = 6.0
    masked_non_match_share: float = 0.3
    local_non_match_share: float = 0.2
    local_radius_px: float = 24.0
    cross_scene: float = 0.3
    lr: float = 3e-4
    weight_decay: float = 1e-4
    lr_decay: float = 0.9
    lr_decay_every: int = 250
    checkpoint_every: int = 250
    log_every: int = 25
    seed: int = 0
    device: str = "cpu"
    threads: int = 0
    precision: str = "fp32"
    logger: str = "csv"
    init_weights: str = ""
    net: DescriptorNetConfig = field(default_factory=DescriptorNetConfig)
    loss: ContrastiveLossConfig = field(default_factory=ContrastiveLossConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)

    def __post_init__(self):
        owner = "DescriptorTrainConfig"
        require_at_least(
            owner,
            1,
            steps=self.steps,
            pairs_per_step=self.pairs_per_step,
            matches=self.matches,
            non_matches_per_match=self.non_matches_per_match,
            lr_decay_every=self.lr_decay_every,
            checkpoint_every=self.checkpoint_every,
            log_every=self.log_every,
        )
        require_non_negative(
            owner,
            min_non_match_px=self.min_non_match_px,
            local_radius_px=self.local_radius_px,
            weight_decay=self.weight_decay,
            seed=self.seed,
            threads=self.threads,
        )
        shares = (self.masked_non_match_share, self.local_non_match_share)
        require_non_negative(owner, masked_non_match_share=shares[0], local_non_match_share=shares[1])
        if sum(shares) > 1:
            raise ValueError(
                f"{owner}: masked_non_match_share and local_non_match_share must be >= 0 "
                f"and sum to <= 1, got {shares}"
            )
        require_in_range(owner, "cross_scene", self.cross_scene, 0.0, 1.0)
        require_positive(owner, lr=self.lr)
        require_in_range(owner, "lr_decay", self.lr_decay, 0.0, 1.0)
        require_choice(f"{owner}.precision", self.precision, PRECISIONS)
        require_choice(f"{owner}.logger", self.logger, LOGGERS)
