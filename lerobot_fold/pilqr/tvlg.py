"""Time-varying linear-Gaussian (TVLG) controllers: p(u_t | x_t) = N(K_t x_t + k_t, Σ_t).

The paper's Eq. (10) (Sec. III-C), the policy class of PILQR (Chebotar et al., arXiv 1703.03078).
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Integral

import numpy as np


def check_finite(
    name: str, *arrays: np.ndarray, hint: str = "refit from finite samples (drop crashed rollouts)"
) -> None:
    """``ValueError`` naming ``name`` if any array holds NaN or inf; ``hint`` says what to do."""
    for a in arrays:
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} contains NaN or inf: {hint}")


def symmetrize(a: np.ndarray) -> np.ndarray:
    return 0.5 * (a + np.swapaxes(a, -1, -2))


@dataclass
class TVLG:
    """A TVLG controller over horizon T: π_t(a_t | s_t) = N(K_t s_t + k_t, Σ_t), Eq. (10) of the paper.

    Args:
        K: feedback gains [T, dU, dX].
        k: feedforward terms [T, dU].
        cov: action covariances Σ_t [T, dU, dU] (symmetric positive definite).
    Acting: u = K x + k + Cᵀ ε with Σ = CᵀC (``chol``) and ε ~ N(0, I); keep ε, PILQR replays it.
    """

    K: np.ndarray
    k: np.ndarray
    cov: np.ndarray

    def __post_init__(self):
        self.K, self.k, self.cov = (np.asarray(a, dtype=np.float64) for a in (self.K, self.k, self.cov))
        if self.K.ndim != 3:
            raise ValueError(f"K must be [T, dU, dX], got shape {self.K.shape}")
        T, dU, _ = self.K.shape
        if self.k.shape != (T, dU) or self.cov.shape != (T, dU, dU):
            raise ValueError(
                f"TVLG shapes disagree: K {self.K.shape} needs k ({T}, {dU}) and cov ({T}, {dU}, {dU}), "
                f"got k {self.k.shape}, cov {self.cov.shape}"
            )
        if T < 1 or dU < 1 or self.K.shape[2] < 1:
            raise ValueError(
                f"a TVLG needs a horizon T >= 1, an action size dU >= 1 and a state size dX >= 1, "
                f"got K {self.K.shape}"
            )
        check_finite("TVLG", self.K, self.k, self.cov)
        try:
            np.linalg.cholesky(self.cov)
        except np.linalg.LinAlgError:
            raise ValueError(
                "TVLG cov must be symmetric positive definite at every step; it is not "
                "(a negative or zero exploration variance)"
            ) from None

    @property
    def T(self) -> int:
        return self.K.shape[0]

    @property
    def dU(self) -> int:
        return self.K.shape[1]

    @property
    def dX(self) -> int:
        return self.K.shape[2]

    @property
    def chol(self) -> np.ndarray:
        """Upper Cholesky factors C_t [T, dU, dU] with Σ_t = C_tᵀ C_t."""
        return np.swapaxes(np.linalg.cholesky(self.cov), -1, -2)

    @property
    def inv_cov(self) -> np.ndarray:
        return symmetrize(np.linalg.inv(self.cov))

    def act(self, t: int, x: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
        """Action at step t for state(s) x [..., dX]; ``noise`` ε [..., dU] (None: the mean action)."""
        if not 0 <= t < self.T:
            raise ValueError(f"step t={t} is outside the controller's horizon 0..{self.T - 1}")
        x = np.asarray(x, dtype=np.float64)
        if x.shape[-1:] != (self.dX,):
            raise ValueError(f"state x has shape {x.shape}, the controller takes [..., {self.dX}]")
        if not np.all(np.isfinite(x)):
            raise ValueError(
                "state x contains NaN or inf: act on finite states (a crashed simulation gives NaN)"
            )
        u = x @ self.K[t].T + self.k[t]
        if noise is not None:
            noise = np.asarray(noise, dtype=np.float64)
            if noise.shape != x.shape[:-1] + (self.dU,):
                raise ValueError(
                    f"noise has shape {noise.shape}, the controller takes ε [..., {self.dU}] with the "
                    f"leading axes of x {x.shape}"
                )
            u = u + noise @ self.chol[t]
        return u

    def copy(self) -> "TVLG":
        return TVLG(self.K.copy(), self.k.copy(), self.cov.copy())

    @classmethod
    def initial(
        cls, T: int, dX: int, dU: int, std: float | np.ndarray, k: np.ndarray | None = None
    ) -> "TVLG":
        """K = 0, k = 0 (or a reference ``k`` [T, dU]), Σ = diag(std²) in action units."""
        if not all(isinstance(n, Integral) and not isinstance(n, bool) and n >= 1 for n in (T, dX, dU)):
            raise ValueError(
                "TVLG.initial needs a horizon T >= 1, a state size dX >= 1 and an action size dU >= 1 "
                f"(integers), got T={T!r}, dX={dX!r}, dU={dU!r}"
            )
        std = np.asarray(std, dtype=np.float64)
        if std.shape not in ((), (1,), (dU,)):
            raise ValueError(f"initial action std has shape {std.shape}: give one std or dU = {dU}")
        std = np.broadcast_to(std, (dU,))
        if not np.all(np.isfinite(std)):
            raise ValueError(f"initial action std contains NaN or inf: {std.tolist()}")
        if not np.all(std > 0):
            raise ValueError(f"initial action std must be > 0, got {std.tolist()}")
        kk = np.zeros((T, dU)) if k is None else np.asarray(k, dtype=np.float64)
        return cls(np.zeros((T, dU, dX)), kk, np.tile(np.diag(std**2), (T, 1, 1)))
