"""The graph cost of PILQR (`lerobot_fold.learn.graph_task`): the demonstration's graph, Eq. (1) per step,
its quadratic model and the initial controller taken from the video."""

import numpy as np
import pytest

from lerobot_fold.geometry.transforms import Pose, axis_angle_matrix, quat_from_matrix
from lerobot_fold.learn.demo_graph import DemoGraph
from lerobot_fold.learn.graph_cost import GraphCost, GraphCostWeights
from lerobot_fold.learn.imitation import video_actions
from lerobot_fold.stg.cost import graph_cost
from lerobot_fold.stg.graph import GraphFrame, SpatioTemporalGraph
from lerobot_fold.stg.sources import anchor_mask
from lerobot_fold.stg.state import FOLD_STATE_DIM, state_slices

AGES = [3, 2, 1, 0, 1, 0, 0, 1, 2]


def test_demo_graph_marks_what_the_marker_measured_and_fills_gaps_between_sightings(synthetic_graph):
    g = synthetic_graph(AGES)
    # as a live source holds them: before the first sighting its pose, a gap the last sighting's
    held = [g.frames[3].ee if k < 3 else (g.frames[3].ee if k == 4 else f.ee) for k, f in enumerate(g.frames)]
    g = SpatioTemporalGraph(
        tuple(
            GraphFrame(f.t, e, f.ee_quat, f.board, f.board_ids, f.cloth, f.flags, f.ee_age)
            for f, e in zip(g.frames, held, strict=True)
        )
    )
    demo = DemoGraph.from_graph(g, "left_fold")
    np.testing.assert_array_equal(demo.measured, [False, False, False, True, True, True, True, False, False])
    np.testing.assert_allclose(demo.ee[4], [0.04, 0.1, 0.26])  # halfway between sightings 3 and 5
    with pytest.raises(ValueError, match="never seen"):
        DemoGraph.from_graph(synthetic_graph([1, 2, 3]), "left_fold")


def test_lead_in_runs_from_the_robot_to_the_first_sighting_and_resampling_keeps_the_ends(synthetic_graph):
    demo = DemoGraph.from_graph(synthetic_graph(AGES), "left_fold")
    start = Pose([0.0, 0.0, 0.5], [1.0, 0, 0, 0])
    led = demo.with_lead_in(start)
    np.testing.assert_allclose(led.ee[0], start.position)
    np.testing.assert_allclose(led.ee[1], start.position + (demo.ee[3] - start.position) / 3)
    np.testing.assert_allclose(led.ee[3:], demo.ee[3:])
    np.testing.assert_array_equal(led.measured, demo.measured)
    long = led.resample(17)
    assert len(long) == 17
    np.testing.assert_allclose(long.ee[[0, -1]], led.ee[[0, -1]])


def test_lead_out_returns_from_the_last_sighting_to_home_and_is_costed_on_every_edge(synthetic_graph):
    demo = DemoGraph.from_graph(synthetic_graph(AGES), "left_fold")  # sightings 3..6, then 2 held frames
    home = Pose(demo.ee[6] + [0.0, 0.0, 0.2], [1.0, 0, 0, 0])
    led = demo.with_lead_out(home, step_m=0.04)
    assert len(led) == 7 + 5  # the held frames dropped, 20 cm in 4 cm steps
    np.testing.assert_allclose(led.ee[:7], demo.ee[:7])
    np.testing.assert_allclose(led.ee[7], demo.ee[6] + [0, 0, 0.04])
    np.testing.assert_allclose(led.ee[-1], home.position)
    np.testing.assert_allclose(led.quat[-1], home.quat, atol=1e-12)
    np.testing.assert_array_equal(led.measured, [False] * 3 + [True] * 9)
    assert led.flags[7:].all() and (led.board[7:] == demo.board[6]).all()
    cost = GraphCost(led, GraphCostWeights(graph=1.0, action=1.0))
    off = led.ee[-1] + [0.0, 0.0, 0.1]  # 10 cm off home: each of the 16 edges counts it
    assert cost.graph_loss(len(led) - 1, off, led.board[-1], led.quat[-1], np.zeros(7)) == pytest.approx(1.6)
    with pytest.raises(ValueError, match="step_m"):
        demo.with_lead_out(home, step_m=0.0)


