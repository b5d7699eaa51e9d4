"""The dense descriptor: loss on hand-computed tensors, correspondences on a synthetic scene, shipped
weights."""

import numpy as np
import pytest
import torch

from lerobot_fold.descriptor.correspondence import correspondences
from lerobot_fold.descriptor.loss import ContrastiveLossConfig, pixelwise_contrastive_loss
from lerobot_fold.geometry.camera import CameraIntrinsics, camera_depth, intersect_plane, project
from lerobot_fold.geometry.transforms import Pose, axis_angle_matrix, quat_from_matrix


def two_descriptor_images():
    d_a = torch.tensor([[[0.0, 1.0, 0.0]], [[0.0, 0.0, 0.0]]])  # D=2, H=1, W=3
    d_b = torch.tensor([[[0.0, 1.0, 0.3]], [[1.0, 0.0, 0.4]]])
    matches_a = torch.tensor([[0, 0], [1, 0]])
    matches_b = torch.tensor([[0, 0], [1, 0]])
    non_a = torch.tensor([[2, 0], [0, 0]])
    non_b = torch.tensor([[2, 0], [1, 0]])
    return d_a, d_b, matches_a, matches_b, non_a, non_b


@pytest.mark.parametrize(
    "variant,scaled,expected",
    [
        # matches: distances² 1 and 0 -> 0.5. Non-matches: distances 0.5 and 1 with margin 0.8.
        ("paper", True, 0.5 + (0.8 - 0.5) ** 2),  # one hard negative: 0.09 / 1
        ("paper", False, 0.5 + (0.8 - 0.5) ** 2 / 2),  # averaged over both non-matches
        ("reference", True, 0.5 + (0.8 - 0.25)),  # hinge on the squared distance: 0.55 / 1
        ("reference", False, 0.5 + (0.8 - 0.25) / 2),
    ],
)
def test_contrastive_loss_on_hand_computed_tensors(variant, scaled, expected):
    cfg = ContrastiveLossConfig(variant=variant, margin=0.8, hard_negative_scaling=scaled)
    loss, info = pixelwise_contrastive_loss(*two_descriptor_images(), cfg)
    assert loss.item() == pytest.approx(expected, abs=1e-6)
    assert info["match"] == pytest.approx(0.5) and info["hard_negatives"] == 1


def test_contrastive_loss_gradients_pull_matches_and_push_non_matches():
    d_a, d_b, ma, mb, na, nb = two_descriptor_images()
    d_b = d_b.clone().requires_grad_(True)
    loss, _ = pixelwise_contrastive_loss(d_a, d_b, ma, mb, na, nb, ContrastiveLossConfig(margin=0.8))
    loss.backward()
    # Descending the gradient moves b(0,0) towards a(0,0) = (0, 0) and b(2,0) away from a(2,0) = (0, 0).
    assert d_b.grad[1, 0, 0] > 0
    assert d_b.grad[0, 0, 2] < 0 and d_b.grad[1, 0, 2] < 0
    with pytest.raises(ValueError, match="variant"):
        ContrastiveLossConfig(variant="triplet")


def plane_scene(T_cam: Pose, K: CameraIntrinsics) -> np.ndarray:
    """Depth of the plane z = 0 seen by a camera (ray casting)."""
    v, u = np.mgrid[0 : K.height, 0 : K.width]
    p = intersect_plane(np.stack([u.ravel(), v.ravel()], -1), K, T_cam, np.zeros(3), [0, 0, 1.0])
    return camera_depth(p, T_cam).reshape(K.height, K.width)


def down_camera(x: float, tilt_deg: float) -> Pose:
    R = axis_angle_matrix([1, 0, 0], np.deg2rad(tilt_deg)) @ np.diag([1.0, -1.0, -1.0])
    return Pose([x, 0.0, 0.8], quat_from_matrix(R))


