"""Eye-to-hand calibration: T_base_cam = T_base_plate @ inv(T_cam_plate), averaged over poses."""

import json
import math
import sys

import numpy as np
import pytest

from lerobot_fold.cli.hand_eye import HandEyeConfig, find_camera_frames
from lerobot_fold.geometry.hand_eye import (
    FRAME,
    HandEyeResidualError,
    load_hand_eye,
    save_hand_eye,
    solve_camera_in_base,
)
from lerobot_fold.geometry.layout import INTRINSICS_NAMES, JOINT_FEATURE_NAMES
from lerobot_fold.geometry.transforms import Pose, axis_angle_matrix, quat_from_matrix, rotation_angle

# The plate pose in observation.state, as named before ``.pos`` was added.
PLATE_NAMES = ("plate_x", "plate_y", "plate_z", "plate_qw", "plate_qx", "plate_qy", "plate_qz")
# A camera 1.2 m above the base looking straight down: a half turn, so its quaternion has w = 0 and
# poses measured with a little noise fall on both sides of the sign of q.
T_BASE_CAM = Pose(
    [0.55, -0.05, 1.20], quat_from_matrix(axis_angle_matrix([np.cos(0.3), np.sin(0.3), 0], np.pi))
)


def _plates(seed: int, n: int = 12) -> list[Pose]:
    """Random plate poses over the board, in the base frame (0.8-1.1 m below the camera)."""
    rng = np.random.default_rng(seed)
    return [
        Pose(
            rng.uniform([0.35, -0.25, 0.10], [0.75, 0.25, 0.40]),
            quat_from_matrix(axis_angle_matrix(rng.normal(size=3), rng.uniform(0, 0.8))),
        )
        for _ in range(n)
    ]


def _seen(plates: list[Pose]) -> list[Pose]:
    """The plates as the camera at T_BASE_CAM sees them, exactly: T_cam_plate."""
    return [T_BASE_CAM.inverse() @ p for p in plates]


def _noisy(poses: list[Pose], seed: int, position_m: float, rotation_rad: float) -> list[Pose]:
    """Each pose moved by N(0, position_m) per axis and turned by N(0, rotation_rad) about a random axis."""
    rng = np.random.default_rng(seed)
    out = []
    for p in poses:
        turn = axis_angle_matrix(rng.normal(size=3), rng.normal(0, rotation_rad))
        out.append(Pose(p.position + rng.normal(0, position_m, 3), quat_from_matrix(turn @ p.rotation)))
    return out


def _quat_distance(a: np.ndarray, b: np.ndarray) -> float:
    return float(min(np.abs(a - b).max(), np.abs(a + b).max()))


# ------------------------------------------------------------------------------------------ known answer
def test_exact_poses_give_the_camera_to_1e_9():
    plates = _plates(0)
    result = solve_camera_in_base(plates, _seen(plates))
    assert result.n == 12
    assert np.abs(result.T_base_cam.position - T_BASE_CAM.position).max() < 1e-9
    assert _quat_distance(result.T_base_cam.quat, T_BASE_CAM.quat) < 1e-9
    assert result.position_residuals_m.shape == (12,) and result.position_residuals_m.max() < 1e-9
    assert result.rotation_residuals_rad.shape == (12,) and result.rotation_residuals_rad.max() < 1e-7
    # 4 x 4 matrices are the same poses
    matrices = solve_camera_in_base([p.matrix() for p in plates], [p.matrix() for p in _seen(plates)])
    assert np.abs(matrices.T_base_cam.matrix() - result.T_base_cam.matrix()).max() < 1e-12


def test_1mm_and_2mrad_of_noise_leave_the_camera_within_2mm_with_the_residuals_reported():
    plates = _plates(3)
    seen = _noisy(_seen(plates), seed=31, position_m=0.001, rotation_rad=0.002)
    # the fixture does what it says: the per-pose rotations' quaternions fall on both sides of q's sign,
    # where a plain mean of quaternions cancels (its norm is 0.0005 here)
    each = np.array([quat_from_matrix(p.rotation @ s.rotation.T) for p, s in zip(plates, seen, strict=True)])
    signs = np.sign(each @ T_BASE_CAM.quat)
    assert (signs > 0).sum() == 6 and (signs < 0).sum() == 6
    assert np.linalg.norm(each.mean(0)) < 0.001
    result = solve_camera_in_base(plates, seen)
    assert np.linalg.norm(result.T_base_cam.position - T_BASE_CAM.position) < 0.002
    assert rotation_angle(result.T_base_cam.rotation, T_BASE_CAM.rotation) < 0.001
    # residuals of the noise's size: 1 mm per axis (1.6 mm on average in 3-D), 2 mrad
    assert 0.0008 < np.median(result.position_residuals_m) < 0.0025
    assert result.position_residuals_m.max() < 0.005
    assert 0.0008 < np.median(result.rotation_residuals_rad) < 0.0035
    stats = result.stats()
    assert stats["position_max_m"] == result.position_residuals_m.max()
    assert stats["rotation_rms_rad"] == pytest.approx(np.sqrt(np.mean(result.rotation_residuals_rad**2)))


