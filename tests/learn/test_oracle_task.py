"""The oracle cost on the video protocol (`lerobot_fold.learn.oracle_task`): its quadratic, the simulator's
state it costs, the demonstration's world it compares with, and the reward its rollout transform writes."""

import numpy as np
import pytest

from lerobot_fold.geometry.layout import GRAPH_STATE, GRAPH_STATE_DIM
from lerobot_fold.geometry.transforms import Pose
from lerobot_fold.learn import imitation
from lerobot_fold.learn.demo_graph import DemoGraph
from lerobot_fold.learn.fold_task import ExpertReference, OracleCostWeights, oracle_cost_model
from lerobot_fold.learn.imitation import fold_imitation
from lerobot_fold.learn.oracle_task import (
    OracleVideoCost,
    oracle_reference,
    require_same_world,
    simulator_state,
)
from lerobot_fold.stg.state import FOLD_STATE_DIM, state_slices

W = OracleCostWeights(relation=100.0, anchor=50.0, rotation=10.0, action=1.0)


def _reference(T: int = 3) -> ExpertReference:
    plate = np.tile([0.1, 0.2, 0.3], (T, 1))
    anchors = np.tile([0.0, 0.25, 0.0, 0.0, -0.25, 0.0], (T, 1))
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (T, 1))
    return ExpertReference(plate, quat, anchors, np.zeros((T, 7)))


def _state_at(ref: ExpertReference, t: int) -> np.ndarray:
    sl, x = state_slices(), np.zeros(FOLD_STATE_DIM)
    x[sl["plate_position"]], x[sl["anchor_points"]], x[sl["plate_orientation"]] = (
        ref.plate[t],
        ref.anchors[t],
        ref.quat[t],
    )
    return x


def test_the_plate_mask_drops_the_plate_terms_and_keeps_the_anchors_and_the_action():
    ref = _reference()
    cost = oracle_cost_model(ref, W, plate_mask=np.array([False, True, True]))
    sl, d, u = state_slices(), 0.03, np.full(7, 0.01)
    for t in range(3):
        x = _state_at(ref, t)
        assert cost.step_cost(t, x, np.zeros(7)) == pytest.approx(0.0, abs=1e-12)  # at the reference: nothing
        x[sl["plate_position"]] += [d, 0.0, 0.0]
        # the plate d off: both plate-anchor relations are d off, ½ w_rel (d² + d²), where the mask keeps them
        assert cost.step_cost(t, x, np.zeros(7)) == pytest.approx(W.relation * d**2 if t else 0.0, rel=1e-9)
        x = _state_at(ref, t)
        x[sl["anchor_points"]][:3] += [0.0, 0.0, d]  # the first anchor raised: its relation and its position
        anchored = 0.5 * W.anchor * d**2 + (0.5 * W.relation * d**2 if t else 0.0)
        assert cost.step_cost(t, x, u) == pytest.approx(anchored + 0.5 * W.action * u @ u, rel=1e-9)
    unmasked = oracle_cost_model(ref, W)
    assert np.allclose(unmasked.C, oracle_cost_model(ref, W, plate_mask=np.ones(3, bool)).C)
    with pytest.raises(ValueError, match="plate_mask"):
        oracle_cost_model(ref, W, plate_mask=np.ones(4, bool))


def test_the_simulator_state_takes_the_hemisphere_of_the_perceived_state():
    graph = np.zeros(GRAPH_STATE_DIM)
    graph[GRAPH_STATE["plate_position"]] = [0.0, 0.0, 0.4]
    graph[GRAPH_STATE["plate_quat"]] = [0.05, 0.0, 0.0, 0.99875]  # a half turn: w >= 0 as the env gives it
    graph[GRAPH_STATE["anchors"]] = [0.3, 0.0, 0.0, 0.0, 0.0, 0.0]
    sl = state_slices()
    x = simulator_state(np.arange(13, dtype=float), graph, quat_reference=(0.0, 0.0, 0.0, -1.0))
    assert np.allclose(
        x[sl["plate_orientation"]], [-0.05, 0.0, 0.0, -0.99875]
    )  # flipped into the reference's
    assert np.allclose(x[sl["anchor_distances"]], [0.5, 0.4])  # sqrt(0.3² + 0.4²), 0.4
    assert np.allclose(
        simulator_state(np.zeros(13), graph, (1.0, 0, 0, 0))[sl["plate_orientation"]],
        graph[GRAPH_STATE["plate_quat"]],
    )
    with pytest.raises(ValueError, match="environment_state"):
        simulator_state(np.zeros(13), graph[:7], (1.0, 0, 0, 0))


