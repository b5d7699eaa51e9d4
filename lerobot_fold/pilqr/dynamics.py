"""Per-step linear-Gaussian dynamics x_{t+1} ~ N(F_t [x_t; u_t] + f_t, Σdyn_t), fitted with a GMM prior.

The fitted π(s_{t+1} | s_t, a_t) of the paper's Eq. (9); the GMM prior is PILQR's (Chebotar et al., arXiv
1703.03078), as in their reference implementation (cbfinn/gps, ``dynamics_prior_gmm.py``).
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import GaussianMixture

from lerobot_fold.pilqr.tvlg import check_finite, symmetrize
from lerobot_fold.utils.validation import (
    require_array,
    require_integer,
    require_non_negative,
    require_positive,
)

log = logging.getLogger(__name__)


@dataclass
class LinearGaussianDynamics:
    """Args: F [T, dX, dX+dU], f [T, dX], cov [T, dX, dX], x0_mean [dX], x0_cov [dX, dX].

    Step T-1 maps to a state after the horizon; it is carried for shape but never affects costs.
    """

    F: np.ndarray
    f: np.ndarray
    cov: np.ndarray
    x0_mean: np.ndarray
    x0_cov: np.ndarray

    def __post_init__(self):
        self.F, self.f, self.cov, self.x0_mean, self.x0_cov = (
            np.asarray(a, dtype=np.float64) for a in (self.F, self.f, self.cov, self.x0_mean, self.x0_cov)
        )
        if self.F.ndim != 3 or 0 in self.F.shape:
            raise ValueError(
                "LinearGaussianDynamics.F must be [T, dX, dX+dU] with T, dX, dU >= 1, got shape "
                f"{self.F.shape}"
            )
        T, dX, n = self.F.shape
        if (
            self.f.shape != (T, dX)
            or self.cov.shape != (T, dX, dX)
            or self.x0_mean.shape != (dX,)
            or self.x0_cov.shape != (dX, dX)
            or n <= dX
        ):
            raise ValueError(
                f"LinearGaussianDynamics shapes disagree: F {self.F.shape}, f {self.f.shape}, "
                f"cov {self.cov.shape}, x0_mean {self.x0_mean.shape}, x0_cov {self.x0_cov.shape}"
            )
        check_finite("LinearGaussianDynamics", self.F, self.f, self.cov, self.x0_mean, self.x0_cov)
        for name, c in (("cov", self.cov), ("x0_cov", self.x0_cov[None])):
            sym = np.allclose(c, np.swapaxes(c, -1, -2), atol=1e-9 * (1 + np.abs(c).max()))
            if not sym or np.linalg.eigvalsh(c).min() < -1e-9 * (1 + np.abs(c).max()):
                raise ValueError(
                    f"LinearGaussianDynamics.{name} must be symmetric positive semi-definite "
                    "(a covariance); it is not"
                )

    @property
    def T(self) -> int:
        return self.F.shape[0]

    @property
    def dX(self) -> int:
        return self.F.shape[1]

    @property
    def dU(self) -> int:
        return self.F.shape[2] - self.F.shape[1]

    @classmethod
    def linear(
        cls,
        A: np.ndarray,
        B: np.ndarray,
        T: int,
        x0_mean: np.ndarray,
        x0_cov: np.ndarray | None = None,
        noise_cov: np.ndarray | None = None,
    ) -> "LinearGaussianDynamics":
        """Time-invariant x' = A x + B u (+ noise), repeated over T steps."""
        A = require_array("LinearGaussianDynamics.linear A", A, "[dX, dX]")
        B = require_array("LinearGaussianDynamics.linear B", B, "[dX, dU]")
        dX = A.shape[0]
        if A.shape != (dX, dX) or B.shape[0] != dX:
            raise ValueError(
                f"LinearGaussianDynamics.linear needs a square A [dX, dX] and B [dX, dU] of as many rows, "
                f"got A {A.shape} and B {B.shape}"
            )
        require_integer("LinearGaussianDynamics.linear", 1, T=T)
        if noise_cov is not None and np.shape(noise_cov) != (dX, dX):
            raise ValueError(
                f"LinearGaussianDynamics.linear noise_cov has shape {np.shape(noise_cov)}, needs ({dX}, {dX})"
            )
        F = np.tile(np.concatenate([A, B], axis=1), (T, 1, 1))
        cov = np.zeros((T, dX, dX)) if noise_cov is None else np.tile(noise_cov, (T, 1, 1))
        return cls(F, np.zeros((T, dX)), cov, x0_mean, np.zeros((dX, dX)) if x0_cov is None else x0_cov)


