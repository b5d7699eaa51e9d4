"""Rollouts to a target cost: PILQR vs LQR-FLM only vs PI2 only vs TorchRL PPO, in one run.

Task: `lerobot_fold.pilqr.toy_task.PointContactEnv`, three 2-D point masses (state 12-D, action 6-D,
40 steps) each pushed onto a goal that lies on a floor (inelastic contact) with a discontinuous bonus
within 5 cm of the goal. The TVLG methods
get the quadratic surrogate (no floor, no bonus) as their cost model and the true black-box cost per
step; PPO (TorchRL ClipPPOLoss + GAE, tanh-Gaussian MLP actor) gets the same cost as negative reward.
After every update each method's mean action is scored on 10 noise-free rollouts (not counted).
Target: the best noise-free cost LQR-FLM reaches in its run (what the model alone gets to).

    .venv/bin/python benchmarks/pilqr_sample_efficiency.py [--points 3] [--iterations 15] \\
        [--ppo_rollouts 4000]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.collectors import Collector
from torchrl.envs import CatTensors, Compose, GymWrapper, SerialEnv, StepCounter, TransformedEnv
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from lerobot_fold.pilqr import PILQRConfig
from lerobot_fold.pilqr.toy_task import (
    PointContactEnv,
    PointContactParams,
    point_contact_task,
)
from lerobot_fold.pilqr.trainer import PILQRTrainer, TrainerConfig, TrainingTask

PARAMS = PointContactParams(n_points=3)
EVAL_SEED = 424242
EVAL_ROLLOUTS = 10


def task() -> TrainingTask:
    return point_contact_task(PARAMS)


def run_tvlg(mode: str, iterations: int, rollouts: int, seed: int, out: Path) -> list[tuple[int, float]]:
    cfg = TrainerConfig(
        iterations=iterations,
        rollouts_per_iteration=rollouts,
        num_envs=rollouts,
        seed=seed,
        output_dir=out / mode,
        logger="none",
        eval_rollouts=0,
        pilqr=PILQRConfig(mode=mode, damping=10.0, pi2_kl_step=1.0),
    )
    trainer = PILQRTrainer(task(), cfg)
    from lerobot_fold.pilqr.trainer import LocalRollouts

    eval_env = LocalRollouts(task(), EVAL_ROLLOUTS, parallel=False, videos=False)
    curve = [(0, trainer.evaluate(eval_env, EVAL_ROLLOUTS, EVAL_SEED))]
    for it in range(iterations):
        trainer.config.iterations = it + 1
        trainer.train(progress=False)
        curve.append((trainer.rollouts_used, trainer.evaluate(eval_env, EVAL_ROLLOUTS, EVAL_SEED)))
    eval_env.close()
    return curve


def make_env(n: int) -> SerialEnv:
    def make():
        return TransformedEnv(
            GymWrapper(PointContactEnv(PARAMS)),
            Compose(
                StepCounter(max_steps=PARAMS.horizon),
                CatTensors(
                    in_keys=["position", "velocity"], out_key="observation", del_keys=False, sort=False
                ),
            ),
        )

    return SerialEnv(n, make)


def run_ppo(total_rollouts: int, rollouts_per_batch: int, seed: int) -> list[tuple[int, float]]:
    torch.manual_seed(seed)
    T = PARAMS.horizon
    env = make_env(rollouts_per_batch)
    env.set_seed(seed)
    n = 2 * PARAMS.n_points
    actor_net = nn.Sequential(
        MLP(in_features=2 * n, out_features=2 * n, num_cells=[64, 64], activation_class=nn.Tanh),
        NormalParamExtractor(),
    )
    actor = ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=["observation"], out_keys=["loc", "scale"]),
        spec=env.action_spec_unbatched,
        in_keys=["loc", "scale"],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -10.0, "high": 10.0},
        return_log_prob=True,
    )
    critic = ValueOperator(
        MLP(in_features=2 * n, out_features=1, num_cells=[64, 64], activation_class=nn.Tanh),
        in_keys=["observation"],
    )
    loss = ClipPPOLoss(actor, critic, clip_epsilon=0.2, entropy_coeff=1e-3, normalize_advantage=True)
    gae = GAE(gamma=0.99, lmbda=0.95, value_network=critic, average_gae=False)
    optim = torch.optim.Adam(loss.parameters(), lr=3e-4)
    frames = rollouts_per_batch * T
    collector = Collector(env, actor, frames_per_batch=frames, total_frames=total_rollouts * T)
    eval_env = make_env(EVAL_ROLLOUTS)

    def evaluate() -> float:
        from torchrl.envs.utils import ExplorationType, set_exploration_type

        eval_env.set_seed(EVAL_SEED)
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            td = eval_env.rollout(T, actor, break_when_any_done=False)
        return float(-td["next", "reward"].sum(dim=(1, 2)).mean())

    curve = [(0, evaluate())]
    used = 0
    for batch in collector:
        used += rollouts_per_batch
        batch = batch.reshape(-1)
        for _ in range(10):
            with torch.no_grad():
                gae(batch)
            for mb in batch[torch.randperm(len(batch))].split(200):
                out = loss(mb)
                total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
                optim.zero_grad()
                total.backward()
                nn.utils.clip_grad_norm_(loss.parameters(), 1.0)
                optim.step()
        collector.update_policy_weights_()
        curve.append((used, evaluate()))
    collector.shutdown()
    eval_env.close()
    return curve


def rollouts_to(curve: list[tuple[int, float]], target: float) -> int | None:
    return next((n for n, c in curve if c <= target), None)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=3)
    ap.add_argument("--iterations", type=int, default=15)
    ap.add_argument("--rollouts", type=int, default=20)
    ap.add_argument("--ppo_rollouts", type=int, default=4000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("outputs/bench_pilqr"))
    args = ap.parse_args()
    global PARAMS
    PARAMS = PointContactParams(n_points=args.points)
    torch.set_num_threads(1)
    curves, seconds = {}, {}
    for mode in ("pilqr", "lqr_flm", "pi2"):
        t0 = time.perf_counter()
        curves[mode] = run_tvlg(mode, args.iterations, args.rollouts, args.seed, args.out)
        seconds[mode] = time.perf_counter() - t0
    t0 = time.perf_counter()
    curves["ppo"] = run_ppo(args.ppo_rollouts, args.rollouts, args.seed)
    seconds["ppo"] = time.perf_counter() - t0
    target = min(c for _, c in curves["lqr_flm"])
    print(f"target cost (best noise-free cost of LQR-FLM): {target:.3f}")
    print(
        f"{'method':8s} {'rollouts to target':>19s} {'best cost':>10s} {'final cost':>11s}"
        f" {'rollouts':>9s} {'wall s':>7s}"
    )
    result = {"target": target, "methods": {}}
    for m, curve in curves.items():
        n = rollouts_to(curve, target)
        best, final = min(c for _, c in curve), curve[-1][1]
        print(
            f"{m:8s} {str(n) if n is not None else '> ' + str(curve[-1][0]):>19s} {best:10.3f} {final:11.3f} "
            f"{curve[-1][0]:9d} {seconds[m]:7.1f}"
        )
        result["methods"][m] = {"rollouts_to_target": n, "best": best, "final": final, "curve": curve}
    n_pilqr, n_ppo = (
        result["methods"]["pilqr"]["rollouts_to_target"],
        result["methods"]["ppo"]["rollouts_to_target"],
    )
    if n_pilqr:
        ratio = (n_ppo or curves["ppo"][-1][0]) / n_pilqr
        print(f"PPO / PILQR rollouts to target: {'' if n_ppo else '> '}{ratio:.1f}x")
    print(f"PILQR final {curves['pilqr'][-1][1]:.3f} vs LQR-FLM final {curves['lqr_flm'][-1][1]:.3f}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "sample_efficiency.json").write_text(json.dumps(result, indent=1))
    _plot(curves, target, args.out / "sample_efficiency.png")


def _plot(curves: dict, target: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for m, curve in curves.items():
        n, c = zip(*curve, strict=True)
        ax.plot(n, c, label=m, marker="." if m != "ppo" else None)
    ax.axhline(target, color="k", ls="--", lw=0.8, label="target")
    ax.set_xscale("symlog", linthresh=20)
    ax.set_xlim(left=0)
    ax.set_xlabel("training rollouts")
    ax.set_ylabel("noise-free episode cost")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
