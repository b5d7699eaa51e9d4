"""Training-pair augmentation: each view of a pair gets its own colour jitter and a random similarity
warp (rotation about the image centre, scale, shift), its pixels carried along.

The scenes give a few thousand views of ten-odd worlds; the network learns them by heart (2.3 px
median on training scenes against 6.2 px on held-out ones, docs/experiments/descriptor_training.md and
docs/deviations.md). A warp shows the same board from a new roll, distance and framing, and the colour
jitter (torchvision's ColorJitter) a new camera, without rendering. The correspondences stay exact: a
pixel u of a view is at M [u, 1] in its warped image; the ones warped out of the frame are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch
from torchvision.transforms import v2


@dataclass(frozen=True)
class AugmentConfig:
    """Args:
    enabled: augment training pairs at all.
    rotate_deg: rotation drawn from ±this; scale: (min, max) zoom; shift: the largest shift, as a share
        of the image size.
    brightness, contrast, saturation, hue: torchvision ColorJitter strengths.
    """

    enabled: bool = False
    rotate_deg: float = 12.0
    scale: tuple[float, float] = (0.85, 1.2)
    shift: float = 0.08
    brightness: float = 0.25
    contrast: float = 0.25
    saturation: float = 0.2
    hue: float = 0.03

    def __post_init__(self):
        if not 0 < self.scale[0] <= self.scale[1]:
            raise ValueError(f"scale={self.scale} must be (min, max) with 0 < min <= max")


def random_similarity(rng: np.random.Generator, cfg: AugmentConfig, width: int, height: int) -> np.ndarray:
    """A 2 x 3 affine matrix: rotation and scale about the image centre, then a shift."""
    angle = rng.uniform(-cfg.rotate_deg, cfg.rotate_deg)
    scale = rng.uniform(*cfg.scale)
    M = cv2.getRotationMatrix2D((width / 2.0, height / 2.0), angle, scale)
    M[:, 2] += rng.uniform(-cfg.shift, cfg.shift, 2) * (width, height)
    return M


def warp_pixels(uv: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Pixels (N x 2, u v) mapped by the 2 x 3 affine ``M`` (float)."""
    return np.asarray(uv, float) @ M[:, :2].T + M[:, 2]


def inside(uv: np.ndarray, width: int, height: int) -> np.ndarray:
    return (uv[:, 0] >= 0) & (uv[:, 0] <= width - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= height - 1)


class PairAugmenter:
    """Warps and jitters both views of a training pair, keeping the pixel pairs that stay in frame."""

    def __init__(self, cfg: AugmentConfig, rng: np.random.Generator):
        self.cfg, self.rng = cfg, rng
        self.jitter = v2.ColorJitter(cfg.brightness, cfg.contrast, cfg.saturation, cfg.hue)

    def view(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One view's warped, colour-jittered image and its warp."""
        h, w = rgb.shape[:2]
        M = random_similarity(self.rng, self.cfg, w, h)
        warped = cv2.warpAffine(rgb, M, (w, h), flags=cv2.INTER_LINEAR, borderValue=(127, 127, 127))
        jittered = self.jitter(torch.from_numpy(warped).permute(2, 0, 1)).permute(1, 2, 0).numpy()
        return np.ascontiguousarray(jittered), M

    def __call__(self, rgb_a, rgb_b, matches_a, matches_b, non_matches_a, non_matches_b):
        """The pair of `PairSampler.sample`, augmented (same layout; pixels as (u, v) int arrays)."""
        (h, w), out = rgb_a.shape[:2], []
        rgb_a, M_a = self.view(rgb_a)
        rgb_b, M_b = self.view(rgb_b)
        for a, b in ((matches_a, matches_b), (non_matches_a, non_matches_b)):
            a, b = warp_pixels(a, M_a), warp_pixels(b, M_b)
            keep = inside(a, w, h) & inside(b, w, h)
            out += [np.round(a[keep]).astype(int), np.round(b[keep]).astype(int)]
        return (rgb_a, rgb_b, *out)
