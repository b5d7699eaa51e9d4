"""The Python API of `lerobot_fold.pilqr` and `lerobot_fold.stg` refuses NaN and inf, wrong shapes, empty
inputs and out-of-range parameters with a `ValueError` naming the argument (docs/reliability.md).

`CASES` is a table by class, (name, what the message must name, the call), as in test_bad_inputs.py;
the tests after it check that valid inputs still give what they gave before the checks."""

import numpy as np
import pytest

from lerobot_fold.geometry.camera import CameraIntrinsics
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.pilqr.actor import TVLGActor, round_noise
from lerobot_fold.pilqr.algorithm import PILQR, PILQRConfig
from lerobot_fold.pilqr.cost import QuadraticCost, StateQuadraticCost, fit_quadratic_cost
from lerobot_fold.pilqr.dynamics import GMMDynamicsPrior, LinearGaussianDynamics, fit_dynamics
from lerobot_fold.pilqr.lqr_flm import backward_pass, expected_cost, forward_pass, kl_per_step, lqr_flm_step
from lerobot_fold.pilqr.pi2 import cost_to_go, pi2_step, pi2_weights
from lerobot_fold.pilqr.step_size import ResidualStepRule, residual_costs
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.stg.cost import graph_cost
from lerobot_fold.stg.encoder import (
    StgEncoder,
    StgEncoderConfig,
    decode_frame,
    encode_frame,
    quat_reference_of,
    stg_feature_names,
)
from lerobot_fold.stg.graph import GraphFrame, SpatioTemporalGraph, resample_index
from lerobot_fold.stg.quadratic import graph_cost_expansion, quadratic_model
from lerobot_fold.stg.sources import (
    BOARD_IDS,
    GraphSourceConfig,
    OracleGraphSource,
    PerceptionGraphSource,
    anchor_mask,
    resample_polyline,
)
from lerobot_fold.utils.validation import require_positive

nan, inf = float("nan"), float("inf")
A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.0], [0.1]])
X0 = np.array([1.0, 0.0])
K = CameraIntrinsics.from_fovy(64, 48)
IDENTITY = Pose(np.zeros(3), np.array([1.0, 0, 0, 0]))
RGB = np.random.default_rng(0).integers(0, 255, (48, 64, 3), np.uint8)


def problem(T=5):
    """The double integrator of tests/pilqr/test_pilqr_core.py: dynamics, cost ½xᵀx + 0.05u², controller."""
    dyn = LinearGaussianDynamics.linear(A, B, T, X0)
    cost = QuadraticCost(np.tile(np.diag([1.0, 1.0, 0.1]), (T, 1, 1)), np.zeros((T, 3)))
    return dyn, cost, TVLG.initial(T, 2, 1, std=1.0)


def lqr(**kwargs):
    dyn, cost, pol = problem()
    return lqr_flm_step(pol, dyn, cost, **({"kl_step": 0.1} | kwargs))


def backward(eta):
    dyn, cost, pol = problem()
    return backward_pass(pol, dyn, cost, eta)


def replay(noise, costs):
    dyn, cost, pol = problem()
    return residual_costs(pol, dyn, cost, noise, costs)


def rollouts(N=4, T=5, dX=2, dU=1, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(N, T, dX)), rng.normal(size=(N, T, dU))


def pilqr_update(mode="lqr_flm", costs=None, X=None):
    dyn, cost, pol = problem()
    Xr, U = rollouts(N=6)
    noise = np.random.default_rng(1).normal(size=(6, 5, 1))
    costs = np.ones((6, 5)) if costs is None else costs
    return PILQR(pol, PILQRConfig(mode=mode)).update(Xr if X is None else X, U, noise, costs, cost)


def frame(**kwargs):
    args = dict(
        t=0.0,
        ee=np.zeros((1, 3)),
        ee_quat=np.array([[1.0, 0, 0, 0]]),
        board=np.zeros((2, 3)),
        board_ids=("a", "b"),
        cloth=np.zeros((2, 3)),
    )
    return GraphFrame(**(args | kwargs))


