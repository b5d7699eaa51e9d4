"""Every task x garment x embodiment of `lerobot_fold/Fold-v0`, in the style of dm_control's domain tests.

For each: the observations lie in the declared spaces, the action space is the 7-D delta pose, the
same seed gives the same observations (two envs, same actions), and no array is shared between two
observations (a policy that keeps one must not see it change).
"""

import itertools

import gymnasium as gym
import numpy as np
import pytest

import lerobot_fold  # noqa: F401  (registers the gym id)
from lerobot_fold.geometry.action import ACTION_DIM
from lerobot_fold.geometry.layout import AGENT_POS_DIM
from lerobot_fold.geometry.tasks import GARMENTS, TASKS
from lerobot_fold.sim.world import EMBODIMENTS

# mid_fold starts from the side folds' result: simulating it takes ~15-25 s a world (then cached).
CASES = [
    pytest.param(t, g, e, marks=pytest.mark.slow) if t == "mid_fold" else (t, g, e)
    for t, g, e in itertools.product(TASKS, GARMENTS, EMBODIMENTS)
]
SEED = 7


def _arrays(obs: dict):
    for key, value in obs.items():
        if isinstance(value, dict):
            for cam, array in value.items():
                yield f"{key}.{cam}", array
        else:
            yield key, value


def _rollout(task: str, garment: str, embodiment: str, actions: np.ndarray) -> tuple[gym.Env, list[dict]]:
    env = gym.make(
        "lerobot_fold/Fold-v0", task=task, garment=garment, embodiment=embodiment, oracle_state=True
    )
    obs, _ = env.reset(seed=SEED)
    observations = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        observations.append(obs)
    return env, observations


@pytest.mark.parametrize("task, garment, embodiment", CASES)
def test_domain(task, garment, embodiment):
    rng = np.random.default_rng(0)
    actions = np.zeros((3, ACTION_DIM), np.float32)
    actions[:, :3] = rng.uniform(-0.01, 0.01, (3, 3))
    env_a, obs_a = _rollout(task, garment, embodiment, actions)
    env_b, obs_b = _rollout(task, garment, embodiment, actions)
    try:
        assert env_a.action_space.shape == (ACTION_DIM,) and env_a.action_space.dtype == np.float32
        assert env_a.observation_space["agent_pos"].shape == (AGENT_POS_DIM,)
        for obs in obs_a:
            assert env_a.observation_space.contains(obs), {k: (v.shape, v.dtype) for k, v in _arrays(obs)}
        # same seed, same actions: the same observations, to the bit
        for step, (a, b) in enumerate(zip(obs_a, obs_b, strict=True)):
            for (key, x), (_, y) in zip(_arrays(a), _arrays(b), strict=True):
                assert np.array_equal(x, y), f"step {step}: {key} differs between two envs with seed {SEED}"
        # no array shared between two observations (of one env or of two)
        arrays = [(step, key, x) for step, obs in enumerate(obs_a) for key, x in _arrays(obs)]
        arrays += [(f"b{step}", key, x) for step, obs in enumerate(obs_b) for key, x in _arrays(obs)]
        for (s1, k1, x1), (s2, k2, x2) in itertools.combinations(arrays, 2):
            assert not np.shares_memory(x1, x2), f"{k1} at step {s1} shares memory with {k2} at step {s2}"
        # the observations move: the commanded deltas changed the plate's position
        assert not np.array_equal(obs_a[0]["agent_pos"], obs_a[-1]["agent_pos"])
    finally:
        env_a.close()
        env_b.close()
