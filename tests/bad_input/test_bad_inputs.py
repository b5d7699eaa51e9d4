"""Bad numbers, masks that are not masks, and inputs that do not fit together, across the public API:
each raises a `ValueError` naming the culprit before anything is computed on it (docs/reliability.md).

`CASES` is a table by class, (name, what the message must name, the call); the same table is
written into docs/reliability.md by scripts/reliability_table.py."""

import pickle
import tempfile
from pathlib import Path

import numpy as np
import pytest

from lerobot_env_fold.configuration_fold import FoldEnvConfig
from lerobot_fold.classify.board_frame import state_features
from lerobot_fold.classify.classifier import ClothingStateClassifier
from lerobot_fold.classify.features import clothing_features, hu_moments, principal_direction
from lerobot_fold.geometry.action import ActionLimits, apply_delta_pose, validate_action
from lerobot_fold.geometry.camera import CameraIntrinsics, backproject, project
from lerobot_fold.geometry.transforms import Pose, kabsch, slerp
from lerobot_fold.learn.graph_cost import GraphCostWeights
from lerobot_fold.perception.descriptor import DenseDescriptor
from lerobot_fold.perception.flow import compute_flow
from lerobot_fold.perception.garment_mask import garment_mask
from lerobot_fold.perception.refined_flow import RefinedFlowConfig, edge_flags, points_on_mask, refined_flow
from lerobot_fold.perception.saliency import spectral_residual_saliency
from lerobot_fold.perception.tool_pose import ToolPoseTracker
from lerobot_fold.pilqr.cost import QuadraticCost
from lerobot_fold.pilqr.dynamics import LinearGaussianDynamics, fit_dynamics
from lerobot_fold.pilqr.lqr_flm import lqr_flm_step
from lerobot_fold.pilqr.pi2 import pi2_step, pi2_temperature
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.sim.env import FoldEnv, FoldEnvOptions
from lerobot_fold.stg.cost import graph_cost
from lerobot_fold.stg.graph import resample_index
from lerobot_robot_ur5.config_ur5_sim import UR5SimConfig

K = CameraIntrinsics.from_fovy(64, 48)
IDENTITY = Pose(np.zeros(3), np.array([1.0, 0, 0, 0]))
rgb = np.random.default_rng(0).integers(0, 255, (48, 64, 3), np.uint8)
nan = float("nan")


def _file(name: str, content: bytes) -> Path:
    path = Path(tempfile.mkdtemp()) / name
    path.write_bytes(content)
    return path


def _safetensors_without_metadata() -> Path:
    from safetensors.numpy import save_file

    path = Path(tempfile.mkdtemp()) / "model.safetensors"
    save_file({"w": np.zeros(3, np.float32)}, str(path))
    return path


def tvlg(T=3, dX=2, dU=1):
    return TVLG.initial(T, dX, dU, std=0.1)