def expansion(**kwargs):
    rng = np.random.default_rng(2)
    args = dict(
        x0=rng.normal(size=(4, 12)),
        ee=slice(0, 3),
        anchors=slice(5, 11),
        demo_ee=rng.normal(size=(4, 3)),
        demo_anchors=rng.normal(size=(4, 2, 3)),
    )
    return graph_cost_expansion(**(args | kwargs))


def encoded(**changes):
    board = np.tile(np.arange(len(BOARD_IDS), dtype=np.float64)[:, None], (1, 3))
    f = GraphFrame(0.0, np.zeros((1, 3)), [[1.0, 0, 0, 0]], board, BOARD_IDS, np.zeros((4, 3)))
    out = encode_frame(f, np.zeros(13), "left_fold")
    out.update(changes)
    return {k: v for k, v in out.items() if v is not None}


CASES = {
    "api: pilqr": [
        ("lqr_flm_step kl_step NaN", "kl_step=nan", lambda: lqr(kl_step=nan)),
        ("lqr_flm_step kl_step inf", "kl_step=inf", lambda: lqr(kl_step=inf)),
        (
            "lqr_flm_step kl_step NaN at one step",
            "kl_step=[0.1, nan",
            lambda: lqr(kl_step=[0.1, nan, 0.1, 0.1, 0.1]),
        ),
        ("lqr_flm_step kl_step of 3 for T=5", "kl_step has shape (3,)", lambda: lqr(kl_step=np.ones(3))),
        ("lqr_flm_step max_iterations 0", "max_iterations=0", lambda: lqr(max_iterations=0)),
        ("lqr_flm_step tolerance NaN", "tolerance=nan", lambda: lqr(tolerance=nan)),
        ("lqr_flm_step eta_init 0", "eta_init=0", lambda: lqr(eta_init=0)),
        ("backward_pass eta NaN", "backward_pass eta", lambda: backward(np.full(5, nan))),
        ("backward_pass eta of 3 for T=5", "backward_pass eta", lambda: backward(np.ones(3))),
        (
            "backward_pass dims mismatch",
            "mismatched shapes",
            lambda: backward_pass(TVLG.initial(5, 3, 1, std=1.0), *problem()[:2], np.ones(5)),
        ),
        (
            "forward_pass dims mismatch",
            "mismatched shapes",
            lambda: forward_pass(TVLG.initial(5, 3, 1, std=1.0), problem()[0]),
        ),
        (
            "kl_per_step horizons differ",
            "kl_per_step",
            lambda: kl_per_step(
                problem()[2], TVLG.initial(3, 2, 1, std=1.0), *forward_pass(problem()[2], problem()[0])
            ),
        ),
        ("fit_dynamics horizon 1", "T >= 2", lambda: fit_dynamics(*rollouts(T=1))),
        (
            "fit_dynamics regularization NaN",
            "regularization=nan",
            lambda: fit_dynamics(*rollouts(), regularization=nan),
        ),
        ("fit_dynamics no action entries", "non-empty X", lambda: fit_dynamics(*rollouts(dU=0))),
        (
            "GMMDynamicsPrior min_samples 0",
            "min_samples_per_cluster=0",
            lambda: GMMDynamicsPrior(min_samples_per_cluster=0),
        ),
        ("GMMDynamicsPrior max_rollouts 0", "max_rollouts=0", lambda: GMMDynamicsPrior(max_rollouts=0)),
        ("GMMDynamicsPrior strength NaN", "strength=nan", lambda: GMMDynamicsPrior(strength=nan)),
        (
            "GMMDynamicsPrior.update 2-D rollouts",
            "GMMDynamicsPrior.update needs",
            lambda: GMMDynamicsPrior().update(np.zeros((5, 2)), np.zeros((5, 1))),
        ),
        (
            "LinearGaussianDynamics.linear A not square",
            "square A",
            lambda: LinearGaussianDynamics.linear(np.zeros((2, 3)), B, 3, X0),
        ),
        ("LinearGaussianDynamics.linear T 0", "T=0", lambda: LinearGaussianDynamics.linear(A, B, 0, X0)),
        (
            "LinearGaussianDynamics F 2-D",
            "LinearGaussianDynamics.F",
            lambda: LinearGaussianDynamics(np.zeros((2, 3)), np.zeros(2), np.zeros((2, 2)), X0, np.eye(2)),
        ),
        (
            "pi2_step noise 2-D",
            "pi2_step: noise (4, 5)",
            lambda: pi2_step(problem()[2], np.zeros((4, 5)), np.ones((4, 5))),
        ),
        (
            "pi2_step residual_costs of another shape",
            "residual_costs (3, 5)",
            lambda: pi2_step(
                problem()[2], np.zeros((4, 5, 1)), np.ones((4, 5)), residual_costs=np.zeros((3, 5))
            ),
        ),
        (
            "pi2_step damping 0",
            "damping=0",
            lambda: pi2_step(problem()[2], np.zeros((4, 5, 1)), np.ones((4, 5)), damping=0),
        ),
        ("pi2_weights eta 0", "eta=0", lambda: pi2_weights(np.array([1.0, 2.0]), 0.0)),
        ("pi2_weights no rollout", "pi2_weights needs", lambda: pi2_weights(np.array([]), 1.0)),
        ("cost_to_go 1-D", "cost_to_go needs", lambda: cost_to_go(np.ones(5))),
        ("QuadraticCost C 2-D", "QuadraticCost.C", lambda: QuadraticCost(np.eye(3), np.zeros(3))),
        (
            "QuadraticCost C not square",
            "QuadraticCost.C",
            lambda: QuadraticCost(np.zeros((3, 3, 2)), np.zeros((3, 3))),
        ),
        ("QuadraticCost horizon 0", "T >= 1", lambda: QuadraticCost(np.zeros((0, 3, 3)), np.zeros((0, 3)))),
        (
            "QuadraticCost.evaluate state of 3 for dX=2",
            "QuadraticCost.evaluate",
            lambda: problem()[1].evaluate(np.zeros((2, 5, 3)), np.zeros((2, 5, 1))),
        ),
        (
            "QuadraticCost.step_cost t out of range",
            "t=9",
            lambda: problem()[1].step_cost(9, np.zeros(2), np.zeros(1)),
        ),
        (
            "QuadraticCost.tracking negative weight",
            "tracking wx",
            lambda: QuadraticCost.tracking(np.zeros((3, 2)), -np.ones(2), np.ones(1)),
        ),
        (
            "QuadraticCost.tracking x_ref 1-D",
            "tracking x_ref",
            lambda: QuadraticCost.tracking(np.zeros(3), np.ones(3), np.ones(1)),
        ),
        (
            "fit_quadratic_cost costs of T=2 for T=3",
            "fit_quadratic_cost needs",
            lambda: fit_quadratic_cost(*rollouts(T=3), np.zeros((4, 2))),
        ),
        (
            "fit_quadratic_cost NaN costs",
            "fit_quadratic_cost costs",
            lambda: fit_quadratic_cost(*rollouts(T=3), np.full((4, 3), nan)),
        ),
        (
            "fit_quadratic_cost pool -1",
            "pool=-1",
            lambda: fit_quadratic_cost(*rollouts(T=3), np.ones((4, 3)), pool=-1),
        ),
        (
            "fit_quadratic_cost 0 rollouts",
            "fit_quadratic_cost X",
            lambda: fit_quadratic_cost(np.zeros((0, 3, 2)), np.zeros((0, 3, 1)), np.zeros((0, 3))),
        ),
        (
            "StateQuadraticCost.step_cost missing entry",
            "observation lacks 'x'",
            lambda: StateQuadraticCost(problem()[1], ("x",)).step_cost(0, {}, np.zeros(1)),
        ),
        (
            "TVLG no state entries",
            "dX >= 1",
            lambda: TVLG(np.zeros((3, 1, 0)), np.zeros((3, 1)), np.ones((3, 1, 1))),
        ),
        ("TVLG.initial T -1", "T=-1", lambda: TVLG.initial(-1, 2, 1, std=1.0)),
        ("TVLG.initial dX 0", "dX=0", lambda: TVLG.initial(3, 0, 1, std=1.0)),
        (
            "TVLG.initial std of 3 for dU=1",
            "std has shape (3,)",
            lambda: TVLG.initial(3, 2, 1, std=np.ones(3)),
        ),
        (
            "TVLG.act noise of 3 for dU=1",
            "noise has shape (3,)",
            lambda: problem()[2].act(0, np.zeros(2), np.zeros(3)),
        ),
        ("TVLG.act NaN state", "state x contains NaN", lambda: problem()[2].act(0, np.full(2, nan))),
        (
            "residual_costs costs of T=3 for T=5",
            "residual_costs costs (4, 3)",
            lambda: replay(np.zeros((4, 5, 1)), np.zeros((4, 3))),
        ),
        (
            "residual_costs NaN costs",
            "residual_costs costs",
            lambda: replay(np.zeros((4, 5, 1)), np.full((4, 5), nan)),
        ),
        ("ResidualStepRule.initial T 0", "T=0", lambda: ResidualStepRule().initial(0)),
        (
            "ResidualStepRule.kl_step NaN multiplier",
            "step_mult",
            lambda: ResidualStepRule().kl_step(np.array([nan, 1.0])),
        ),
        (
            "ResidualStepRule.update residual of T=3 for T=5",
            "ResidualStepRule.update needs",
            lambda: ResidualStepRule().update(np.ones(5), np.zeros((4, 3)), np.zeros((4, 5))),
        ),
        (
            "ResidualStepRule.update NaN residual",
            "ResidualStepRule.update residual",
            lambda: ResidualStepRule().update(np.ones(5), np.full((4, 5), nan), np.ones((4, 5))),
        ),
        ("PILQRConfig pi2_kl_step NaN", "pi2_kl_step=nan", lambda: PILQRConfig(pi2_kl_step=nan)),
        ("PILQRConfig damping NaN", "damping=nan", lambda: PILQRConfig(damping=nan)),
        ("PILQRConfig gmm_max_rollouts 0", "gmm_max_rollouts=0", lambda: PILQRConfig(gmm_max_rollouts=0)),
        ("PILQRConfig step_rule None", "step_rule", lambda: PILQRConfig(step_rule=None)),
        ("PILQR policy not a TVLG", "PILQR policy", lambda: PILQR(np.zeros(3))),
        (
            "PILQR.update NaN costs (lqr_flm)",
            "PILQR.update costs contains NaN",
            lambda: pilqr_update(costs=np.full((6, 5), nan)),
        ),
        (
            "PILQR.update states of 3 for dX=2 (pi2)",
            "do not fit the controller",
            lambda: pilqr_update("pi2", X=np.zeros((6, 5, 3))),
        ),
        (
            "TVLGActor NaN noise",
            "TVLGActor noise",
            lambda: TVLGActor(problem()[2], noise=np.full((5, 1), nan)),
        ),
        ("TVLGActor policy None", "TVLGActor policy", lambda: TVLGActor(None)),
        ("round_noise horizon 0", "horizon=0", lambda: round_noise(0, 2, 0, 1)),
    ],
    "api: stg": [
        (
            "StgEncoder.update depth uint16 millimetres",
            "divide it by 1000",
            lambda: StgEncoder(K, IDENTITY).update(RGB, np.full((48, 64), 1000, np.uint16), np.zeros(13)),
        ),
        (
            "StgEncoder.update depth float millimetres",
            "depth looks like millimetres",
            lambda: StgEncoder(K, IDENTITY).update(RGB, np.full((48, 64), 950.0), np.zeros(13)),
        ),
        (
            "StgEncoder.update agent_pos of 5",
            "agent_pos has 5 entries",
            lambda: StgEncoder(K, IDENTITY, StgEncoderConfig(ee_source="kinematics")).update(
                RGB, np.ones((48, 64)), np.zeros(5)
            ),
        ),
        ("StgEncoder fps 0", "fps=0", lambda: StgEncoder(K, IDENTITY, fps=0)),
        ("PerceptionGraphSource fps NaN", "fps=nan", lambda: PerceptionGraphSource(K, IDENTITY, fps=nan)),
        ("OracleGraphSource fps -10", "fps=-10", lambda: OracleGraphSource(fps=-10)),
        (
            "PerceptionGraphSource.update plate_world not a Pose",
            "plate_world",
            lambda: PerceptionGraphSource(K, IDENTITY).update(
                RGB, np.ones((48, 64)), plate_world=np.zeros(7)
            ),
        ),
        (
            "StgEncoder.from_calibration 3 intrinsics",
            "intrinsics (fx, fy, cx, cy)",
            lambda: StgEncoder.from_calibration(np.ones(3), np.r_[0, 0, 0, 1.0, 0, 0, 0], 64, 48),
        ),
        (
            "StgEncoder.from_calibration width NaN",
            "width=nan",
            lambda: StgEncoder.from_calibration(np.ones(4), np.r_[0, 0, 0, 1.0, 0, 0, 0], nan, 48),
        ),
        (
            "StgEncoderConfig graph not a config",
            "StgEncoderConfig.graph",
            lambda: StgEncoderConfig(graph={"task": "left_fold"}),
        ),
        ("GraphSourceConfig n_cloth 2.5", "n_cloth=2.5", lambda: GraphSourceConfig(n_cloth=2.5)),
        ("GraphSourceConfig flag_window 1.5", "flag_window=1.5", lambda: GraphSourceConfig(flag_window=1.5)),
        ("anchor_mask bogus task", "'bogus'", lambda: anchor_mask("bogus")),
        (
            "encode_frame bogus task",
            "'bogus'",
            lambda: encode_frame(decode_frame(0.0, encoded()), np.zeros(13), "bogus"),
        ),
        ("resample_polyline n 0", "n=0", lambda: resample_polyline(np.eye(3), 0)),
        (
            "resample_polyline no points",
            "resample_polyline needs",
            lambda: resample_polyline(np.zeros((0, 3)), 4),
        ),
        ("resample_index NaN steps", "steps=nan", lambda: resample_index(5, nan)),
        ("resample_index 2.5 steps", "steps=2.5", lambda: resample_index(5, 2.5)),
        (
            "GraphFrame no end-effector vertex",
            "GraphFrame.ee must be",
            lambda: frame(ee=np.zeros((0, 3)), ee_quat=np.zeros((0, 4))),
        ),
        (
            "GraphFrame no board vertex",
            "GraphFrame.board must be",
            lambda: frame(board=np.zeros((0, 3)), board_ids=()),
        ),
        ("GraphFrame zero quaternion", "zero quaternion", lambda: frame(ee_quat=np.zeros((1, 4)))),
        ("GraphFrame NaN age", "GraphFrame.ee_age", lambda: frame(ee_age=np.array([nan]))),
        ("GraphFrame age 1.5", "GraphFrame.ee_age", lambda: frame(ee_age=np.array([1.5]))),
        ("SpatioTemporalGraph of arrays", "must be GraphFrame", lambda: SpatioTemporalGraph((np.zeros(3),))),
        (
            "cost_against a list",
            "robot must be a SpatioTemporalGraph",
            lambda: SpatioTemporalGraph((frame(),)).cost_against([frame()]),
        ),
        (
            "graph_cost no board vertex",
            "demo_board",
            lambda: graph_cost(np.zeros((1, 3)), np.zeros((0, 3)), np.zeros((1, 3)), np.zeros((0, 3))),
        ),
        ("graph_cost_expansion x0 1-D", "x0 must be", lambda: expansion(x0=np.zeros(12))),
        ("graph_cost_expansion NaN x0", "x0 contains NaN", lambda: expansion(x0=np.full((4, 12), nan))),
        (
            "graph_cost_expansion NaN demo_ee",
            "demo_ee contains NaN",
            lambda: expansion(demo_ee=np.full((4, 3), nan)),
        ),
        ("graph_cost_expansion ee slice of 2", "ee=slice(0, 2", lambda: expansion(ee=slice(0, 2))),
        (
            "graph_cost_expansion negative weights",
            "weights",
            lambda: expansion(weights=np.array([1.0, -1.0])),
        ),
        ("graph_cost_expansion NaN weights", "weights", lambda: expansion(weights=np.array([1.0, nan]))),
        ("graph_cost_expansion weights of 3 for n_b=2", "weights", lambda: expansion(weights=np.ones(3))),
        ("graph_cost_expansion alpha inf", "alpha=inf", lambda: expansion(alpha=inf)),
        (
            "graph_cost_expansion flags of 3 for n_b=2",
            "flags (3,)",
            lambda: expansion(flags=np.ones(3, bool)),
        ),
        (
            "quadratic_model hess of another size",
            "quadratic_model needs",
            lambda: quadratic_model(np.zeros((4, 3)), np.zeros(4), np.zeros((4, 3)), np.zeros((4, 2, 2))),
        ),
        (
            "decode_frame missing board",
            "observation.stg.board",
            lambda: decode_frame(0.0, encoded(**{"observation.stg.board": None})),
        ),
        (
            "decode_frame board of 47",
            "observation.stg.board has 47",
            lambda: decode_frame(0.0, encoded(**{"observation.stg.board": np.zeros(47)})),
        ),
        (
            "quat_reference_of no orientation",
            "quat_reference_of needs",
            lambda: quat_reference_of(np.zeros((0, 4))),
        ),
        ("stg_feature_names n_cloth 0", "n_cloth=0", lambda: stg_feature_names(0)),
    ],
}