def test_step_cost_is_eq1_on_measured_steps_and_pure_stg_bounds_refined(synthetic_graph):
    demo = DemoGraph.from_graph(synthetic_graph(AGES), "left_fold")
    w = GraphCostWeights(graph=10.0, action=2.0)
    refined, pure = GraphCost(demo, w), GraphCost(demo, w, use_flags=False)
    rng = np.random.default_rng(1)
    u = rng.normal(size=7) * 0.01
    for t in range(len(demo)):
        ee, board = demo.ee[t] + rng.normal(size=3) * 0.02, demo.board[t] + rng.normal(size=(16, 3)) * 0.01
        c = refined.graph_loss(t, ee, board, demo.quat[t], u)
        eq1 = graph_cost(demo.ee[t][None], demo.board[t], ee[None], board, flags=demo.flags[t][None])
        want = (10.0 * eq1 if demo.measured[t] else 0.0) + u @ u
        assert c == pytest.approx(want)
        assert pure.graph_loss(t, ee, board, demo.quat[t], u) >= c - 1e-12
    assert refined.graph_loss(0, demo.ee[0] + 1.0, demo.board[0], demo.quat[0], 0 * u) == 0.0  # unmeasured


def test_the_cost_model_is_the_smoothed_cost_at_its_expansion_point(synthetic_graph):
    demo = DemoGraph.from_graph(synthetic_graph(AGES), "left_fold")
    w = GraphCostWeights(graph=10.0, action=1.0, rotation=3.0, smoothing_m=1e-5)
    loss = GraphCost(demo, w)
    sl, rng = state_slices(), np.random.default_rng(2)
    X = np.zeros((3, len(demo), FOLD_STATE_DIM))
    X[..., sl["plate_position"]] = demo.ee + rng.normal(size=(3, len(demo), 3)) * 0.03
    X[..., sl["anchor_points"]] = demo.board[:, anchor_mask("left_fold")].reshape(len(demo), 6) + 0.01
    X[..., sl["plate_orientation"]] = [1.0, 0, 0, 0.05]
    model = loss.model(X, None, None)
    x0, u = X.mean(0), rng.normal(size=(len(demo), 7)) * 0.01
    board = demo.board.copy()
    board[:, anchor_mask("left_fold")] = x0[:, sl["anchor_points"]].reshape(len(demo), 2, 3)
    want = [
        loss.graph_loss(t, x0[t, sl["plate_position"]], board[t], x0[t, sl["plate_orientation"]], u[t])
        for t in range(len(demo))
    ]
    np.testing.assert_allclose(model.evaluate(x0[None], u[None])[0], want, rtol=1e-4, atol=1e-6)


def test_video_actions_retrace_the_demonstrated_plate_in_the_world(synthetic_graph):
    demo = DemoGraph.from_graph(synthetic_graph([0] * 6), "left_fold")
    rot = quat_from_matrix(axis_angle_matrix([0, 0, 1], 0.3))
    demo.quat[:] = [quat_from_matrix(axis_angle_matrix([1, 0, 0], 0.1 * k)) for k in range(6)]
    board_pose = Pose([0.4, -0.2, 0.8], rot)
    k = video_actions(demo, board_pose)
    pose = board_pose @ Pose(demo.ee[0], demo.quat[0])
    for t in range(5):
        position, quat = pose.position + k[t, :3], pose.quat + k[t, 3:]
        pose = Pose(position, quat / np.linalg.norm(quat))
        want = board_pose @ Pose(demo.ee[t + 1], demo.quat[t + 1])
        np.testing.assert_allclose(pose.position, want.position, atol=1e-12)
        assert abs(pose.quat @ want.quat) == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_array_equal(k[-1], 0.0)


def test_the_rollout_transform_pairs_the_cost_with_the_state_before_the_action(synthetic_graph):
    import torch
    from tensordict import TensorDict

    from lerobot_fold.learn.robot_graph import RobotGraphObservation, StepCostReward
    from lerobot_fold.stg.state import STATE_SIZES

    demo = DemoGraph.from_graph(synthetic_graph([0] * 5), "left_fold")
    loss = GraphCost(demo, GraphCostWeights(graph=10.0, action=1.0))
    graph, reward = RobotGraphObservation("left_fold"), StepCostReward(loss)
    graph._encode = lambda td: td.set("stg_ee", torch.zeros(3))  # no camera here: mark the re-encoding

    def step(before, after):  # the transforms in their rollout order
        return reward._step(before, graph._step(before, after))

    rng = np.random.default_rng(3)
    ee, board, u = demo.ee[2] + 0.01, demo.board[2] + 0.002, rng.normal(size=7) * 0.01
    before = TensorDict(
        {
            **{k: torch.full((n,), 0.5) for k, n in STATE_SIZES.items()},
            "stg_ee": torch.tensor(ee),
            "stg_quat": torch.tensor(demo.quat[2]),
            "stg_board": torch.tensor(board.ravel()),
            "frame_index": torch.tensor([2]),
            "action": torch.tensor(u),
        },
        batch_size=[],
    )
    after = step(before, TensorDict({"reward": torch.zeros(1)}, batch_size=[]))
    want = loss.graph_loss(2, ee, board, demo.quat[2], u)
    assert (
        float(after["reward"]) == pytest.approx(-want, rel=1e-6) and float(after["stg_ee"].abs().sum()) == 0
    )
    crashed = step(before, TensorDict({"reward": torch.tensor([float("nan")])}, batch_size=[]))
    assert torch.isnan(crashed["reward"]).all()
    for key in (*STATE_SIZES, "stg_ee", "stg_board"):  # the last graph repeated, as the env repeats its frame
        assert torch.equal(crashed[key], before[key]), key