def test_a_replay_of_another_world_is_refused():
    recorded = np.random.default_rng(0).normal(size=(20, 13))
    require_same_world(recorded + 1e-6, recorded, seed=0)  # float32 storage: the same world
    with pytest.raises(ValueError, match="--demo_seed"):
        require_same_world(recorded[:18], recorded, seed=1)
    with pytest.raises(ValueError, match="up to 0.01"):
        require_same_world(recorded + 0.01, recorded, seed=1)


def _imitation(synthetic_graph, monkeypatch):
    """`fold_imitation` of a synthetic video (9 frames, the marker seen on frames 3-6, then lost), the robot
    starting above the board (no camera: its start is given)."""
    start = Pose(np.array([0.0, 0.0, 0.5]), np.array([1.0, 0.0, 0.0, 0.0]))
    monkeypatch.setattr(
        imitation, "robot_start", lambda *a: (Pose(np.zeros(3), np.array([1.0, 0, 0, 0])), start)
    )
    demo = DemoGraph.from_graph(synthetic_graph([3, 2, 1, 0, 1, 0, 0, 1, 2]), "left_fold")
    return demo, fold_imitation(demo, np.full(7, 0.003), init="video")


def test_the_reference_is_the_video_frames_world_and_the_lead_outs_return(synthetic_graph, monkeypatch):
    demo, setup = _imitation(synthetic_graph, monkeypatch)
    last = 6  # the last sighting
    assert setup.lead_out.sum() == setup.horizon - len(demo) + (len(demo) - 1 - last)  # the steps after it
    assert not setup.lead_out[: last + 1].any() and setup.lead_out[last + 1 :].all()
    truth = np.random.default_rng(1).normal(size=(len(demo), GRAPH_STATE_DIM))
    ref, mask = oracle_reference(setup, truth)
    frames, back = setup.video_frame, setup.lead_out
    assert np.allclose(ref.plate[~back], truth[frames[~back]][:, GRAPH_STATE["plate_position"]])
    assert np.allclose(ref.plate[back], setup.demo.ee[back])  # the return to the start, not the video's
    assert np.allclose(ref.anchors, truth[frames][:, GRAPH_STATE["anchors"]])  # the world's panel, every step
    assert np.array_equal(mask, setup.demo.measured) and not mask[:3].any()  # no plate cost in the lead-in
    q = ref.quat[~back]
    assert np.all(q @ np.asarray(setup.quat_reference) >= 0)  # in the perceived state's hemisphere
    with pytest.raises(ValueError, match="video frame"):
        oracle_reference(setup, truth[:5])


def test_the_rollout_reward_is_the_oracle_cost_of_the_simulators_state_before_the_action():
    import torch
    from tensordict import TensorDict

    ref = _reference(4)
    from lerobot_fold.learn.robot_graph import StepCostReward

    loss = OracleVideoCost(oracle_cost_model(ref, W), "left_fold")
    transform = StepCostReward(loss)
    graph = np.concatenate([ref.plate[2] + [0.02, 0.0, 0.0], ref.quat[2], ref.anchors[2]])
    u = np.full(7, 0.01)
    before = TensorDict(
        {
            "agent_pos": torch.zeros(13, dtype=torch.float64),
            "environment_state": torch.tensor(graph),
            "frame_index": torch.tensor([2]),
            "action": torch.tensor(u),
        },
        batch_size=[],
    )
    after = transform._step(before, TensorDict({"reward": torch.zeros(1)}, batch_size=[]))
    want = W.relation * 0.02**2 + 0.5 * W.action * u @ u
    assert float(after["reward"]) == pytest.approx(-want, rel=1e-6) and loss.horizon == 4


@pytest.mark.slow
def test_the_demonstrators_world_replays_frame_for_frame_and_another_seed_is_refused(tmp_path):
    from lerobot_fold.learn.oracle_task import recorded_demonstration_truth
    from lerobot_fold.recording import RecordingSpec, record_expert_dataset

    root = tmp_path / "demo"
    record_expert_dataset(
        RecordingSpec(
            repo_id="local/demo",
            root=root,
            task="left_fold",
            embodiment="human",
            episodes=1,
            seed0=4,
            image_width=64,
            image_height=48,
            depth=False,
        )
    )
    truth = recorded_demonstration_truth("local/demo", root, 0, "left_fold", seed=4)
    plate = truth[:, GRAPH_STATE["plate_position"]]
    assert truth.shape[1] == GRAPH_STATE_DIM and len(truth) > 40
    assert plate[:, 2].max() - plate[:, 2].min() > 0.1  # the tool comes down to the board and goes
    with pytest.raises(ValueError, match="--demo_seed"):
        recorded_demonstration_truth("local/demo", root, 0, "left_fold", seed=5)
