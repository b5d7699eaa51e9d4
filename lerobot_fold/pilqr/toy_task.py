"""A cheap nonlinear task with contact and a discontinuous cost, for benchmarks and trainer tests.

``PointContactEnv``: ``n_points`` 2-D point masses, each pushed by its own force u (N) over a floor
it cannot pass (y ≥ 0, inelastic contact: y and its velocity clamp to 0). Cost per step (a black
box to the learner), summed over the points: ½ w_pos ‖p − goal‖² + ½ w_u ‖u‖² − bonus·[‖p − goal‖ <
radius]. The goals lie on the floor, so the quadratic surrogate (no floor, no bonus) misleads a
purely model-based learner near contact. State x = [positions (2n), velocities (2n)], action (2n).
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lerobot_fold.pilqr.cost import QuadraticCost
from lerobot_fold.pilqr.sampling import TrainingTask
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.utils.validation import (
    require_at_least,
    require_finite,
    require_non_negative,
    require_positive,
    require_vector,
)

# Each point's force is clipped to this (N), in the env and in its cost alike.
MAX_FORCE = 10.0


@dataclass(frozen=True)
class PointContactParams:
    dt: float = 0.05
    drag: float = 1.0
    start: tuple[float, float] = (0.0, 0.5)
    start_noise: float = 0.02
    goal: tuple[float, float] = (1.0, 0.0)
    w_pos: float = 1.0
    w_u: float = 0.02
    bonus: float = 1.0
    radius: float = 0.05
    horizon: int = 40
    n_points: int = 1
    goal_spacing: float = 0.3  # point i's start and goal are shifted by i * goal_spacing along x

    def __post_init__(self):
        owner = "PointContactParams"
        require_positive(owner, dt=self.dt)
        require_non_negative(
            owner,
            drag=self.drag,
            start_noise=self.start_noise,
            w_pos=self.w_pos,
            w_u=self.w_u,
            bonus=self.bonus,
            radius=self.radius,
        )
        require_vector(owner, "start", self.start, 2)
        require_vector(owner, "goal", self.goal, 2)
        require_at_least(owner, 1, horizon=self.horizon, n_points=self.n_points)
        require_finite(owner, goal_spacing=self.goal_spacing)


class PointContactEnv(gym.Env):
    """Observation: {"position": (2n,), "velocity": (2n,)} float32; action: forces (2n,) in [-10, 10]."""

    def __init__(self, params: PointContactParams | None = None):
        self.params = params or PointContactParams()
        n = 2 * self.params.n_points
        self.observation_space = spaces.Dict(
            {
                "position": spaces.Box(-np.inf, np.inf, (n,), np.float32),
                "velocity": spaces.Box(-np.inf, np.inf, (n,), np.float32),
            }
        )
        self.action_space = spaces.Box(-MAX_FORCE, MAX_FORCE, (n,), np.float32)
        self.p = np.zeros(n)
        self.v = np.zeros(n)

    def _obs(self):
        return {"position": self.p.astype(np.float32), "velocity": self.v.astype(np.float32)}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        P = self.params
        self.p = _layout(P.start, P) + self.np_random.normal(0.0, P.start_noise, 2 * P.n_points)
        self.v = np.zeros(2 * P.n_points)
        return self._obs(), {}

    def step(self, action):
        P = self.params
        u = np.clip(np.asarray(action, dtype=np.float64), -MAX_FORCE, MAX_FORCE)
        cost = point_cost(self.p, u, P)
        self.v = self.v + P.dt * (u - P.drag * self.v)
        self.p = self.p + P.dt * self.v
        below = self.p[1::2] < 0.0  # the floor: inelastic contact
        self.p[1::2] = np.where(below, 0.0, self.p[1::2])
        self.v[1::2] = np.where(below, np.maximum(self.v[1::2], 0.0), self.v[1::2])
        return self._obs(), -cost, False, False, {"cost": cost}


def _layout(point: tuple[float, float], params: PointContactParams) -> np.ndarray:
    """``point`` repeated for each of the n points, shifted by i * goal_spacing along x, (2n,)."""
    i = np.arange(params.n_points)
    return np.stack([point[0] + i * params.goal_spacing, np.full(params.n_points, point[1])], axis=1).ravel()


def point_cost(p: np.ndarray, u: np.ndarray, params: PointContactParams) -> float:
    """The per-step cost of the points' positions p (2n,) and forces u (2n,) (the env's −reward)."""
    d = np.linalg.norm((p - _layout(params.goal, params)).reshape(-1, 2), axis=1)
    return float(
        np.sum(0.5 * params.w_pos * d**2 - params.bonus * (d < params.radius)) + 0.5 * params.w_u * u @ u
    )


def surrogate_cost(params: PointContactParams) -> QuadraticCost:
    """The quadratic part of the cost over y = [p, v, u] (no contact, no bonus): the analytic cost model."""
    T, n = params.horizon, 2 * params.n_points
    x_ref = np.tile(np.concatenate([_layout(params.goal, params), np.zeros(n)]), (T, 1))
    return QuadraticCost.tracking(
        x_ref, wx=np.concatenate([np.full(n, params.w_pos), np.zeros(n)]), wu=np.full(n, params.w_u)
    )


@dataclass(frozen=True)
class PointContactCost:
    """The task's `StepCost`: the env's own cost of the positions and forces, modelled for the LQR step
    by its quadratic surrogate (`surrogate_cost`)."""

    params: PointContactParams
    observation_keys: tuple[str, ...] = ("position",)

    @property
    def horizon(self) -> int:
        return self.params.horizon

    def step_cost(self, t: int, observation, u: np.ndarray) -> float:
        return point_cost(
            np.asarray(observation["position"], np.float64),
            np.clip(np.asarray(u, np.float64), -MAX_FORCE, MAX_FORCE),
            self.params,
        )

    def model(self, X: np.ndarray, U: np.ndarray, costs: np.ndarray) -> QuadraticCost:
        return surrogate_cost(self.params)


def point_contact_task(params: PointContactParams, make_env=None, **names) -> TrainingTask:
    """The toy task as a `TrainingTask`: its env (or ``make_env``'s), its cost, and an initial controller
    of zero gains with unit noise; ``names``: the `TrainingTask`'s ``state_names`` / ``action_names``."""
    n = 2 * params.n_points
    return TrainingTask(
        "point_contact",
        make_env or (lambda: PointContactEnv(params)),
        ("position", "velocity"),
        params.horizon,
        PointContactCost(params),
        lambda: TVLG.initial(params.horizon, 2 * n, n, std=1.0),
        **names,
    )