def test_correspondences_on_a_plane_seen_from_two_poses():
    K = CameraIntrinsics.from_fovy(160, 120)
    Ta, Tb = down_camera(0.0, 0.0), down_camera(0.1, 15.0)
    da, db = plane_scene(Ta, K), plane_scene(Tb, K)
    v, u = np.mgrid[10:110:10, 10:150:10]
    uv = np.stack([u.ravel(), v.ravel()], -1)
    ua, ub = correspondences(uv, da, Ta, db, Tb, K)
    truth = project(intersect_plane(ua, K, Ta, np.zeros(3), [0, 0, 1.0]), K, Tb)
    assert len(ua) > 0.5 * len(uv)
    np.testing.assert_allclose(ub, truth, atol=1e-6)
    # A box in front of the plane in view B hides what lies behind it: those pixels have no match.
    blocked = db.copy()
    blocked[:, :80] -= 0.2
    ua2, ub2 = correspondences(uv, da, Ta, blocked, Tb, K)
    assert len(ua2) < len(ua) and np.all(ub2[:, 0] >= 79.5)
    # Across scenes: the same board point under another board pose.
    board_a, board_b = Pose(np.zeros(3), [1, 0, 0, 0]), Pose([0.05, 0.0, 0.0], [1, 0, 0, 0])
    ua3, ub3 = correspondences(uv, da, Ta, db, Tb, K, board_a=board_a, board_b=board_b)
    moved = intersect_plane(ua3, K, Ta, np.zeros(3), [0, 0, 1.0]) + [0.05, 0, 0]
    np.testing.assert_allclose(ub3, project(moved, K, Tb), atol=1e-6)


def test_non_matches_come_from_the_board_near_the_match_and_anywhere_in_their_shares():
    from lerobot_fold.descriptor.training import DescriptorTrainConfig, sample_non_matches

    rng = np.random.default_rng(0)
    board = np.argwhere(np.ones((40, 60), bool))[:, ::-1] + [200, 150]  # a 60 x 40 px board region
    true_b = np.repeat([[100, 60]], 20000, axis=0)  # the true match lies off the board
    cfg = DescriptorTrainConfig(masked_non_match_share=0.3, local_non_match_share=0.2, local_radius_px=24.0)
    nb = sample_non_matches(true_b, board, 320, 240, cfg, rng)
    on_board = (nb[:, 0] >= 200) & (nb[:, 0] < 260) & (nb[:, 1] >= 150) & (nb[:, 1] < 190)
    dist = np.linalg.norm(nb - true_b, axis=1)
    # Uniform draws land on the 2400 px board or within 24 px of the match only by chance (3% / 2.4% of 50%).
    assert on_board.mean() == pytest.approx(0.3 + 0.5 * 2400 / 76800, abs=0.015)
    assert (dist <= 24.5).mean() == pytest.approx(0.2 + 0.5 * np.pi * 24**2 / 76800, abs=0.015)
    assert (
        dist < cfg.min_non_match_px - 0.71
    ).mean() < 0.002  # local draws keep their distance (uniform: 0.07%)
    assert nb.min() >= 0 and nb[:, 0].max() < 320 and nb[:, 1].max() < 240
    with pytest.raises(ValueError, match="sum to <= 1"):  # refused when the config is built
        DescriptorTrainConfig(masked_non_match_share=0.8, local_non_match_share=0.5)