def test_residuals_are_where_the_solved_camera_puts_each_plate_not_each_poses_own_camera():
    """1 degree of rotation noise alone moves each pose's own camera 5-15 mm over the 1 m lever arm,
    but every plate still lands within 1.5 mm of where the robot says it is: the calibration passes."""
    plates = _plates(0)
    seen = _noisy(_seen(plates), seed=10, position_m=0.0, rotation_rad=np.deg2rad(1.0))
    own = [
        np.linalg.norm((p @ s.inverse()).position - T_BASE_CAM.position)
        for p, s in zip(plates, seen, strict=True)
    ]
    assert np.median(own) > 0.005
    result = solve_camera_in_base(plates, seen)
    assert result.position_residuals_m.max() < 0.0015
    placed = [(result.T_base_cam @ s).position for s in seen]
    expected = [np.linalg.norm(a - p.position) for a, p in zip(placed, plates, strict=True)]
    np.testing.assert_allclose(result.position_residuals_m, expected, atol=1e-12)


# ------------------------------------------------------------------------------------------ refusals
def test_too_few_poses_mismatched_lists_nan_and_non_rigid_inputs_are_refused():
    plates = _plates(0, n=4)
    seen = _seen(plates)
    with pytest.raises(ValueError, match="2 poses: the calibration needs at least 3"):
        solve_camera_in_base(plates[:2], seen[:2])
    with pytest.raises(ValueError, match="4 robot plate poses .* but 3 camera ones"):
        solve_camera_in_base(plates, seen[:3])
    bad = seen[2].matrix()
    bad[1, 3] = np.nan
    with pytest.raises(ValueError, match=r"T_cam_plate\[2\] contains NaN or inf"):
        solve_camera_in_base(plates, [*seen[:2], bad, seen[3]])
    bad = plates[0].matrix()
    bad[0, 0] = np.inf
    with pytest.raises(ValueError, match=r"T_base_plate\[0\] contains NaN or inf"):
        solve_camera_in_base([bad, *plates[1:]], seen)
    scaled = plates[1].matrix()
    scaled[:3, :3] *= 1.01
    with pytest.raises(ValueError, match=r"T_base_plate\[1\] is not a rigid transform"):
        solve_camera_in_base([plates[0], scaled, *plates[2:]], seen)
    with pytest.raises(ValueError, match=r"T_cam_plate\[3\] must be a Pose or a 4 x 4"):
        solve_camera_in_base(plates, [*seen[:3], np.eye(3)])
    with pytest.raises(ValueError, match="max_residual_m=0"):
        solve_camera_in_base(plates, seen, max_residual_m=0)


def test_a_pose_20mm_off_is_refused_naming_it_and_its_18_3mm_residual():
    """The robot's pose 7 reads 20 mm off in x: the mean moves 20/12 mm towards it, leaving it 11/12 of
    20 mm = 18.3 mm off and every other pose 1.7 mm."""
    plates = _plates(0)
    seen = _seen(plates)
    plates[7] = Pose(plates[7].position + [0.020, 0, 0], plates[7].quat)
    with pytest.raises(HandEyeResidualError, match=r"pose 7 is 18\.3 mm off .*allowed 5\.0 mm") as refused:
        solve_camera_in_base(plates, seen)
    assert isinstance(refused.value, ValueError) and "check that pose's marker detection" in str(
        refused.value
    )
    result = refused.value.result
    assert result.worst_pose == 7
    assert result.position_residuals_m[7] == pytest.approx(0.020 * 11 / 12, abs=1e-12)
    assert np.delete(result.position_residuals_m, 7) == pytest.approx(np.full(11, 0.020 / 12), abs=1e-12)
    # a looser limit accepts it, the camera moved by the mean's 1.7 mm
    accepted = solve_camera_in_base(plates, seen, max_residual_m=0.020)
    assert accepted.T_base_cam.position - T_BASE_CAM.position == pytest.approx([0.020 / 12, 0, 0], abs=1e-12)


# ------------------------------------------------------------------------------------------ the file
def _result():
    plates = _plates(3)
    return solve_camera_in_base(plates, _noisy(_seen(plates), 31, 0.001, 0.002))


