"""The clothing-state SVC: synthetic shapes with a known answer, persistence, bad input, the shipped model."""

import cv2
import numpy as np
import pytest

from lerobot_fold.classify.board_frame import N_STATE_FEATURES, BoardView, mask_in_board_frame, state_features
from lerobot_fold.classify.classifier import DEFAULT_MODEL, ClothingStateClassifier
from lerobot_fold.geometry.camera import CameraIntrinsics
from lerobot_fold.geometry.transforms import matrix_from_quat
from lerobot_fold.sim.cameras import camera_extrinsics, look_at_quat

# A camera 0.6 m straight above the middle panel: image right is the board's +x, image up its +y.
EYE = np.array([0.0, 0.12, 0.6])
OVERHEAD = BoardView(
    CameraIntrinsics.from_fovy(320, 240),
    camera_extrinsics(EYE, matrix_from_quat(look_at_quat(EYE, np.array([0.0, 0.12, 0.0])))).inverse(),
)

TSHIRT = np.array(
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
LEFT_FOLDED = np.array([[-15, -50], [40, -50], [70, -30], [55, -5], [40, -15], [40, 60], [-15, 60]], float)


def shape_mask(poly: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The polygon at a random rotation (±25°), scale (0.7-1.3) and position, with jittered vertices."""
    a, s = np.deg2rad(rng.uniform(-25, 25)), rng.uniform(0.7, 1.3)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    pts = (poly + rng.normal(0, 2.0, poly.shape)) * s @ R.T + rng.uniform([120, 100], [200, 140])
    m = np.zeros((240, 320), np.uint8)
    cv2.fillPoly(m, [pts.round().astype(np.int32)], 1)
    return m.astype(bool)


def dataset(n: int, seed: int):
    rng = np.random.default_rng(seed)
    masks, labels = [], []
    for i in range(n):
        correct = i % 2 == 0
        masks.append(shape_mask(LEFT_FOLDED if correct else TSHIRT, rng))
        labels.append(correct)
    X = np.stack([state_features(mask_in_board_frame(m, OVERHEAD)) for m in masks])
    return X, np.array(["left_fold"] * n), np.array(labels)


def test_separates_folded_from_unfolded_shapes_on_held_out_samples(tmp_path):
    X, folds, y = dataset(80, seed=0)
    clf = ClothingStateClassifier.fit(X, folds, y)
    Xt, ft, yt = dataset(60, seed=1)
    assert (clf.predict(Xt, ft) == yt).mean() >= 0.95
    # Persistence: the loaded model predicts the same.
    path = clf.save(tmp_path / "svc.joblib")
    again = ClothingStateClassifier.load(path)
    assert np.array_equal(again.predict(Xt, ft), clf.predict(Xt, ft))
    assert path.with_suffix(".json").exists()
    rng = np.random.default_rng(5)
    assert again.is_correct(shape_mask(LEFT_FOLDED, rng), "left_fold", OVERHEAD)
    assert not again.is_correct(shape_mask(TSHIRT, rng), "left_fold", OVERHEAD)
    assert again.is_correct(
        mask_in_board_frame(shape_mask(LEFT_FOLDED, rng), OVERHEAD), "left_fold"
    )  # board frame
    with pytest.raises(ValueError, match="no model for fold"):
        again.is_correct(shape_mask(TSHIRT, rng), "mid_fold", OVERHEAD)
    with pytest.raises(ValueError, match="no view was given"):  # a camera's mask needs its view
        again.is_correct(shape_mask(TSHIRT, rng), "left_fold")


def test_bad_training_input_is_refused():
    X, folds, y = dataset(10, seed=2)
    with pytest.raises(ValueError, match="only correct"):
        ClothingStateClassifier.fit(X, folds, np.ones(10, bool))
    bad = X.copy()
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        ClothingStateClassifier.fit(bad, folds, y)
    with pytest.raises(ValueError, match=f"N x {N_STATE_FEATURES}"):
        ClothingStateClassifier.fit(X[:, :10], folds, y)
    with pytest.raises(FileNotFoundError, match="lerobot-fold-classifier train"):
        ClothingStateClassifier.load("/nonexistent/svc.joblib")


def test_shipped_model_loads_and_knows_every_fold():
    clf = ClothingStateClassifier.load()
    assert DEFAULT_MODEL.is_file()
    assert set(clf.models) == {"left_fold", "right_fold", "mid_fold"}
    assert clf.meta["n_samples"] > 500


@pytest.mark.slow
def test_shipped_model_on_a_held_out_session():
    """A garment session on seeds the shipped model never saw, named cameras and random views."""
    import tempfile

    from lerobot_fold.classify.dataset import session_features
    from lerobot_fold.renders.clothing_sessions import render_session

    clf = ClothingStateClassifier.load()
    assert 300 not in clf.meta["seeds"] and clf.meta["labels"] == "simulator"
    with tempfile.TemporaryDirectory() as d, np.load(render_session(("shorts", 300, 2, d))) as z:
        pred = clf.predict(session_features(z), z["fold"])
        truth = z["correct"]  # the simulator's fold metric
    # One session (48 masks, a quarter of them correct states): the shipped model classifies all 48
    # right (held-out seeds 200-205: 96.2%, docs/benchmarks.md); the model of commit 1ef9322 (2026-12-12),
    # on the camera masks, was guarded at 0.7 here.
    balanced = 0.5 * (pred[truth].mean() + (~pred[~truth]).mean())
    assert balanced >= 0.9, balanced
