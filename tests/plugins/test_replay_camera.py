"""`--robot.cameras='{workspace: {type: fold_replay, root: ...}}'`: a recorded episode replayed through
LeRobot's Camera interface, and the intrinsics a connected camera reports."""

import sys
import types
from dataclasses import dataclass
from pathlib import Path

import draccus
import numpy as np
import pytest
from lerobot.cameras import make_cameras_from_configs
from lerobot.robots import RobotConfig

import lerobot_robot_ur5
from lerobot_fold.utils.scheduling import kept_scheduling
from lerobot_robot_ur5 import UR5, UR5Config, fake_rtde
from lerobot_robot_ur5.camera_intrinsics import camera_intrinsics, rotated
from lerobot_robot_ur5.replay_camera import ReplayCamera, ReplayCameraConfig, intrinsics_entries

H, W, FRAMES, FPS = 24, 32, 5, 10
K = (300.0, 301.0, 16.0, 12.0)  # fx, fy, cx, cy recorded with every frame
STATE = ["j0.pos", "workspace.fx.pos", "workspace.fy.pos", "workspace.cx.pos", "workspace.cy.pos"]


def depth_mm(episode: int, i: int) -> int:
    return 500 + 10 * i + 100 * episode


def rgb(episode: int, i: int) -> np.ndarray:
    """Frame i: red 20 + 40 i, green by episode, blue on the left half."""
    img = np.zeros((H, W, 3), np.uint8)
    img[..., 0], img[..., 1], img[:, : W // 2, 2] = 20 + 40 * i, 100 + 50 * episode, 200
    return img


def record(root: Path, depth: str | None = "video", intrinsics: bool = True) -> Path:
    """A 2-episode dataset at ``root`` with the camera ``workspace``: depth stored as ``depth``
    ("video", "image" or None: no depth), intrinsics in observation.state or none."""
    from lerobot.configs.video import DepthEncoderConfig
    from lerobot.datasets import LeRobotDataset

    names = STATE if intrinsics else STATE[:1]
    features = {
        "observation.state": {"dtype": "float32", "shape": (len(names),), "names": names},
        "observation.images.workspace": {
            "dtype": "video",
            "shape": (H, W, 3),
            "names": ["height", "width", "channels"],
        },
    }
    if depth:  # declared as lerobot-record declares a robot's (H, W, 1) camera (hw_to_dataset_features)
        features["observation.images.workspace_depth"] = {
            "dtype": depth,
            "shape": (H, W, 1),
            "names": ["height", "width", "channels"],
            "info": {"is_depth_map": True},
        }
    # Linear 1 mm quanta from 0 m: the depth video keeps whole millimetres below 4.095 m exactly.
    encoder = DepthEncoderConfig(depth_min=0.0, depth_max=4.095, use_log=False)
    ds = LeRobotDataset.create("local/replay", FPS, features, root=root, depth_encoder=encoder)
    for ep in range(2):
        for i in range(FRAMES):
            frame = {
                "observation.state": np.array([i, *K][: len(names)], np.float32),
                "observation.images.workspace": rgb(ep, i),
                "task": "fold",
            }
            if depth:
                frame["observation.images.workspace_depth"] = np.full((H, W, 1), depth_mm(ep, i), np.uint16)
            ds.add_frame(frame)
        with kept_scheduling():
            ds.save_episode()
    ds.finalize()
    return root


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    return record(tmp_path_factory.mktemp("replay") / "ds")


@pytest.fixture(scope="module")
def bare(tmp_path_factory) -> Path:
    """No depth, no intrinsics."""
    return record(tmp_path_factory.mktemp("replay") / "bare", depth=None, intrinsics=False)


@pytest.fixture
def exported(monkeypatch):
    """LeRobot's factory finds a plugin camera as an attribute of its config's package."""
    monkeypatch.setattr(lerobot_robot_ur5, "ReplayCamera", ReplayCamera, raising=False)


def assert_frame(color, depth, episode, i):
    assert color.dtype == np.uint8 and color.shape == (H, W, 3)
    assert np.abs(color.astype(int) - rgb(episode, i)).mean() < 4  # the RGB video codec's loss
    assert depth.dtype == np.uint16 and depth.shape == (H, W, 1)
    assert (depth == depth_mm(episode, i)).all()  # lossless


@pytest.mark.parametrize("storage", ["video", "image"])
def test_an_episode_comes_back_frame_by_frame_in_order(tmp_path, recorded, storage):
    root = recorded if storage == "video" else record(tmp_path / "img", depth="image")
    with ReplayCamera(ReplayCameraConfig(root=root, episode=1)) as cam:
        assert cam.num_frames == FRAMES
        for i in range(FRAMES):
            assert_frame(cam.read_latest(), cam.read_latest_depth(), 1, i)


def test_the_config_takes_size_and_rate_from_the_recording(recorded):
    cfg = ReplayCameraConfig(root=recorded)
    assert (cfg.width, cfg.height, cfg.fps, cfg.repo_id) == (W, H, FPS, "local/ds")
    assert ReplayCameraConfig(root=recorded, width=W, height=H, fps=FPS).width == W


def test_each_stream_gets_every_frame_once(recorded):
    with ReplayCamera(ReplayCameraConfig(root=recorded)) as cam:
        first, second = cam.read(), cam.async_read()  # colour alone moves on: frames 0 and 1
        assert np.abs(first.astype(int) - rgb(0, 0)).mean() < 4
        assert_frame(second, cam.read_depth(), 0, 1)  # depth pairs with the colour frame served
        depth, color = cam.async_read_depth(), cam.read()  # depth first: frame 2 for both
        assert_frame(color, depth, 0, 2)


def test_loop_wraps_to_the_first_frame_and_no_loop_holds_the_last(recorded):
    with ReplayCamera(ReplayCameraConfig(root=recorded)) as cam:
        for _ in range(FRAMES):
            cam.read_latest(), cam.read_latest_depth()
        assert_frame(cam.read_latest(), cam.read_latest_depth(), 0, 0)
    with ReplayCamera(ReplayCameraConfig(root=recorded, loop=False)) as cam:
        for _ in range(FRAMES + 2):
            color, depth = cam.read_latest(), cam.read_latest_depth()
        assert_frame(color, depth, 0, FRAMES - 1)


def test_intrinsics_are_read_back_from_the_recorded_state(recorded):
    with ReplayCamera(ReplayCameraConfig(root=recorded)) as cam:
        assert cam.intrinsics == pytest.approx(K)
        assert camera_intrinsics(cam) == pytest.approx(K)


def test_intrinsics_are_found_under_each_recorded_naming():
    state = {"observation.state": {"shape": (5,), "names": ["j0", "workspace.fx", "workspace.fy",
                                                          "workspace.cx", "workspace.cy"]}}  # fmt: skip
    assert intrinsics_entries(state, "workspace") == ("observation.state", [1, 2, 3, 4])
    for names in (["workspace.fx", "workspace.fy", "workspace.cx", "workspace.cy"], ["fx", "fy", "cx", "cy"]):
        own = {"observation.intrinsics.workspace": {"shape": (4,), "names": names[::-1]}}
        assert intrinsics_entries(own, "workspace") == ("observation.intrinsics.workspace", [3, 2, 1, 0])
    assert intrinsics_entries({"observation.intrinsics.workspace": {"shape": (4,)}}, "workspace")[1] == [
        0,
        1,
        2,
        3,
    ]
    assert intrinsics_entries(state, "wrist") is None


def test_a_recording_without_intrinsics_says_to_give_them_in_the_robot_config(bare):
    cam = ReplayCamera(ReplayCameraConfig(root=bare, use_depth=False))
    with cam, pytest.raises(ValueError, match=r"no intrinsics.*--robot.camera_intrinsics"):
        camera_intrinsics(cam)


def test_an_episode_out_of_range_says_how_many_there_are(recorded):
    with pytest.raises(ValueError, match=rf"episode=2 is not in {recorded}, which has 2 episode"):
        ReplayCameraConfig(root=recorded, episode=2)


def test_a_missing_depth_feature_says_what_to_do(bare):
    with pytest.raises(ValueError, match=r"no depth.*observation.images.workspace_depth.*use_depth=false"):
        ReplayCameraConfig(root=bare)
    with pytest.raises(ValueError, match=r"no observation.images.wrist.*\['workspace'\]"):
        ReplayCameraConfig(root=bare, camera="wrist", use_depth=False)
    cam = ReplayCamera(ReplayCameraConfig(root=bare, use_depth=False))
    with cam, pytest.raises(RuntimeError, match="use_depth=False"):
        cam.read_latest_depth()


@pytest.mark.parametrize("given", [{"width": 64}, {"height": 48}, {"fps": 30}])
def test_a_size_or_rate_other_than_the_recordings_is_refused(recorded, given):
    (name, value), recorded_value = next(iter(given.items())), {"width": W, "height": H, "fps": FPS}
    with pytest.raises(ValueError, match=rf"{name}={value} but .* {name} {recorded_value[name]}"):
        ReplayCameraConfig(root=recorded, **given)


def test_a_missing_dataset_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match=str(tmp_path / "nowhere")):
        ReplayCameraConfig(root=tmp_path / "nowhere")