def test_augmented_pairs_keep_their_correspondences():
    """Each pixel of a coded image holds its own position (u / 2, v); after both views are warped, a kept
    match reads the same code in both, and the warp is a similarity of the drawn rotation and scale."""
    from lerobot_fold.descriptor.augmentation import (
        AugmentConfig,
        PairAugmenter,
        random_similarity,
        warp_pixels,
    )

    v, u = np.mgrid[0:240, 0:320]
    coded = np.stack([u // 2, v, np.zeros_like(u)], -1).astype(np.uint8)  # smooth, so interpolation keeps it
    cfg = AugmentConfig(
        enabled=True,
        rotate_deg=20,
        scale=(0.8, 1.25),
        shift=0.1,
        brightness=0,
        contrast=0,
        saturation=0,
        hue=0,
    )
    rng = np.random.default_rng(1)
    M = random_similarity(rng, cfg, 320, 240)
    s = np.sqrt(np.linalg.det(M[:, :2]))
    assert 0.8 <= s <= 1.25 and np.allclose(M[:, :2] @ M[:, :2].T, s**2 * np.eye(2))
    pix = rng.integers([20, 20], [300, 220], size=(500, 2))
    aug = PairAugmenter(cfg, rng)
    out_a, out_b, ma, mb, na, nb = aug(coded, coded, pix, pix, pix[:100], pix[::-1][:100])
    assert 150 < len(ma) <= 500 and len(ma) == len(mb) and len(na) == len(nb)

    def position(img, uv):  # the (u, v) a warped pixel came from, to within the 2-px code
        c = img[uv[:, 1], uv[:, 0]].astype(int)
        return np.column_stack([2 * c[:, 0], c[:, 1]])

    # Rounding to pixels, bilinear sampling and the code's 2-px step move a read-back by a few pixels;
    # a wrong warp moves it by tens.
    assert np.abs(position(out_a, ma) - position(out_b, mb)).max() <= 4
    # and what they read is a pixel the pair was drawn at: the image moved with its pixels.
    assert np.linalg.norm(position(out_a, ma)[:, None] - pix[None], axis=-1).min(1).max() <= 3.5
    np.testing.assert_allclose(
        warp_pixels([[160.0, 120.0]], np.hstack([np.eye(2), [[5.0], [-3.0]]])), [[165, 117]]
    )
    with pytest.raises(ValueError, match="scale"):
        AugmentConfig(scale=(1.2, 0.9))


def test_a_stride_32_stage_grown_onto_trained_weights_starts_where_they_were():
    from lerobot_fold.perception.descriptor_network import DescriptorNet, DescriptorNetConfig

    torch.manual_seed(0)
    small, grown = (
        DescriptorNet(DescriptorNetConfig(top_layer=3)),
        DescriptorNet(DescriptorNetConfig(top_layer=4)),
    )
    missing, unexpected = grown.load_state_dict(small.state_dict(), strict=False)
    assert not unexpected and all(k.startswith(("layer4.", "lateral.2.")) for k in missing)
    small.eval(), grown.eval()
    x = torch.rand(1, 3, 64, 96)
    with torch.no_grad():
        assert torch.equal(grown(x), small(x))  # the new stage's projection starts at zero
        grown.lateral[2].weight.add_(0.1)
        assert (grown(x) - small(x)).abs().max() > 1e-3  # and it is wired in
    with pytest.raises(ValueError, match="top_layer"):
        DescriptorNetConfig(top_layer=5)


def test_under_bfloat16_autocast_the_trunk_runs_in_bfloat16_and_the_descriptor_stays_float32():
    from lerobot_fold.descriptor.training import DescriptorTrainConfig
    from lerobot_fold.perception.descriptor_network import DescriptorNet

    torch.manual_seed(0)
    net, x, seen = DescriptorNet(), torch.rand(2, 3, 64, 96), {}
    net.layer3.register_forward_hook(lambda m, i, o: seen.update(trunk=o.dtype))
    full = net(x)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        mixed = net(x)
    assert seen["trunk"] == torch.bfloat16 and mixed.dtype == torch.float32
    rel = (mixed - full).abs().max() / full.abs().max()
    assert 0 < rel < 0.05  # bfloat16 rounding (8-bit mantissa), not a different network
    mixed.pow(2).mean().backward()
    assert net.stem[0].weight.grad.dtype == torch.float32 and net.stem[0].weight.grad.abs().sum() > 0
    with pytest.raises(ValueError, match="precision='fp16' is not one of fp32, bf16"):
        DescriptorTrainConfig(precision="fp16")


def test_shipped_weights_give_the_documented_shape():
    from lerobot_fold.perception import DenseDescriptor

    d = DenseDescriptor.from_pretrained()
    out = d.compute(np.zeros((240, 320, 3), np.uint8))
    assert out.shape == (240, 320, 8) and out.dtype == np.float32 and d.dim == 8
    with pytest.raises(FileNotFoundError, match="lerobot-fold-descriptor train"):
        DenseDescriptor.from_pretrained("/nonexistent.safetensors")
    with pytest.raises(ValueError, match="uint8"):
        d.compute(np.zeros((240, 320, 3), np.float32))


@pytest.mark.slow
def test_generate_train_resume_and_load_through_the_cli(tmp_path):
    """A tiny dataset through `lerobot-fold-descriptor`: merged with itself it is twice as long; 4
    augmented steps at once equal 2 steps plus 2 resumed; 2 steps in bfloat16 differ by rounding only."""
    from safetensors.torch import load_file

    from lerobot_fold.cli.descriptor import run_command
    from lerobot_fold.descriptor.dataset import load_scenes
    from lerobot_fold.descriptor.training import DescriptorTrainConfig
    from lerobot_fold.perception import DenseDescriptor

    root = tmp_path / "views"
    scenes = [
        "--scenes.seeds=[3]",
        "--scenes.states=[bare,flat]",
        "--scenes.frames=5",
        "--scenes.num_workers=1",
    ]
    run_command(["generate", f"--root={root}", *scenes])
    loaded = load_scenes(root)
    assert len(loaded) == 2 and all(len(s.rgb) >= 2 for s in loaded)
    assert loaded[0].depth.dtype == np.float32 and 0.2 < np.median(loaded[0].depth) < 1.5  # metres
    merged = tmp_path / "merged"
    report = run_command(["merge", f"--sources=[{root},{root}]", f"--root={merged}"])
    assert report["episodes"] == 4 and report["frames"] == 2 * sum(len(s.rgb) for s in loaded)
    twice = load_scenes(merged)
    assert [s.name for s in twice] == [s.name for s in loaded] * 2
    np.testing.assert_array_equal(twice[3].rgb, loaded[1].rgb)
    with pytest.raises(FileNotFoundError, match="nothing does not exist"):
        run_command(["merge", f"--sources=[{root},{tmp_path / 'nothing'}]", f"--root={tmp_path / 'm2'}"])
    common = [
        f"--root={root}",
        "--train.log_every=1",
        "--train.checkpoint_every=2",
        "--train.matches=50",
        "--train.non_matches_per_match=20",
        "--train.threads=1",
        "--train.augment.enabled=true",
    ]
    run_command(["train", *common, "--train.steps=4", f"--output_dir={tmp_path / 'once'}"])
    run_command(["train", *common, "--train.steps=2", f"--output_dir={tmp_path / 'twice'}"])
    run_command(["train", *common, "--train.steps=4", f"--output_dir={tmp_path / 'twice'}", "--resume=true"])
    a, b = (
        load_file(tmp_path / "once" / "model.safetensors"),
        load_file(tmp_path / "twice" / "model.safetensors"),
    )
    for k in a:
        torch.testing.assert_close(a[k], b[k], rtol=1e-5, atol=1e-6)
    # the same 2 steps in bfloat16: the trainer honours --train.precision (weights differ by rounding only)
    run_command(
        ["train", *common, "--train.steps=2", "--train.precision=bf16", f"--output_dir={tmp_path / 'bf16'}"]
    )
    fp32 = load_file(tmp_path / "twice" / "checkpoints" / "step_000002" / "model.safetensors")
    bf16 = load_file(tmp_path / "bf16" / "model.safetensors")
    gap = max(
        float((fp32[k] - bf16[k]).abs().max()) for k in fp32 if "running_" not in k
    )  # BatchNorm statistics aside
    assert (
        0 < gap < 2 * 2 * 2 * DescriptorTrainConfig().lr
    )  # 2 runs x 2 Adam steps of about lr (up to ~2 lr) each
    d = DenseDescriptor.from_pretrained(tmp_path / "once")
    assert d.compute(loaded[0].rgb[0]).shape == (240, 320, 8)
    assert (tmp_path / "once" / "logs").exists() and (tmp_path / "once" / "train_summary.json").exists()
    with pytest.raises(FileExistsError, match="resume"):
        run_command(["train", *common, "--train.steps=4", f"--output_dir={tmp_path / 'once'}"])


def test_a_dataset_without_the_descriptor_features_is_named_in_the_error(tmp_path):
    from lerobot.datasets import LeRobotDataset

    from lerobot_fold.cli.descriptor import run_command
    from lerobot_fold.descriptor.dataset import load_scenes

    other = tmp_path / "other"
    ds = LeRobotDataset.create(
        "local/other",
        fps=10,
        root=other,
        use_videos=False,
        features={"observation.state": {"dtype": "float32", "shape": (6,), "names": None}},
    )
    ds.add_frame({"observation.state": np.zeros(6, np.float32), "task": "t"})
    ds.save_episode()
    ds.finalize()
    with pytest.raises(ValueError, match="not a descriptor dataset: it lacks .*observation.images.wrist"):
        load_scenes(other, "local/other")
    with pytest.raises(ValueError, match=f"{other} is not a descriptor dataset"):
        run_command(["merge", f"--sources=[{other},{other}]", f"--root={tmp_path / 'merged'}"])
    assert not (tmp_path / "merged").exists()