def test_a_board_frame_controller_is_sent_in_the_base_frame_and_keeps_its_own_action(synthetic_graph):
    """action_frame=board: the env gets M(board, plate) u (`frame_to_base`), the rollout keeps u; the
    video's initial controller is then the demonstration's own board-frame deltas."""
    from types import SimpleNamespace

    import torch
    from tensordict import TensorDict

    from lerobot_fold.geometry.action import frame_to_base
    from lerobot_fold.learn.robot_graph import BoardFrameAction, RobotGraphObservation

    demo = DemoGraph.from_graph(synthetic_graph([0] * 5), "left_fold")
    board = Pose([0.42, 0.03, 0.0], quat_from_matrix(axis_angle_matrix([0, 0, 1], -0.12)))
    plate = quat_from_matrix(axis_angle_matrix([1, 0, 0], 2.8))
    u = np.random.default_rng(2).normal(size=7) * 0.01
    td = TensorDict(
        {"action": torch.tensor(u), "agent_pos": torch.tensor(np.r_[np.zeros(9), plate])}, batch_size=[]
    )
    graph = RobotGraphObservation("left_fold")
    transform = BoardFrameAction(graph)
    with pytest.raises(RuntimeError, match="before any reset"):
        transform.inv(td)
    graph.encoder = SimpleNamespace(board_pose=board)
    sent = transform.inv(td)
    np.testing.assert_allclose(sent["action"].numpy(), frame_to_base(board, plate) @ u, atol=1e-12)
    np.testing.assert_array_equal(td["action"].numpy(), u)
    # the video's board-frame deltas, sent through the board, are its base-frame deltas, step for step
    # (a board turned 2.9 rad, so that the sign of the quaternion map changes along the way)
    demo.quat[:] = [quat_from_matrix(axis_angle_matrix([0.3, 0, 1], 0.15 * k)) for k in range(5)]
    turned = Pose(board.position, quat_from_matrix(axis_angle_matrix([0, 0, 1], 2.9)))
    in_board, in_base = video_actions(demo, None), video_actions(demo, turned)
    signs = set()
    for t in range(4):
        plate = (turned @ Pose(demo.ee[t], demo.quat[t])).quat
        M = frame_to_base(turned, plate)
        signs.add(float(np.sign(M[3, 3] / turned.quat[0])))
        np.testing.assert_allclose(M @ in_board[t], in_base[t], atol=1e-12)
    assert signs == {1.0, -1.0}


def test_a_board_frame_controller_is_refused_where_the_plate_turns_half_round_the_board(synthetic_graph):
    from lerobot_fold.learn.imitation import fold_imitation

    demo = DemoGraph.from_graph(synthetic_graph([0] * 5), "right_fold")
    demo.quat[:] = [quat_from_matrix(axis_angle_matrix([0, 0, 1], a)) for a in np.linspace(2.0, np.pi, 5)]
    with pytest.raises(ValueError, match="--action_frame=base"):
        fold_imitation(demo, np.full(7, 0.003), action_frame="board")


@pytest.mark.parametrize(("last_angle", "frame"), [(2.0, "board"), (np.pi, "base")])
def test_auto_takes_the_board_frame_unless_the_plate_turns_half_round_it(synthetic_graph, last_angle, frame):
    """`--action_frame=auto`: up to 2 rad against the board (|w| = 0.54) the board frame; a half turn
    (|w| = 0, the right fold's) the base frame."""
    from lerobot_fold.learn.imitation import chosen_action_frame

    demo = DemoGraph.from_graph(synthetic_graph([0] * 5), "right_fold")
    angles = np.linspace(0.0, last_angle, 5)
    demo.quat[:] = [quat_from_matrix(axis_angle_matrix([0, 0, 1], a)) for a in angles]
    assert chosen_action_frame(demo) == frame