def test_reads_need_a_connection(recorded):
    cam = ReplayCamera(ReplayCameraConfig(root=recorded))
    assert ReplayCamera.find_cameras() == [] and not cam.is_connected
    with pytest.raises(ConnectionError):
        cam.read_latest()
    with pytest.raises(ConnectionError):
        cam.disconnect()


def test_lerobots_factory_builds_it(recorded, exported):
    cameras = make_cameras_from_configs({"workspace": ReplayCameraConfig(root=recorded)})
    assert isinstance(cameras["workspace"], ReplayCamera)


def test_the_robot_flag_decodes_into_a_replay_camera(recorded):
    @dataclass
    class Cli:
        robot: RobotConfig

    cameras = f"--robot.cameras={{workspace: {{type: fold_replay, root: {recorded}, episode: 1}}}}"
    cfg = draccus.parse(Cli, args=["--robot.type=ur5", cameras])
    assert isinstance(cfg.robot, UR5Config)
    cam = cfg.robot.cameras["workspace"]
    assert isinstance(cam, ReplayCameraConfig) and cam.type == "fold_replay"
    assert (cam.root, cam.episode, cam.width, cam.use_depth) == (recorded, 1, W, True)


def test_the_real_arm_runs_in_dry_run_on_a_replayed_camera(tmp_path, recorded, exported):
    fake_rtde.ARM = fake_rtde.FakeArm(
        q=[0.0, -1.57, 1.57, -1.57, -1.57, 0.0], tcp=(0.0, -0.45, 0.35, np.pi, 0.0, 0.0)
    )
    config = UR5Config(
        rtde_factory="lerobot_robot_ur5.fake_rtde:factory",
        calibration_dir=tmp_path,
        dry_run=True,
        cameras={"workspace": ReplayCameraConfig(root=recorded)},
    )
    robot = UR5(config)
    assert robot.observation_features["workspace_depth"] == (H, W, 1)
    robot.connect()
    try:
        for i in range(2):
            obs = robot.get_observation()
            assert_frame(obs["workspace"], obs["workspace_depth"], 0, i)
    finally:
        robot.disconnect()