CASES = {
    "numbers": [
        (
            "Pose NaN position",
            "Pose(position=[nan",
            lambda: Pose(np.array([nan, 0, 0]), np.array([1.0, 0, 0, 0])),
        ),
        ("Pose zero quat", "non-zero quaternion", lambda: Pose(np.zeros(3), np.zeros(4))),
        ("Pose inf quat", "quat=[inf", lambda: Pose(np.zeros(3), np.array([np.inf, 0, 0, 0]))),
        ("slerp NaN s", "s=nan", lambda: slerp(np.array([1.0, 0, 0, 0]), np.array([0, 1.0, 0, 0]), nan)),
        ("kabsch 1 point", "N >= d", lambda: kabsch(np.zeros((1, 3)), np.zeros((1, 3)))),
        (
            "Intrinsics negative focal",
            "positive focal",
            lambda: CameraIntrinsics(64, 48, -10.0, 10.0, 32.0, 24.0),
        ),
        ("Intrinsics NaN", "NaN or inf", lambda: CameraIntrinsics(64, 48, nan, 10.0, 32.0, 24.0)),
        ("from_fovy 0 width", "width=0", lambda: CameraIntrinsics.from_fovy(0, 48)),
        ("from_fovy fovy 180", "fovy_deg=180", lambda: CameraIntrinsics.from_fovy(64, 48, 180.0)),
        ("backproject NaN depth", "depth", lambda: backproject(np.full((48, 64), nan), K)),
        ("project NaN points", "NaN or inf", lambda: project(np.full((3, 3), nan), K, IDENTITY)),
        ("ActionLimits NaN step", "max_linear_step=nan", lambda: ActionLimits(max_linear_step=nan)),
        ("validate_action NaN", "NaN or inf", lambda: validate_action(np.full(7, nan))),
        ("validate_action 1e308", "beyond 1e+06", lambda: validate_action(np.full(7, 1e308))),
        ("validate_action shape 6", "got (6,)", lambda: validate_action(np.zeros(6))),
        (
            "apply_delta huge",
            "beyond 1e+06",
            lambda: apply_delta_pose(IDENTITY, np.full(7, 1e300), ActionLimits()),
        ),
        (
            "saliency working_size 0",
            "working_size=0",
            lambda: spectral_residual_saliency(rgb, working_size=0),
        ),
        (
            "saliency working_size -5",
            "working_size=-5",
            lambda: spectral_residual_saliency(rgb, working_size=-5),
        ),
        ("saliency float image NaN", "uint8", lambda: spectral_residual_saliency(np.full((48, 64), nan))),
        ("saliency 1x1", "shape (1, 1)", lambda: spectral_residual_saliency(np.zeros((1, 1), np.uint8))),
        ("RefinedFlowConfig lam 0", "lam=0.0", lambda: RefinedFlowConfig(lam=0.0)),
        ("RefinedFlowConfig eps 1.5", "eps=1.5", lambda: RefinedFlowConfig(eps=1.5)),
        ("RefinedFlowConfig eps NaN", "eps=nan", lambda: RefinedFlowConfig(eps=nan)),
        (
            "refined_flow flow NaN",
            "flow contains NaN",
            lambda: refined_flow(rgb, rgb, flow=np.full((48, 64, 2), nan)),
        ),
        (
            "points_on_mask radius -1",
            "radius_px=-1",
            lambda: points_on_mask(np.zeros((4, 4), bool), np.zeros((1, 2)), radius_px=-1),
        ),
        (
            "points_on_mask NaN points",
            "points_px",
            lambda: points_on_mask(np.zeros((4, 4), bool), np.full((1, 2), nan)),
        ),
        ("TVLG.initial T 0", "T >= 1", lambda: TVLG.initial(0, 2, 1, std=0.1)),
        ("TVLG.initial std NaN", "NaN or inf", lambda: TVLG.initial(3, 2, 1, std=nan)),
        ("TVLG.initial std negative", "std must be > 0", lambda: TVLG.initial(3, 2, 1, std=-0.1)),
        (
            "TVLG non-PD cov",
            "positive definite",
            lambda: TVLG(np.zeros((3, 1, 2)), np.zeros((3, 1)), -np.ones((3, 1, 1))),
        ),
        (
            "TVLG NaN gains",
            "NaN or inf",
            lambda: TVLG(np.full((3, 1, 2), nan), np.zeros((3, 1)), np.ones((3, 1, 1))),
        ),
        ("TVLG act t out of range", "t=5", lambda: tvlg().act(5, np.zeros(2))),
        ("TVLG act x wrong size", "state x has shape (5,)", lambda: tvlg().act(0, np.zeros(5))),
        (
            "QuadraticCost non-symmetric/NaN",
            "QuadraticCost",
            lambda: QuadraticCost(np.full((3, 3, 3), nan), np.zeros((3, 3)), np.zeros(3)),
        ),
        (
            "LinearGaussianDynamics non-PD",
            "LinearGaussianDynamics.cov",
            lambda: LinearGaussianDynamics.linear(
                np.eye(2), np.ones((2, 1)), 3, np.zeros(2), -np.eye(2), -np.eye(2)
            ),
        ),
        (
            "fit_dynamics 1 rollout",
            "at least 2 rollouts",
            lambda: fit_dynamics(np.zeros((1, 3, 2)), np.zeros((1, 3, 1))),
        ),
        (
            "fit_dynamics NaN",
            "NaN or inf",
            lambda: fit_dynamics(np.full((4, 3, 2), nan), np.zeros((4, 3, 1))),
        ),
        ("pi2_temperature kl 0", "[N]", lambda: pi2_temperature(np.ones((3, 4)), 0.0)),
        (
            "pi2_step NaN costs",
            "PI2 costs",
            lambda: pi2_step(tvlg(), np.zeros((4, 3, 1)), np.full((4, 3), nan)),
        ),
        (
            "pi2_step 1e308 costs",
            "overflow",
            lambda: pi2_step(tvlg(), np.zeros((4, 3, 1)), np.full((4, 3), 1e308)),
        ),
        ("resample_index 0 frames", "n=0", lambda: resample_index(0, 5)),
        ("resample_index 0 steps", "steps=0", lambda: resample_index(5, 0)),
        (
            "graph_cost NaN",
            "demo_ee",
            lambda: graph_cost(np.full((1, 3), nan), np.zeros((2, 3)), np.zeros((1, 3)), np.zeros((2, 3))),
        ),
        (
            "graph_cost negative weights",
            "weights",
            lambda: graph_cost(
                np.zeros((1, 3)),
                np.zeros((2, 3)),
                np.zeros((1, 3)),
                np.zeros((2, 3)),
                weights=-np.ones((1, 2)),
            ),
        ),
        ("GraphCostWeights smoothing 0", "smoothing_m=0.0", lambda: GraphCostWeights(smoothing_m=0.0)),
        ("GraphCostWeights NaN", "graph=nan", lambda: GraphCostWeights(graph=nan)),
    ],
    "masks": [
        ("hu_moments of 0..255 image", "not a mask", lambda: hu_moments(rgb[..., 0])),
        ("hu_moments NaN float mask", "not a mask", lambda: hu_moments(np.full((8, 8), nan))),
        ("hu_moments 3-D", "shape (8, 8, 3)", lambda: hu_moments(np.zeros((8, 8, 3), bool))),
        ("hu_moments empty mask", "empty", lambda: hu_moments(np.zeros((8, 8), bool))),
        ("clothing_features not a mask", "not a mask", lambda: clothing_features(rgb[..., 0])),
        ("clothing_features empty", "empty", lambda: clothing_features(np.zeros((8, 8), bool))),
        ("principal_direction empty", "empty", lambda: principal_direction(np.zeros((8, 8), bool))),
        ("state_features wrong grid shape", "shape (5, 5)", lambda: state_features(np.ones((5, 5), bool))),
        (
            "points_on_mask not 2-D",
            "shape (4, 4, 3)",
            lambda: points_on_mask(np.zeros((4, 4, 3), bool), np.zeros((1, 2))),
        ),
        ("garment_mask grey image", "shape (48, 64)", lambda: garment_mask(rgb[..., 0])),
        ("garment_mask float image", "uint8", lambda: garment_mask(rgb.astype(float))),
    ],
    "fit together": [
        ("compute_flow sizes differ", "differ in size", lambda: compute_flow(rgb, rgb[:40])),
        (
            "refined_flow flow wrong size",
            "(10, 10, 2)",
            lambda: refined_flow(rgb, rgb, flow=np.zeros((10, 10, 2))),
        ),
        (
            "ToolPose rgb size != intrinsics",
            "intrinsics describe 48 x 64",
            lambda: ToolPoseTracker(K, IDENTITY).update(np.zeros((96, 128, 3), np.uint8)),
        ),
        (
            "ToolPose depth size != rgb",
            "(10, 10)",
            lambda: ToolPoseTracker(K, IDENTITY).update(rgb, np.ones((10, 10))),
        ),
        (
            "edge_flags vertex index out of range",
            "(0, 5)",
            lambda: edge_flags(np.zeros((4, 4), bool), np.zeros((2, 2)), [(0, 5)]),
        ),
        (
            "graph_cost shapes differ",
            "robot_ee (2, 3)",
            lambda: graph_cost(np.zeros((1, 3)), np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3))),
        ),
        (
            "lqr_flm dims mismatch",
            "mismatched shapes",
            lambda: lqr_flm_step(
                tvlg(),
                LinearGaussianDynamics.linear(
                    np.eye(3), np.ones((3, 1)), 3, np.zeros(3), np.eye(3), 0.1 * np.eye(3)
                ),
                QuadraticCost(np.zeros((3, 3, 3)), np.zeros((3, 3)), np.zeros(3)),
                0.1,
            ),
        ),
    ],
    "model files": [
        (
            "classifier model of random bytes",
            "not a saved clothing-state classifier",
            lambda: ClothingStateClassifier.load(_file("model.joblib", np.random.default_rng(1).bytes(4096))),
        ),
        (
            "classifier model that is another pickle",
            "holds a list",
            lambda: ClothingStateClassifier.load(_file("list.joblib", pickle.dumps([1, 2, 3]))),
        ),
        (
            "classifier model missing",
            "no clothing-state classifier at",
            lambda: ClothingStateClassifier.load(Path(tempfile.gettempdir()) / "no_such_model.joblib"),
        ),
        (
            "descriptor weights of random bytes",
            "is not a safetensors file",
            lambda: DenseDescriptor.from_pretrained(
                _file("model.safetensors", np.random.default_rng(2).bytes(4096))
            ),
        ),
        (
            "descriptor weights without our metadata",
            "does not hold lerobot_fold descriptor weights",
            lambda: DenseDescriptor.from_pretrained(_safetensors_without_metadata()),
        ),
    ],
    "env and plugins": [
        ("FoldEnv reset seed -1", "seed=-1", lambda: FoldEnv(task="left_fold").reset(seed=-1)),
        ("FoldEnv reset seed 1.5", "seed=1.5", lambda: FoldEnv(task="left_fold").reset(seed=1.5)),
        ("FoldEnv task bogus", "'bogus'", lambda: FoldEnv(task="bogus")),
        ("FoldEnv max_episode_steps 0", "max_episode_steps=0", lambda: FoldEnv(max_episode_steps=0)),
        ("FoldEnv control_dt not a multiple", "control_dt=0.0123", lambda: FoldEnv(control_dt=0.0123)),
        ("FoldEnvOptions seed -3", "seed=-3", lambda: FoldEnvOptions(seed=-3)),
        ("--env.seed -1", "--env.seed=-1", lambda: FoldEnvConfig(seed=-1)),
        ("--env.observation_width 0", "observation_width=0", lambda: FoldEnvConfig(observation_width=0)),
        ("--env.camera bogus", "--env.camera", lambda: FoldEnvConfig(camera="bogus")),
        ("--robot.seed -1", "--robot.seed=-1", lambda: UR5SimConfig(seed=-1)),
        ("--robot.image_height 5", "image_height=5", lambda: UR5SimConfig(image_height=5)),
        ("--robot.camera_names empty", "camera_names", lambda: UR5SimConfig(camera_names=())),
    ],
}


ROWS = [(cls, name, culprit, call) for cls, cases in CASES.items() for name, culprit, call in cases]


@pytest.mark.filterwarnings("ignore:overflow encountered")
@pytest.mark.parametrize(("cls", "name", "culprit", "call"), ROWS, ids=[f"{r[0]}: {r[1]}" for r in ROWS])
def test_a_bad_input_raises_a_value_error_naming_it(cls, name, culprit, call):
    with pytest.raises((ValueError, FileNotFoundError)) as raised:  # FileNotFoundError: a missing file
        call()
    assert culprit in str(raised.value), str(raised.value)