@dataclass
class NormalWishartPrior:
    """A prior on one step's joint Gaussian over [x_t, u_t, x_{t+1}]: mean mu0, scatter Phi, strengths
    m, n0."""

    mu0: np.ndarray
    Phi: np.ndarray
    m: float = 1.0
    n0: float = 1.0


class GMMDynamicsPrior:
    """GMM over all (x_t, u_t, x_{t+1}) points seen so far (scikit-learn, warm-started across refits).

    Args:
        max_clusters: upper bound on components (gps: 20).
        min_samples_per_cluster: K = max(2, min(max_clusters, ⌊points / min_samples_per_cluster⌋)).
        max_rollouts: how many of the latest rollouts the prior keeps.
        strength: m = n0 of the returned prior.
        seed: seed of the GMM's initialisation.
    """

    def __init__(
        self,
        max_clusters: int = 20,
        min_samples_per_cluster: int = 40,
        max_rollouts: int = 40,
        strength: float = 1.0,
        seed: int = 0,
    ):
        owner = "GMMDynamicsPrior"
        require_integer(owner, 2, max_clusters=max_clusters)
        require_integer(owner, 1, min_samples_per_cluster=min_samples_per_cluster, max_rollouts=max_rollouts)
        require_integer(owner, 0, seed=seed)
        require_positive(owner, strength=strength)
        self.max_clusters, self.min_samples_per_cluster = max_clusters, min_samples_per_cluster
        self.max_rollouts, self.strength, self.seed = max_rollouts, strength, seed
        self.X: np.ndarray | None = None
        self.U: np.ndarray | None = None
        self.gmm: GaussianMixture | None = None

    def update(self, X: np.ndarray, U: np.ndarray) -> None:
        """Add rollouts X [N, T, dX], U [N, T, dU] and refit the mixture."""
        X, U = _rollouts("GMMDynamicsPrior.update", X, U)
        if self.X is not None and (X.shape[1:] != self.X.shape[1:] or U.shape[1:] != self.U.shape[1:]):
            raise ValueError(
                f"GMMDynamicsPrior.update: rollouts X {X.shape}, U {U.shape} do not match the earlier ones "
                f"[N, {self.X.shape[1]}, {self.X.shape[2]}] and [N, {self.U.shape[1]}, {self.U.shape[2]}]"
            )
        self.X = X if self.X is None else np.concatenate([self.X, X])[-self.max_rollouts :]
        self.U = U if self.U is None else np.concatenate([self.U, U])[-self.max_rollouts :]
        pts = _transitions(self.X, self.U)
        K = int(max(2, min(self.max_clusters, len(pts) // self.min_samples_per_cluster)))
        if self.gmm is None or self.gmm.n_components != K:
            self.gmm = GaussianMixture(
                K,
                covariance_type="full",
                reg_covar=1e-6,
                warm_start=True,
                max_iter=100,
                random_state=self.seed,
            )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            self.gmm.fit(pts)

    def eval(self, points: np.ndarray) -> NormalWishartPrior:
        """The prior for one step's points [N, dX+dU+dX]: responsibility-weighted clusters."""
        if self.gmm is None:
            raise RuntimeError("GMMDynamicsPrior.eval before update(): fit it on samples first")
        width = self.gmm.means_.shape[1]
        if np.ndim(points) != 2 or np.shape(points)[1] != width or len(points) == 0:
            raise ValueError(
                f"GMMDynamicsPrior.eval needs points [N >= 1, dX+dU+dX = {width}], got shape "
                f"{np.shape(points)}"
            )
        w = self.gmm.predict_proba(points).mean(axis=0)
        mu0 = w @ self.gmm.means_
        diff = self.gmm.means_ - mu0
        Phi = np.einsum("k,kij->ij", w, self.gmm.covariances_) + np.einsum("k,ki,kj->ij", w, diff, diff)
        return NormalWishartPrior(mu0, Phi, self.strength, self.strength)


def _rollouts(owner: str, X, U) -> tuple[np.ndarray, np.ndarray]:
    """X [N, T, dX] and U [N, T, dU] as float64, finite, of equal N and T >= 2; ``ValueError`` naming
    ``owner`` otherwise."""
    X = np.asarray(X, dtype=np.float64)
    U = np.asarray(U, dtype=np.float64)
    if X.ndim != 3 or U.ndim != 3 or X.shape[:2] != U.shape[:2] or 0 in X.shape or 0 in U.shape:
        raise ValueError(
            f"{owner} needs non-empty X [N, T, dX] and U [N, T, dU] of equal N and T, got {X.shape}, "
            f"{U.shape}"
        )
    check_finite(f"rollouts given to {owner}", X, U)
    if X.shape[1] < 2:
        raise ValueError(
            f"{owner} needs rollouts of T >= 2 steps (a transition x_t -> x_t+1), got T={X.shape[1]}"
        )
    return X, U


def _transitions(X: np.ndarray, U: np.ndarray) -> np.ndarray:
    """All (x_t, u_t, x_{t+1}) points [N (T-1), dX+dU+dX]."""
    dX, dU = X.shape[-1], U.shape[-1]
    return np.concatenate([X[:, :-1], U[:, :-1], X[:, 1:]], axis=-1).reshape(-1, 2 * dX + dU)


def fit_dynamics(
    X: np.ndarray,
    U: np.ndarray,
    prior: GMMDynamicsPrior | None = None,
    regularization: float = 1e-6,
    relative_regularization: float = 0.0,
) -> LinearGaussianDynamics:
    """Per-step linear-Gaussian fit to rollouts X [N, T, dX], U [N, T, dU].

    Without a prior each step needs N > dX + dU samples for a well-posed fit; the GMM prior (one
    pseudo-observation of the clusters that explain the step's points) makes small N solvable. The
    ridge on [x; u]'s covariance is ``regularization`` plus ``relative_regularization`` times each
    entry's own variance (scale-free: it shrinks every direction alike, in metres or in radians).
    """
    X, U = _rollouts("fit_dynamics", X, U)
    N, T, dX = X.shape
    dU = U.shape[2]
    if N < 2:
        raise ValueError(f"fit_dynamics needs at least 2 rollouts, got {N}")
    if prior is not None and not isinstance(prior, GMMDynamicsPrior):
        raise ValueError(f"fit_dynamics prior must be a GMMDynamicsPrior or None, got {type(prior).__name__}")
    require_non_negative(
        "fit_dynamics", regularization=regularization, relative_regularization=relative_regularization
    )
    if prior is None and dX + dU >= N:
        log.warning(
            "fit_dynamics without prior: %d rollouts <= dX + dU = %d, the fit is regularised only", N, dX + dU
        )
    ixu, ix1 = slice(0, dX + dU), slice(dX + dU, 2 * dX + dU)
    F = np.zeros((T, dX, dX + dU))
    f = np.zeros((T, dX))
    cov = np.zeros((T, dX, dX))
    for t in range(T - 1):
        pts = np.concatenate([X[:, t], U[:, t], X[:, t + 1]], axis=1)
        mean = pts.mean(axis=0)
        diff = pts - mean
        S = diff.T @ diff / N
        if prior is not None:
            p = prior.eval(pts)
            d0 = mean - p.mu0
            S = (N * S + p.Phi + (N * p.m / (N + p.m)) * np.outer(d0, d0)) / (N + p.n0)
        S = symmetrize(S)
        S[ixu, ixu] += np.diag(regularization + relative_regularization * np.diag(S[ixu, ixu]))
        Ft = np.linalg.solve(S[ixu, ixu], S[ixu, ix1]).T
        F[t] = Ft
        f[t] = mean[ix1] - Ft @ mean[ixu]
        cov[t] = symmetrize(S[ix1, ix1] - Ft @ S[ixu, ixu] @ Ft.T)
    F[T - 1], f[T - 1], cov[T - 1] = F[T - 2], f[T - 2], cov[T - 2]
    x0_mean = X[:, 0].mean(axis=0)
    x0_cov = symmetrize(np.cov(X[:, 0].T, bias=True).reshape(dX, dX)) + regularization * np.eye(dX)
    return LinearGaussianDynamics(F, f, cov, x0_mean, x0_cov)
