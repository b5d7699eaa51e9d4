"""Clothing-state features: shape, invariances, bad input."""

import cv2
import numpy as np
import pytest

from lerobot_fold.classify import N_FEATURES, clothing_features, hu_moments


def tshirt_mask(size=(240, 320), centre=(160, 120), scale=1.0, angle_deg=0.0):
    body = (
        np.array(
            [
                [-40, -50],
                [40, -50],
                [70, -30],
                [55, -5],
                [40, -15],
                [40, 60],
                [-40, 60],
                [-40, -15],
                [-55, -5],
                [-70, -30],
            ],
            float,
        )
        * scale
    )
    a = np.deg2rad(angle_deg)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    pts = (body @ R.T + centre).round().astype(np.int32)
    m = np.zeros(size, np.uint8)
    cv2.fillPoly(m, [pts], 1)
    return m.astype(bool)


def test_hu_moments_are_rotation_and_scale_invariant():
    ref = hu_moments(tshirt_mask())
    for angle, scale in ((37, 1.0), (90, 1.0), (0, 1.5), (-20, 0.8)):
        h = hu_moments(tshirt_mask(angle_deg=angle, scale=scale, size=(400, 400), centre=(200, 200)))
        np.testing.assert_allclose(h[:3], ref[:3], rtol=0.01)  # log10 units: 1% of ~10 decades
        assert abs(h[3] - ref[3]) < 0.5  # h4 ~ 1e-7 is sensitive to rasterisation at small scales
    other = hu_moments(np.pad(np.ones((20, 120), bool), 50))  # a long strip is not a T-shirt
    assert np.abs(other[:2] - ref[:2]).max() > 0.3


def test_clothing_features_layout_and_translation_invariance():
    f = clothing_features(tshirt_mask())
    assert f.shape == (N_FEATURES,) == (67,) and np.all(np.isfinite(f))
    g = clothing_features(tshirt_mask(centre=(120, 140)))
    np.testing.assert_allclose(f, g, atol=1e-9)
    areas = f[0:60:5]
    assert areas.sum() == pytest.approx(1.0)  # the 12 sectors partition the mask
    folded = tshirt_mask() & ~(np.arange(320)[None, :] < 150)  # left side folded away
    assert np.abs(clothing_features(folded)[:60] - f[:60]).max() > 0.05


def test_empty_or_malformed_mask_is_refused():
    with pytest.raises(ValueError, match="empty"):
        clothing_features(np.zeros((40, 40), bool))
    with pytest.raises(ValueError, match="H x W"):
        clothing_features(np.zeros((40, 40, 3), bool))


def test_radial_bins_turn_with_the_garment():
    """With bins from the principal direction, a rotated garment gives the same sector features."""
    from lerobot_fold.classify.features import N_BINS, principal_direction

    ref = tshirt_mask(size=(400, 400), centre=(200, 200), angle_deg=10)
    base = clothing_features(ref, bin_origin="principal")
    for angle in (55, 100, -70):
        turned = tshirt_mask(size=(400, 400), centre=(200, 200), angle_deg=10 + angle)
        f = clothing_features(turned, bin_origin="principal")
        areas, ref_areas = f[: N_BINS * 5 : 5], base[: N_BINS * 5 : 5]
        assert np.abs(areas - ref_areas).max() < 0.01
        d = np.deg2rad(angle)  # image angles are clockwise (v down); principal_direction is counter-clockwise
        delta = np.mod(principal_direction(ref) - principal_direction(turned) - d + np.pi, 2 * np.pi) - np.pi
        assert abs(delta) < np.deg2rad(5.0)  # the axis of a T-shirt (near-isotropic second moments) is soft
        # Image-anchored bins do not turn: their area shares change.
        fixed = clothing_features(turned, bin_origin="image")[: N_BINS * 5 : 5]
        assert np.abs(fixed - clothing_features(ref, bin_origin="image")[: N_BINS * 5 : 5]).max() > 0.02