def test_the_training_worlds_variation_reaches_the_robots_start_and_every_rollouts_env(
    synthetic_graph, monkeypatch
):
    from lerobot_fold.learn import imitation

    asked = []
    start = Pose(np.array([0.0, 0.0, 0.5]), np.array([1.0, 0.0, 0.0, 0.0]))
    monkeypatch.setattr(imitation, "robot_start", lambda *a: asked.append(a) or (start, start))
    demo = DemoGraph.from_graph(synthetic_graph(AGES), "left_fold")
    setup = imitation.fold_imitation(demo, np.full(7, 0.003), variation="table")
    assert asked[0][-1] == "table" and setup.options.variation == "table"
    nominal = imitation.fold_imitation(demo, np.full(7, 0.003))
    assert nominal.options.variation == "none"
    # A checkpoint learned in one variation is not resumed in the other: the task names differ.
    assert setup.name_suffix == "_table" and nominal.name_suffix == ""
    with pytest.raises(ValueError, match="viewpoint"):
        imitation.fold_imitation(demo, np.full(7, 0.003), variation="fog")


def test_a_half_turn_keeps_its_quaternion_sign_in_the_demonstrations_hemisphere(synthetic_graph):
    """The right fold turns the plate about 180 degrees of yaw: with w >= 0 its quaternion flips sign
    at w = 0 (a jump of 2 in ||q - q^E||); in the hemisphere of `quat_reference_of` it is continuous."""
    from lerobot_fold.stg.encoder import in_hemisphere, quat_reference_of

    yaw = np.deg2rad(np.linspace(80, 200, 25))
    path = np.stack([quat_from_matrix(axis_angle_matrix(np.array([0, 0, 1.0]), a)) for a in yaw])  # w >= 0
    assert np.min(np.sum(path[1:] * path[:-1], axis=1)) < 0  # the w >= 0 convention flips mid-path
    r = quat_reference_of(path)
    aligned = in_hemisphere(path, r)
    assert np.min(np.sum(aligned[1:] * aligned[:-1], axis=1)) > 0.99  # continuous
    np.testing.assert_allclose(np.abs(np.sum(aligned * path, axis=1)), 1.0)  # the same rotations
    demo = DemoGraph.from_graph(synthetic_graph(AGES), "left_fold")
    assert demo.in_hemisphere(-np.asarray(demo.quat_reference())).quat[3, 0] <= 0  # the sign follows r


def test_the_encoder_and_the_policy_config_carry_the_reference(synthetic_graph):
    from lerobot_fold.geometry.layout import GRAPH_STATE
    from lerobot_fold.stg.encoder import graph_state
    from lerobot_policy_stg_pilqr import StgPilqrConfig

    frame = synthetic_graph(AGES).frames[3]
    q = frame.ee_quat[0]
    for r in ((1.0, 0, 0, 0), tuple(-q)):
        g = graph_state(frame, "left_fold", r)[GRAPH_STATE["plate_quat"]]
        assert g @ np.asarray(r) >= 0 and abs(abs(g @ q) - 1) < 1e-9
    assert StgPilqrConfig(quat_reference=[0, 0, 0, 2.0]).quat_reference == [0, 0, 0, 1.0]
    with pytest.raises(ValueError, match="quat_reference"):
        StgPilqrConfig(quat_reference=[0, 0, 0, 0])


def test_approach_anchors_keep_the_folded_panels_free_edge_until_it_moves(synthetic_graph):
    demo = DemoGraph.from_graph(
        synthetic_graph(AGES), "left_fold"
    )  # every corner drifts (1, 1, 1) mm a frame
    assert demo.panel_motion_start(0.005) == 3  # sqrt(3) k mm > 5 mm from k = 3 on
    assert demo.panel_motion_start(1.0) == len(demo)  # never
    anchored = demo.with_approach_anchors(0.005)
    a = anchor_mask("left_fold")
    assert anchored.flags[:3, a].all()
    np.testing.assert_array_equal(anchored.flags[:3, ~a], demo.flags[:3, ~a])  # the flow's flags stay
    np.testing.assert_array_equal(anchored.flags[3:], demo.flags[3:])
    with pytest.raises(ValueError, match="move_m"):
        demo.panel_motion_start(0.0)