ROWS = [(cls, name, culprit, call) for cls, cases in CASES.items() for name, culprit, call in cases]


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize(("cls", "name", "culprit", "call"), ROWS, ids=[f"{r[0]}: {r[1]}" for r in ROWS])
def test_a_bad_api_input_raises_a_value_error_naming_it(cls, name, culprit, call):
    with pytest.raises(ValueError) as raised:
        call()
    assert culprit in str(raised.value), str(raised.value)


def test_require_positive_refuses_nan_and_inf():
    for value in (nan, inf, -inf, 0.0, -1.0):
        with pytest.raises(ValueError, match="must be finite and > 0"):
            require_positive("Owner", x=value)
    require_positive("Owner", x=1e-300)


def test_lqr_flm_step_with_a_finite_kl_step_gives_what_it_gave_before():
    T = 10
    dyn, cost, pol = problem(T)
    new, info = lqr_flm_step(pol, dyn, cost, 0.2)
    assert info["converged"] and not info["failed"] and info["iterations"] == 4
    np.testing.assert_allclose(info["kl"], 0.2, rtol=0.1)
    assert expected_cost(new, dyn, cost) == pytest.approx(4.98583303227245, rel=1e-6)
    assert float(new.cov.sum()) == pytest.approx(4.250114721824059, rel=1e-6)
    assert float(new.K.sum()) == pytest.approx(-15.341533256820831, rel=1e-6)
    per_step, _ = lqr_flm_step(pol, dyn, cost, np.full(T, 0.2))
    np.testing.assert_array_equal(per_step.K, new.K)


