"""Per-step costs: the `StepCost` protocol every task's cost implements, and quadratic cost models over
y = [x; u], l_t(y) = cc_t + ½ yᵀ C_t y + yᵀ c_t.

The per-step loss l(s_t, a_t) of the paper's Eq. (8), and the quadratic model of it PILQR's LQR-FLM
step needs (Chebotar et al., arXiv 1703.03078).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from lerobot_fold.pilqr.tvlg import check_finite, symmetrize
from lerobot_fold.utils.validation import require_array, require_integer, require_non_negative


@dataclass
class QuadraticCost:
    """Per-step quadratic cost. Args: C [T, dX+dU, dX+dU], c [T, dX+dU], cc [T] (constant, default 0)."""

    C: np.ndarray
    c: np.ndarray
    cc: np.ndarray | None = field(default=None)

    def __post_init__(self):
        C = np.asarray(self.C, dtype=np.float64)
        if C.ndim != 3 or C.shape[1] != C.shape[2] or 0 in C.shape:
            raise ValueError(
                f"QuadraticCost.C must be [T, n, n] with T >= 1 and n = dX + dU >= 1, got shape {C.shape}"
            )
        self.C = symmetrize(C)
        self.c = np.asarray(self.c, dtype=np.float64)
        T, n, _ = self.C.shape
        self.cc = np.zeros(T) if self.cc is None else np.asarray(self.cc, dtype=np.float64)
        if self.c.shape != (T, n) or self.cc.shape != (T,):
            raise ValueError(
                f"QuadraticCost shapes disagree: C {self.C.shape} needs c ({T}, {n}) and cc ({T},), "
                f"got {self.c.shape} and {self.cc.shape}"
            )
        check_finite("QuadraticCost", self.C, self.c, self.cc)

    @property
    def T(self) -> int:
        return self.C.shape[0]

    def step_cost(self, t: int, x: np.ndarray, u: np.ndarray) -> float:
        """l_t of one state x [dX] and action u [dU]."""
        if not 0 <= t < self.T:
            raise ValueError(f"step t={t} is outside the cost's horizon 0..{self.T - 1}")
        x, u = np.asarray(x, dtype=np.float64), np.asarray(u, dtype=np.float64)
        return float(self.evaluate(x[None, None], u[None, None], steps=slice(t, t + 1))[0, 0])

    def evaluate(self, X: np.ndarray, U: np.ndarray, steps: slice = slice(None)) -> np.ndarray:
        """Per-step model costs [N, T] of states X [N, T, dX] and actions U [N, T, dU] (at ``steps``)."""
        X, U = np.asarray(X, dtype=np.float64), np.asarray(U, dtype=np.float64)
        C, c, cc = self.C[steps], self.c[steps], self.cc[steps]
        n = self.C.shape[1]
        if X.ndim != 3 or U.ndim != 3 or X.shape[:2] != U.shape[:2] or X.shape[1] not in (1, len(C)):
            raise ValueError(
                f"QuadraticCost.evaluate needs X [N, {len(C)}, dX] and U [N, {len(C)}, dU] (the steps "
                f"asked; 1 step: the same state and action at every step), got X {X.shape} and U {U.shape}"
            )
        if X.shape[2] + U.shape[2] != n:
            raise ValueError(
                f"QuadraticCost.evaluate: X {X.shape} and U {U.shape} give dX + dU = "
                f"{X.shape[2] + U.shape[2]}, the cost is over y = [x; u] of size {n}"
            )
        y = np.concatenate([X, U], axis=-1)
        return cc + 0.5 * np.einsum("nti,tij,ntj->nt", y, C, y) + np.einsum("nti,ti->nt", y, c)

    @classmethod
    def tracking(
        cls, x_ref: np.ndarray, wx: np.ndarray, wu: np.ndarray, u_ref: np.ndarray | None = None
    ) -> "QuadraticCost":
        """½(x − x_ref)ᵀ diag(wx)(x − x_ref) + ½(u − u_ref)ᵀ diag(wu)(u − u_ref), weights per step or
        shared."""
        x_ref = require_array("QuadraticCost.tracking x_ref", x_ref, "[T, dX]")
        T, dX = x_ref.shape
        if np.ndim(wu) < 1:
            raise ValueError(f"QuadraticCost.tracking wu={wu!r} must be [dU] (shared) or [T, dU] (per step)")
        dU = np.shape(wu)[-1]
        if u_ref is None:
            u_ref = np.zeros((T, dU))
        else:
            u_ref = require_array("QuadraticCost.tracking u_ref", u_ref, "[T, dU]")
            if u_ref.shape != (T, dU):
                raise ValueError(f"QuadraticCost.tracking u_ref has shape {u_ref.shape}, needs ({T}, {dU})")
        w = np.concatenate([_tracking_weights("wx", wx, T, dX), _tracking_weights("wu", wu, T, dU)], axis=1)
        y_ref = np.concatenate([x_ref, u_ref], axis=1)
        C = np.einsum("ti,ij->tij", w, np.eye(dX + dU))
        return cls(C, -w * y_ref, 0.5 * np.sum(w * y_ref**2, axis=1))


def _tracking_weights(name: str, value, T: int, size: int) -> np.ndarray:
    """Tracking weights broadcast to [T, size]; ``ValueError`` naming them unless finite and >= 0."""
    w = np.asarray(value, dtype=np.float64)
    try:
        w = np.broadcast_to(w, (T, size))
    except ValueError:
        raise ValueError(
            f"QuadraticCost.tracking {name} has shape {w.shape}: give [{size}] (shared) or [{T}, {size}] "
            "(per step)"
        ) from None
    if not (np.all(np.isfinite(w)) and np.all(w >= 0)):
        raise ValueError(f"QuadraticCost.tracking {name} must be finite and >= 0 (weights), got {value!r}")
    return w


def fit_quadratic_cost(
    X: np.ndarray,
    U: np.ndarray,
    costs: np.ndarray,
    pool: int = 2,
    ridge: float = 1e-6,
    min_curvature: float = 1e-6,
) -> QuadraticCost:
    """Structured regression of a black-box cost: diagonal C_t, c_t and cc_t by least squares.

    Samples of steps t-pool..t+pool are pooled (the cost changes slowly in t); ``ridge`` penalises the
    slopes and curvatures in standardised units (not the level); the diagonal of C is floored at
    ``min_curvature`` so that the action block stays positive definite.
    """
    crashed = ": drop crashed rollouts first"
    X = require_array("fit_quadratic_cost X", X, "[N, T, dX]", hint=crashed)
    costs = require_array("fit_quadratic_cost costs", costs, "[N, T]", hint=crashed)
    U = np.asarray(U, dtype=np.float64)  # dU may be 0: a cost of the states alone
    if U.ndim != 3 or U.shape[:2] != X.shape[:2] or costs.shape != X.shape[:2]:
        raise ValueError(
            f"fit_quadratic_cost needs X [N, T, dX], U [N, T, dU] and costs [N, T] of equal N and T, got "
            f"{X.shape}, {U.shape} and {costs.shape}"
        )
    if not np.all(np.isfinite(U)):
        raise ValueError(f"fit_quadratic_cost U contains NaN or inf{crashed}")
    require_integer("fit_quadratic_cost", 0, pool=pool)
    require_non_negative("fit_quadratic_cost", ridge=ridge, min_curvature=min_curvature)
    N, T, dX = X.shape
    y = np.concatenate([X, U], axis=-1)
    n = y.shape[-1]
    C = np.zeros((T, n, n))
    c = np.zeros((T, n))
    cc = np.zeros(T)
    for t in range(T):
        sl = slice(max(0, t - pool), min(T, t + pool + 1))
        ys = y[:, sl].reshape(-1, n)
        cs = costs[:, sl].reshape(-1)
        mean = ys.mean(axis=0)
        scale = ys.std(axis=0) + 1e-9
        z = (ys - mean) / scale
        A = np.concatenate([np.ones((len(z), 1)), z, 0.5 * z**2], axis=1)
        penalty = ridge * np.eye(A.shape[1])
        penalty[0, 0] = 0.0  # the level is not shrunk: a constant cost is fitted as one
        sol = np.linalg.solve(A.T @ A + penalty, A.T @ cs)
        a0, a1, a2 = sol[0], sol[1 : n + 1], np.maximum(sol[n + 1 :], min_curvature * scale**2)
        # Back to raw coordinates: l = a0 + a1·z + ½ a2·z², z = (y − mean)/scale.
        d = a2 / scale**2
        C[t] = np.diag(d)
        c[t] = a1 / scale - d * mean
        cc[t] = a0 - a1 @ (mean / scale) + 0.5 * np.sum(d * mean**2)
    return QuadraticCost(C, c, cc)


@runtime_checkable
class StepCost(Protocol):
    """A task's per-step loss l_t(x_t, u_t) and the quadratic model of it that the LQR step takes.

    ``observation_keys``: the entries of a rollout's observation (before the action) that `step_cost`
    reads; a rollout's reward at step t is −`step_cost` of them and of u_t, and the trainer fits the
    LQR step's model with `model`.
    """

    observation_keys: tuple[str, ...]

    @property
    def horizon(self) -> int:
        """T, the steps the cost is defined for."""

    def step_cost(self, t: int, observation: Mapping[str, np.ndarray], u: np.ndarray) -> float:
        """l_t of the observation entries ``observation_keys`` and the action u [dU]."""

    def model(self, X: np.ndarray, U: np.ndarray, costs: np.ndarray) -> QuadraticCost:
        """The quadratic model [T] for the LQR step from an iteration's states X [N, T, dX], actions
        U [N, T, dU] and sampled costs [N, T]."""


@dataclass
class StateQuadraticCost:
    """The `StepCost` that is a quadratic of the state itself: l_t is ``quadratic`` at x = the
    ``state_keys`` entries concatenated, and the LQR step's model is that quadratic."""

    quadratic: QuadraticCost
    state_keys: tuple[str, ...]

    def __post_init__(self):
        if not isinstance(self.quadratic, QuadraticCost):
            raise ValueError(
                f"StateQuadraticCost.quadratic must be a QuadraticCost, got {type(self.quadratic).__name__}"
            )
        self.state_keys = tuple(self.state_keys)
        if not self.state_keys:
            raise ValueError("StateQuadraticCost.state_keys must name at least one observation entry")

    @property
    def observation_keys(self) -> tuple[str, ...]:
        return self.state_keys

    @property
    def horizon(self) -> int:
        return self.quadratic.T

    def step_cost(self, t: int, observation: Mapping[str, np.ndarray], u: np.ndarray) -> float:
        try:
            x = np.concatenate([np.asarray(observation[k], np.float64).ravel() for k in self.state_keys])
        except KeyError as missing:
            raise ValueError(
                f"observation lacks {missing}: StateQuadraticCost reads {self.state_keys}"
            ) from None
        return self.quadratic.step_cost(t, x, np.asarray(u, np.float64))

    def model(self, X: np.ndarray, U: np.ndarray, costs: np.ndarray) -> QuadraticCost:
        return self.quadratic