@pytest.mark.slow
def test_a_graph_training_run_writes_its_rollouts_with_the_robots_camera(synthetic_graph, tmp_path):
    from lerobot.datasets import LeRobotDataset

    from lerobot_fold.learn.graph_task import make_graph_task
    from lerobot_fold.pilqr.trainer import PILQRTrainer, TrainerConfig

    demo = DemoGraph.from_graph(synthetic_graph(AGES), "left_fold")
    task = make_graph_task(
        demo, "graph", GraphCostWeights(), np.full(7, 0.003), horizon=4, init="hold", seed=1
    )
    trainer = PILQRTrainer(
        task,
        TrainerConfig(
            iterations=1, rollouts_per_iteration=2, num_envs=2, seed=1, output_dir=tmp_path, logger="none"
        ),
    )
    trainer.train(progress=False)
    ds = LeRobotDataset("local/rollouts", root=tmp_path / "rollouts", video_backend="pyav")
    assert ds.meta.total_episodes == trainer.rollouts_used == 2 and len(ds) == 2 * 4
    assert ds.meta.fps == 10 and ds.meta.robot_type == "ur5_sim"
    features = ds.meta.features
    assert features["observation.state"]["shape"] == (13,) and features["observation.tvlg_state"][
        "shape"
    ] == (21,)
    assert features["observation.images.workspace"]["dtype"] == "video"
    assert {f"next.phase.{p}" for p in ("approaching", "lifting", "rotating", "pushing")} <= set(features)
    frame = ds[5]
    assert frame["observation.images.workspace"].shape == (3, 240, 320)
    assert frame["observation.images.workspace"].float().std() > 0.01  # a rendered scene, not a blank
    assert frame["observation.stg.board"].shape == (48,) and int(frame["episode_index"]) == 1
    assert not bool(frame["next.phase.approaching"])  # a held home pose approaches nothing


def test_a_gap_from_above_the_board_to_under_a_panel_descends_first_then_slides_in(synthetic_graph):
    graph = synthetic_graph([0, 1, 2, 3, 4, 0, 0])  # seen at 0, lost for 1-4, seen again at 5
    frames = list(graph.frames)
    above, under = np.array([0.36, 0.16, 0.05]), np.array([0.30, 0.16, -0.015])
    for k, p in ((0, above), (5, under), (6, under + [-0.02, 0, 0])):
        f = frames[k]
        frames[k] = GraphFrame(
            f.t, p[None], f.ee_quat, f.board, f.board_ids, f.cloth, flags=f.flags, ee_age=f.ee_age
        )
    demo = DemoGraph.from_graph(SpatioTemporalGraph(tuple(frames)), "right_fold")
    path = demo.ee[:6]
    # 6.5 cm down, then 6 cm across, in 5 equal steps of the 12.5 cm path: z first, x after
    np.testing.assert_allclose(path[:, 2], [0.05, 0.025, 0.0, -0.015, -0.015, -0.015], atol=1e-9)
    np.testing.assert_allclose(path[:, 0], [0.36, 0.36, 0.36, 0.35, 0.325, 0.30], atol=1e-9)
    assert (path[path[:, 2] > -0.015, 0] == 0.36).all()  # above the panel's underside: still outside its edge
    # a gap that stays above the board is the straight interpolation
    straight = DemoGraph.from_graph(synthetic_graph([0, 1, 2, 0]), "right_fold")
    np.testing.assert_allclose(
        straight.ee[1], straight.ee[0] + (straight.ee[3] - straight.ee[0]) / 3, atol=1e-9
    )


@pytest.mark.parametrize("task", ["left_fold", "right_fold", "mid_fold"])
def test_the_one_recipe_parses_for_every_fold_with_nothing_chosen_per_fold(task):
    """`configs/train/fold_graph.json` with only ``--task``: the frame from the video, the iterations from
    the learner's cost, fresh worlds, the fitted model checked."""
    from pathlib import Path

    import draccus

    from lerobot_policy_stg_pilqr.train import trainer_config
    from lerobot_policy_stg_pilqr.train_config import FoldTrainConfig

    path = Path(__file__).parents[2] / "configs" / "train" / "fold_graph.json"
    cfg = draccus.parse(FoldTrainConfig, config_path=str(path), args=[f"--task={task}"])
    assert (cfg.task, cfg.action_frame, cfg.keep, cfg.patience, cfg.world_pool) == (
        task,
        "auto",
        "lowest_cost",
        3,
        0,
    )
    trainer = trainer_config(cfg)
    assert (trainer.keep, trainer.patience, trainer.pilqr.model_trust) == ("lowest_cost", 3, 1.0)