def test_the_other_pilqr_steps_give_what_they_gave_before():
    T = 10
    dyn, cost, pol = problem(T)
    rng = np.random.default_rng(0)
    noise, costs = rng.normal(size=(8, T, 1)), rng.random((8, T))
    stepped, _ = pi2_step(pol, noise, costs, 0.5)
    assert float(stepped.k.sum()) == pytest.approx(2.503092220777839, rel=1e-6)
    assert float(stepped.cov.sum()) == pytest.approx(7.6854945594684665, rel=1e-6)
    X, U = rng.normal(size=(8, T, 2)), rng.normal(size=(8, T, 1))
    fitted = fit_dynamics(X, U)
    assert float(fitted.F.sum()) == pytest.approx(1.6879277387587177, rel=1e-6)
    assert float(fitted.cov.sum()) == pytest.approx(8.481739539146155, rel=1e-6)
    model = fit_quadratic_cost(X, U, costs)
    assert float(model.cc.sum()) == pytest.approx(6.059052871950804, rel=1e-6)
    assert float(residual_costs(pol, dyn, cost, noise, costs).sum()) == pytest.approx(
        -2.381083984757678, rel=1e-6
    )
    # a cost of the states alone (dU = 0), as the TCN task fits it
    assert fit_quadratic_cost(X, U[..., :0], costs).C.shape == (T, 2, 2)


def test_metric_depth_passes_the_millimetre_check():
    from lerobot_fold.stg.sources import require_depth_in_metres

    depth = np.full((48, 64), 0.9, np.float32)
    depth[:10] = 0.0  # no reading
    depth[10:20] = np.nan
    require_depth_in_metres(depth)
    require_depth_in_metres(depth[..., None])
    require_depth_in_metres(np.zeros((48, 64)))  # all invalid: left to the depth readers
    require_depth_in_metres(None)
    with pytest.raises(ValueError, match="divide it by 1000"):
        require_depth_in_metres((np.nan_to_num(depth) * 1000).astype(np.uint16))
