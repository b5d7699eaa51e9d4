"""Clothing-state features (paper Sec. III-A-3): 12 radial-bin region features + the 7 Hu moments."""

from __future__ import annotations

import cv2
import numpy as np

from lerobot_fold.perception.images import require_mask

N_BINS = 12
BIN_FEATURES = ("area", "perimeter", "eccentricity", "orientation", "critical_points")
N_FEATURES = N_BINS * len(BIN_FEATURES) + 7


def _region_features(region: np.ndarray, total_area: float) -> list[float]:
    """Area and perimeter (scale-normalised), eccentricity, orientation / π (major axis, counter-clockwise
    from +u), polygon corner count of a region: one radial bin's features of Sec. III-A-3 of the paper."""
    area = float(region.sum())
    if area == 0:
        return [0.0] * len(BIN_FEATURES)
    contours, _ = cv2.findContours(region.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    perimeter = sum(cv2.arcLength(c, True) for c in contours)
    corners = sum(len(cv2.approxPolyDP(c, 0.02 * cv2.arcLength(c, True), True)) for c in contours)
    m = cv2.moments(region.astype(np.uint8), binaryImage=True)
    mu20, mu02, mu11 = m["mu20"] / area, m["mu02"] / area, m["mu11"] / area
    spread = np.sqrt(((mu20 - mu02) / 2) ** 2 + mu11**2)
    l1, l2 = (mu20 + mu02) / 2 + spread, (mu20 + mu02) / 2 - spread
    ecc = float(np.sqrt(1 - l2 / l1)) if l1 > 1e-12 else 0.0
    orientation = -0.5 * np.arctan2(2 * mu11, mu20 - mu02) / np.pi  # counter-clockwise, v up
    return [area / total_area, perimeter / np.sqrt(total_area), ecc, float(orientation), float(corners)]


HU_FLOOR = 1e-12


def hu_moments(mask: np.ndarray) -> np.ndarray:
    """The 7 Hu moments of a binary mask, log-scaled as sign(h)·log10(1 + |h|/1e-12).

    Hu (1962) invariants of the normalised central moments of Eqs. (4) and (5) of the paper (Sec. III-A-3).

    The usual −sign(h)·log10|h| explodes and flips sign for the near-zero h7 of a symmetric garment;
    this scaling is smooth through 0 and equals sign(h)(log10|h| + 12) for |h| >> 1e-12.
    """
    m = require_mask(mask, nonempty=True)
    hu = cv2.HuMoments(cv2.moments(m.astype(np.uint8), binaryImage=True)).ravel()
    return np.sign(hu) * np.log10(1 + np.abs(hu) / HU_FLOOR)


BIN_ORIGINS = ("principal", "image")


def principal_direction(mask: np.ndarray) -> float:
    """Angle (rad, counter-clockwise from +u with v up) of the mask's major axis, pointing to its heavier
    side (positive third moment along the axis), so the direction turns with the garment."""
    mask = require_mask(mask, nonempty=True)
    m = cv2.moments(mask.astype(np.uint8), binaryImage=True)
    theta = 0.5 * np.arctan2(-2 * m["mu11"], m["mu20"] - m["mu02"])  # v down -> counter-clockwise
    v, u = np.nonzero(mask)
    along = (u - u.mean()) * np.cos(theta) - (v - v.mean()) * np.sin(theta)
    return float(theta if np.sum(along**3) >= 0 else theta + np.pi)


def clothing_features(mask: np.ndarray, bin_origin: str = "image") -> np.ndarray:
    """1-D float64 features of a garment mask (H x W, bool or 0/1): 12 bins x 5 region features, then
    7 Hu moments.

    Bins are 30° sectors around the mask centroid (Eq. (3) of the paper, Sec. III-A-3), counter-clockwise
    in the image (v down). They start along the image +u axis (``bin_origin="image"``, the default), or
    along the mask's principal direction (``"principal"``: the features then turn with the garment, like
    the Hu moments; on held-out views it classified worse, 0.82 against 0.87, see docs/benchmarks.md). A
    bin's orientation feature is measured from the same origin.
    ``ValueError`` for an empty or non-2-D mask.
    """
    m = require_mask(mask, nonempty=True)
    total = float(m.sum())
    if bin_origin not in BIN_ORIGINS:
        raise ValueError(f"bin_origin={bin_origin!r}; choose one of {BIN_ORIGINS}")
    origin = principal_direction(m) if bin_origin == "principal" else 0.0
    v, u = np.nonzero(m)
    cu, cv_ = u.mean(), v.mean()
    vv, uu = np.mgrid[0 : m.shape[0], 0 : m.shape[1]]
    angle = np.mod(np.arctan2(-(vv - cv_), uu - cu) - origin, 2 * np.pi)
    sector = np.minimum((angle / (2 * np.pi / N_BINS)).astype(int), N_BINS - 1)
    feats: list[float] = []
    for b in range(N_BINS):
        region = _region_features(m & (sector == b), total)
        if region[0] > 0:  # an axis' orientation from the origin, in [-1/2, 1/2) (units of π)
            region[3] = float(np.mod(region[3] - origin / np.pi + 0.5, 1.0) - 0.5)
        feats += region
    return np.concatenate([np.array(feats), hu_moments(m)])