def test_save_and_load_round_trip(tmp_path):
    result = _result()
    path = save_hand_eye(tmp_path / "calibration" / "hand_eye_workspace.json", result, "workspace")
    data = json.loads(path.read_text())
    assert data["frame"] == FRAME == "T_base_cam, OpenCV camera frame"
    assert data["camera"] == "workspace" and data["n"] == 12
    assert data["position_m"] == result.T_base_cam.position.tolist()
    assert data["quaternion_wxyz"] == result.T_base_cam.quat.tolist()
    assert data["residuals"]["position_max_m"] == float(result.position_residuals_m.max())
    for camera in ("workspace", None):
        loaded = load_hand_eye(path, camera)
        assert np.array_equal(loaded.position, result.T_base_cam.position)
        assert np.abs(loaded.quat - result.T_base_cam.quat).max() < 1e-15


def test_load_refuses_a_missing_damaged_or_wrong_file(tmp_path):
    path = save_hand_eye(tmp_path / "hand_eye.json", _result(), "workspace")
    good = json.loads(path.read_text())
    with pytest.raises(FileNotFoundError, match="missing.json does not exist: run lerobot-fold-hand-eye"):
        load_hand_eye(tmp_path / "missing.json")
    with pytest.raises(ValueError, match="is for camera 'workspace', not 'wrist'.*--camera=wrist"):
        load_hand_eye(path, "wrist")

    def refused(data, match, text=None):
        bad = tmp_path / "bad.json"
        bad.write_text(text if text is not None else json.dumps(data))
        with pytest.raises(ValueError, match=match):
            load_hand_eye(bad, "workspace")

    refused(None, "damaged .not valid JSON", text='{"frame": ')
    refused([1, 2], "needs the fields .* found list")
    refused({k: v for k, v in good.items() if k != "quaternion_wxyz"}, "needs the fields")
    refused({**good, "frame": "T_cam_base"}, "gives 'T_cam_base', expected 'T_base_cam, OpenCV")
    refused({**good, "position_m": [0.5, 0.1]}, "position_m must be 3 finite numbers")
    refused({**good, "quaternion_wxyz": [1, 0, 0, "0"]}, "quaternion_wxyz 4")
    refused({**good, "quaternion_wxyz": [1.0, 0.1, 0.0, 0.0]}, r"has norm 1\.004988, not 1")


# ------------------------------------------------------------------------------------------ the command
def _features(state_names: list[str], cameras=("workspace",)) -> dict:
    image = {"dtype": "video", "shape": (480, 640, 3), "names": ["height", "width", "channels"]}
    return {
        "observation.state": {"dtype": "float32", "shape": (len(state_names),), "names": state_names},
        **{f"observation.images.{c}": image for c in cameras},
        "observation.images.workspace_depth": {**image, "shape": (480, 640, 1)},
    }


def test_the_command_finds_the_plate_and_intrinsics_under_both_namings_and_says_what_is_missing():
    plate = [f"{n}.pos" for n in PLATE_NAMES]
    intrinsics = [f"workspace.{n}.pos" for n in INTRINSICS_NAMES]
    frames = find_camera_frames(_features([*JOINT_FEATURE_NAMES, *intrinsics, *plate]))
    assert frames.camera == "workspace" and frames.depth_key == "observation.images.workspace_depth"
    assert frames.plate_index == tuple(range(10, 17)) and frames.intrinsics_index == (6, 7, 8, 9)
    assert (frames.width, frames.height) == (640, 480)
    older = find_camera_frames(_features([*PLATE_NAMES, *(f"workspace.{n}" for n in INTRINSICS_NAMES)]))
    assert older.plate_index == tuple(range(7)) and older.intrinsics_index == (7, 8, 9, 10)
    with pytest.raises(ValueError, match=r"lacks the plate pose \['plate_x.pos'"):
        find_camera_frames(_features(list(JOINT_FEATURE_NAMES)))
    with pytest.raises(
        ValueError, match=r"no intrinsics of camera 'workspace'.*--intrinsics='\[fx, fy, cx, cy\]'"
    ):
        find_camera_frames(_features(plate))
    assert find_camera_frames(_features(plate), intrinsics_given=True).intrinsics_index is None
    with pytest.raises(ValueError, match=r"several RGB cameras \(\['demonstrator', 'workspace'\].*--camera"):
        find_camera_frames(_features(plate, ("workspace", "demonstrator")))
    with pytest.raises(ValueError, match="--camera=wrist: the dataset has no RGB frames"):
        find_camera_frames(_features(plate), "wrist")
    with pytest.raises(ValueError, match="stride=0 must be an integer >= 1"):
        HandEyeConfig(stride=0)
    with pytest.raises(ValueError, match=r"intrinsics=\[500.0, 500.0, 320.0\] must be 4 finite numbers"):
        HandEyeConfig(intrinsics=[500.0, 500.0, 320.0])


