"""Saliency, optical flow and the refined flow on synthetic scenes with known answers."""

import cv2
import numpy as np
import pytest

from lerobot_fold.perception import (
    FlowConfig,
    RefinedFlowConfig,
    compute_flow,
    edge_flags,
    refined_flow,
    spectral_residual_saliency,
)


def texture(h, w, seed=0, scale=4):
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 255, (h // scale + 1, w // scale + 1, 3)).astype(np.uint8)
    return cv2.GaussianBlur(cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)[:h, :w], (5, 5), 1.0)


def test_saliency_peaks_on_an_odd_blob_in_a_regular_texture():
    h, w = 240, 320
    vv, uu = np.mgrid[0:h, 0:w]
    stripes = (127 + 60 * np.sin(uu / 3.0)).astype(np.uint8)
    img = np.repeat(stripes[..., None], 3, axis=2)
    cv2.circle(img, (230, 70), 18, (255, 255, 255), -1)
    s = spectral_residual_saliency(img)
    assert s.shape == (h, w) and s.dtype == np.float32
    assert s.min() >= 0 and s.max() == pytest.approx(1.0, abs=1e-6)
    v, u = np.unravel_index(np.argmax(s), s.shape)
    assert np.hypot(u - 230, v - 70) < 25
    blob = (uu - 230) ** 2 + (vv - 70) ** 2 < 18**2
    assert s[blob].mean() > 3 * s[~blob].mean()


def test_saliency_of_a_constant_image_is_zero_and_bad_input_is_refused():
    assert np.all(spectral_residual_saliency(np.full((60, 80, 3), 90, np.uint8)) == 0)
    with pytest.raises(ValueError, match="uint8"):
        spectral_residual_saliency(np.zeros((60, 80, 3), np.float32))
    with pytest.raises(ValueError, match="shape"):
        spectral_residual_saliency(np.zeros((60, 80, 4), np.uint8))
    with pytest.raises(ValueError, match="shape"):
        spectral_residual_saliency(np.zeros((0, 0, 3), np.uint8))


@pytest.mark.parametrize(
    "config,tol",
    [(FlowConfig("dis", "medium"), 0.3), (FlowConfig("dis", "fast"), 0.5), (FlowConfig("farneback"), 0.5)],
)
def test_flow_of_a_known_translation(config, tol):
    big = texture(300, 400, seed=1)
    dx, dy = 3, 2
    prev, curr = big[20:260, 20:340], big[20 - dy : 260 - dy, 20 - dx : 340 - dx]  # content moves by (+3, +2)
    flow = compute_flow(prev, curr, config)
    assert flow.shape == (240, 320, 2) and flow.dtype == np.float32
    epe = np.linalg.norm(flow[30:-30, 30:-30] - [dx, dy], axis=-1)
    assert np.median(epe) < tol, np.median(epe)


def test_flow_config_and_frame_checks():
    with pytest.raises(ValueError, match="method"):
        FlowConfig("flownet2")
    with pytest.raises(ValueError, match="TorchScript"):
        FlowConfig("torchscript", weights=None)
    with pytest.raises(ValueError, match="differ in size"):
        compute_flow(np.zeros((60, 80, 3), np.uint8), np.zeros((60, 90, 3), np.uint8))


def moving_square_pair(shift=(4, 3)):
    h, w = 240, 320
    bg = (texture(h, w, seed=2).astype(np.float32) * 0.4 + 60).astype(np.uint8)  # dull, low-contrast table
    fg = texture(80, 80, seed=3, scale=6)
    prev, curr = bg.copy(), bg.copy()
    x0, y0 = 140, 90
    prev[y0 : y0 + 80, x0 : x0 + 80] = fg
    curr[y0 + shift[1] : y0 + shift[1] + 80, x0 + shift[0] : x0 + shift[0] + 80] = fg
    truth = np.zeros((h, w), bool)
    truth[y0 + shift[1] : y0 + shift[1] + 80, x0 + shift[0] : x0 + shift[0] + 80] = True
    return prev, curr, truth


def test_refined_flow_segments_the_moving_object():
    prev, curr, truth = moving_square_pair()
    cfg = RefinedFlowConfig(lam=2.0, eps=0.5)
    out = refined_flow(prev, curr, cfg)
    assert out.score.min() >= 0 and out.score.max() < 1
    assert np.all(out.score[~out.contours] == 0)
    assert np.all(np.linalg.norm(out.refined[out.mask], axis=-1) >= cfg.threshold - 1e-6)
    iou = (out.mask & truth).sum() / (out.mask | truth).sum()
    assert iou > 0.5, iou
    assert cfg.threshold == pytest.approx(np.log(2) / 2.0)


def test_edge_flags_mark_edges_touching_the_moving_segment():
    mask = np.zeros((50, 50), bool)
    mask[10:20, 10:20] = True
    verts = np.array([[15, 15], [40, 40], [45, 5], [22, 15]])
    flags = edge_flags(mask, verts, [(0, 1), (1, 2), (2, 3), (3, 1)], radius_px=3)
    assert flags.tolist() == [True, False, True, True]
    assert edge_flags(mask, verts, [(1, 2)], radius_px=0).tolist() == [False]


def test_a_user_supplied_torchscript_flow_network_plugs_in(tmp_path):
    import torch

    class Shift(torch.nn.Module):  # "flow" = (mean red difference, 2): enough to see both inputs arrive
        def forward(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
            dx = (b[:, 0:1] - a[:, 0:1]).mean() * torch.ones_like(a[:, 0:1])
            return torch.cat([dx, 2 * torch.ones_like(dx)], dim=1)

    path = tmp_path / "flow.pt"
    torch.jit.script(Shift()).save(str(path))
    prev = np.zeros((32, 40, 3), np.uint8)
    curr = prev.copy()
    curr[..., 0] = 255
    flow = compute_flow(prev, curr, FlowConfig("torchscript", weights=str(path)))
    assert flow.shape == (32, 40, 2) and flow.dtype == np.float32
    np.testing.assert_allclose(flow[..., 0], 1.0, atol=1e-6)
    np.testing.assert_allclose(flow[..., 1], 2.0)
