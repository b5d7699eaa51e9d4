"""How well PILQR's fitted dynamics describe a finished training run, iteration by iteration.

For each iteration i of a `lerobot-fold-train` run (its rollouts dataset and checkpoints), the
dynamics are fitted as the trainer fits them (the GMM prior updated with every iteration up to i,
then `fit_dynamics` on iteration i's rollouts), once per ``--fits`` entry; two figures per iteration:

- ``cov``: the largest trace of the state covariance along the model's forward pass of the controller
  that sampled iteration i, against the largest of the sampled states' own (about 1: the model spreads
  the states as the rollouts did; far above: the forward pass diverges, as `expected_cost` then does);
- ``next``: the one-step prediction error on iteration i + 1's rollouts (another controller, other
  worlds), Σ|x̂_{t+1} − x_{t+1}|² / Σ|x_{t+1} − x_t|²: below 1 the model predicts the next step better
  than "no motion"; the reference is that trivial predictor, in the same run.

    .venv/bin/python benchmarks/dynamics_fit.py outputs/train/fold_graph \\
        --fits absolute=1e-6 absolute=1e-3 relative=0.1
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from lerobot_fold.pilqr.algorithm import PILQRConfig
from lerobot_fold.pilqr.dynamics import fit_dynamics
from lerobot_fold.pilqr.lqr_flm import forward_pass
from lerobot_fold.pilqr.resume import read_tvlg


def rollouts(run: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """States [R, T, dX], actions [R, T, dU] and iteration [R] of every rollout of the run's dataset."""
    files = sorted((run / "rollouts" / "data").rglob("*.parquet"))
    if not files:
        raise SystemExit(f"{run} has no rollouts dataset (train with --rollouts.enabled=true)")
    frames = pd.concat([pd.read_parquet(f) for f in files])
    episodes = frames.groupby("episode_index")
    X = np.stack([np.stack(g["observation.tvlg_state"].to_numpy()) for _, g in episodes])
    U = np.stack([np.stack(g["action"].to_numpy()) for _, g in episodes])
    iteration = np.array([int(np.ravel(g["pilqr.iteration"].iloc[0])[0]) for _, g in episodes])
    return X, U, iteration


def sampled_controller(run: Path, iteration: int):
    """The controller that sampled ``iteration``: the checkpoint after that many updates."""
    return read_tvlg(run / "checkpoints" / f"iteration_{iteration:04d}" / "tvlg.safetensors")[0]


def figures(run: Path, absolute: float, relative: float) -> list[tuple[int, float, float]]:
    """(iteration, cov, next) for the run's iterations 1, 2, ... (0's controller is not checkpointed)."""
    X, U, iteration = rollouts(run)
    prior = PILQRConfig().dynamics_prior()  # the trainer's, seed 0
    out = []
    for i in range(int(iteration.max()) + 1):
        Xi, Ui = X[iteration == i], U[iteration == i]
        prior.update(Xi, Ui)  # every iteration's rollouts, as in training
        if i == 0 or not (run / "checkpoints" / f"iteration_{i:04d}").exists():
            continue
        dyn = fit_dynamics(Xi, Ui, prior, regularization=absolute, relative_regularization=relative)
        _, sigma = forward_pass(sampled_controller(run, i), dyn)
        dX = Xi.shape[2]
        model = np.trace(sigma[:, :dX, :dX], axis1=1, axis2=2).max()
        data = max(np.trace(np.atleast_2d(np.cov(Xi[:, t].T, bias=True))) for t in range(Xi.shape[1]))
        nxt = iteration == i + 1
        error = float("nan")
        if nxt.any():
            Xn, Un = X[nxt], U[nxt]
            xu = np.concatenate([Xn[:, :-1], Un[:, :-1]], axis=2)
            predicted = np.einsum("tij,ntj->nti", dyn.F[:-1], xu) + dyn.f[None, :-1]
            error = float(((predicted - Xn[:, 1:]) ** 2).sum() / ((Xn[:, 1:] - Xn[:, :-1]) ** 2).sum())
        out.append((i, float(model / data), error))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", type=Path, help="a lerobot-fold-train output_dir with its rollouts dataset")
    parser.add_argument(
        "--fits",
        nargs="+",
        default=["absolute=1e-6", "absolute=1e-3", "relative=0.1"],
        help="ridges: absolute=A (PILQR's, 1e-6) or relative=R (times each entry's variance)",
    )
    args = parser.parse_args()
    for fit in args.fits:
        kind, value = fit.split("=")
        absolute, relative = (float(value), 0.0) if kind == "absolute" else (1e-6, float(value))
        rows = figures(args.run, absolute, relative)
        print(f"{fit:>16}  " + "  ".join(f"{i}: cov {c:.2g} next {e:.2g}" for i, c, e in rows))


if __name__ == "__main__":
    main()