# ------------------------------------------------------------------------------------------ end to end
# Plate poses over the board (board frame: x, y, height in metres, yaw in radians), each with a marker
# face towards the workspace camera of the seed-1 world.
SIM_POSES = [
    (-0.10, -0.10, 0.22, 0.0),
    (0.10, 0.10, 0.22, 0.0),
    (0.10, -0.10, 0.30, 1.05),
    (-0.10, 0.10, 0.18, 1.05),
    (0.00, 0.00, 0.25, 2.09),
    (0.12, 0.05, 0.20, 2.09),
    (-0.05, -0.12, 0.28, -2.09),
    (0.05, 0.12, 0.20, -2.09),
    (-0.12, 0.00, 0.24, 3.14),
    (0.08, -0.05, 0.32, 0.52),
]


def _record_calibration(root, world) -> None:
    """A lerobot-record-like dataset of the twin: each pose held 2 frames, then 2 frames without the cube."""
    from lerobot.datasets import LeRobotDataset

    cam, width, height = "workspace", 640, 480
    K = world.intrinsics(width, height)
    names = [*JOINT_FEATURE_NAMES, *(f"{n}.pos" for n in PLATE_NAMES)]
    names += [f"{cam}.{n}.pos" for n in INTRINSICS_NAMES]
    image = {"dtype": "image", "names": ["height", "width", "channels"]}
    features = {
        "observation.state": {"dtype": "float32", "shape": (len(names),), "names": names},
        f"observation.images.{cam}": {**image, "shape": (height, width, 3)},
        f"observation.images.{cam}_depth": {
            **image,
            "shape": (height, width, 1),
            "info": {"is_depth_map": True},
        },
    }
    ds = LeRobotDataset.create("local/hand_eye", fps=10, features=features, root=root, use_videos=False)
    for k in range(len(SIM_POSES) + 1):
        if k < len(SIM_POSES):
            x, y, z, yaw = SIM_POSES[k]
            target = world.board_pose @ Pose([x, y, z], quat_from_matrix(axis_angle_matrix([0, 0, 1], yaw)))
            ik = world.kinematics.ik(target, world.home_q, max_iterations=200)
            assert ik.converged
            world.data.qpos[world.arm_qpos] = ik.q
            world.forward()
        rgb, depth = world.render(cam, width=width, height=height)
        if k == len(SIM_POSES):
            rgb = np.zeros_like(rgb)  # the camera sees no cube
        plate = world.in_base(world.plate_pose())
        state = np.concatenate([world.joint_angles(), plate.position, plate.quat, [K.fx, K.fy, K.cx, K.cy]])
        mm = np.clip(depth * 1000.0, 0, 65535).astype(np.uint16)[..., None]
        for _ in range(2):
            frame = {f"observation.images.{cam}": rgb, f"observation.images.{cam}_depth": mm}
            ds.add_frame({"observation.state": state.astype(np.float32), **frame, "task": "hand-eye"})
    ds.save_episode()
    ds.finalize()


def test_the_command_calibrates_the_twins_workspace_camera_from_a_recording(tmp_path, monkeypatch, capsys):
    """10 rendered RGB-D poses of the twin (the plate pose as the robot reports it, the intrinsics in the
    state) and a frame without the cube, read at stride 2: T_base_cam within 5 mm and 0.01 rad of the
    world's, from exactly the 10 poses."""
    from lerobot_fold.cli.hand_eye import main
    from lerobot_fold.sim.world import FoldWorld, WorldConfig

    world = FoldWorld(WorldConfig(seed=1, embodiment="robot"))
    try:
        _record_calibration(tmp_path / "hand_eye", world)
        truth = world.camera_in_base("workspace")
    finally:
        world.close()
    output = tmp_path / "calibration" / "hand_eye_workspace.json"
    argv = [
        "lerobot-fold-hand-eye",
        f"--dataset.root={tmp_path / 'hand_eye'}",
        "--stride=2",
        f"--output={output}",
    ]
    monkeypatch.setattr(sys, "argv", argv)
    main()
    printed = capsys.readouterr().out
    assert "T_base_cam from 10 poses" in printed and f"written to {output}" in printed
    T_base_cam = load_hand_eye(output, "workspace")
    assert np.linalg.norm(T_base_cam.position - truth.position) < 0.005
    assert rotation_angle(T_base_cam.rotation, truth.rotation) < 0.01
    saved = json.loads(output.read_text())
    assert saved["n"] == 10 and saved["residuals"]["position_max_m"] < 0.005
    assert math.isfinite(saved["residuals"]["rotation_max_rad"])
    # an unreachable limit is refused naming the worst pose's episode and frame
    monkeypatch.setattr(sys, "argv", [*argv, "--max_residual_m=0.0001"])
    with pytest.raises(SystemExit) as exit_:
        main()
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and "(allowed 0.1 mm" in err and "that pose is episode 0, frame " in err