def test_a_realsense_reports_its_colour_streams_intrinsics(monkeypatch):
    from lerobot.cameras.realsense.camera_realsense import RealSenseCamera

    k = types.SimpleNamespace(fx=600.0, fy=601.0, ppx=320.5, ppy=240.5, width=640, height=480)
    video = types.SimpleNamespace(get_intrinsics=lambda: k)
    streams = {"color": types.SimpleNamespace(as_video_stream_profile=lambda: video)}
    rs = types.SimpleNamespace(stream=types.SimpleNamespace(color="color", depth="depth"))
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)
    cam = RealSenseCamera.__new__(RealSenseCamera)  # no device: only what a connected one holds
    cam.rs_pipeline, cam.use_rgb, cam.rotation = object(), True, None
    cam.rs_profile = types.SimpleNamespace(get_stream=streams.__getitem__)
    assert camera_intrinsics(cam) == (600.0, 601.0, 320.5, 240.5)
    import cv2

    cam.rotation = cv2.ROTATE_90_CLOCKWISE
    assert camera_intrinsics(cam) == (601.0, 600.0, 479 - 240.5, 320.5)
    cam.rs_pipeline = cam.rs_profile = None


def test_rotating_an_image_moves_its_principal_point_with_the_pixels():
    import cv2

    img = np.zeros((4, 6), np.uint8)
    img[1, 4] = 1  # (u, v) = (4, 1) as the principal point
    for rotation in (cv2.ROTATE_90_CLOCKWISE, cv2.ROTATE_90_COUNTERCLOCKWISE, cv2.ROTATE_180):
        v, u = np.argwhere(cv2.rotate(img, rotation))[0]
        assert rotated((1.0, 2.0, 4.0, 1.0), 6, 4, rotation)[2:] == (u, v)


def test_any_other_camera_says_to_give_the_intrinsics_in_the_robot_config():
    with pytest.raises(ValueError, match=r"--robot.camera_intrinsics='\{workspace: \[fx, fy, cx, cy\]\}'"):
        camera_intrinsics(object())
