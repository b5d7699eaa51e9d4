"""Where MuJoCo's step goes for the flex garment, and what other solver settings buy and change.

The scripted expert folds the T-shirt (the UR5 embodiment) on ``--seeds``; MuJoCo's own timers
(`mjtTimer`, read through ``mjcb_time``) split the physics into collision (broad and narrow phase),
the constraint solver, passive forces (the cloth's elasticity) and the rest. Each ``--settings``
entry then folds the same seeds again with one option changed (``name=value`` on ``mjModel.opt``,
e.g. ``iterations=10``, ``tolerance=1e-4``, ``ls_iterations=5``); its speed is the ratio of physics
seconds against the defaults' in the same run, its change the largest difference in fold error
(metres) and any seed whose success changed.

    .venv/bin/python benchmarks/physics_profile.py --task left_fold --seeds 0-7 \\
        --settings iterations=10 tolerance=1e-4 ls_iterations=5
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import mujoco
from protocol_baselines import seed_range  # the sibling script's seed-range parser

from lerobot_fold.sim.env import FoldEnv
from lerobot_fold.sim.rollout import run_expert_episode

TIMERS = {  # what we report: MuJoCo's timer(s) behind each share
    "collision (broad + narrow phase)": ["mjTIMER_POS_COLLISION"],
    "constraint solver": ["mjTIMER_CONSTRAINT"],
    "constraint set-up (make, project)": ["mjTIMER_POS_MAKE", "mjTIMER_POS_PROJECT"],
    "kinematics and inertia": ["mjTIMER_POS_KINEMATICS", "mjTIMER_POS_INERTIA"],
    "velocity, passive forces (cloth elasticity), actuation": ["mjTIMER_VELOCITY", "mjTIMER_ACTUATION"],
}


def _apply(env: FoldEnv, setting: str | None) -> None:
    if setting:
        name, value = setting.split("=")
        opt = env.world.model.opt
        setattr(opt, name, type(getattr(opt, name))(float(value)))


def fold(task: str, seed: int, setting: str | None) -> dict:
    """The expert's fold of ``seed`` with ``setting``: success, fold error, physics seconds and MuJoCo's
    timers."""
    env = FoldEnv(
        task=task,
        garment="tshirt",
        embodiment="robot",
        seed=seed,
        depth=False,
        image_width=160,
        image_height=120,
        success_classifier=False,
    )
    env.reset(seed=seed)
    _apply(env, setting)
    world, step = env.world, env.world.step
    physics = [0.0]

    def timed_step(n: int = 1) -> None:
        t0 = time.perf_counter()
        step(n)
        physics[0] += time.perf_counter() - t0

    world.step = timed_step
    summary = run_expert_episode(env, seed)  # its reset zeroes MuJoCo's timers
    timers = {
        name: float(world.data.timer[getattr(mujoco.mjtTimer, name)].duration)
        for names in TIMERS.values()
        for name in names
    }
    timers["mjTIMER_STEP"] = float(world.data.timer[mujoco.mjtTimer.mjTIMER_STEP].duration)
    env.close()
    return {
        "seed": seed,
        "success": summary.success,
        "fold_error_m": summary.fold_error_m,
        "physics_s": physics[0],
        "timers": timers,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="left_fold")
    ap.add_argument("--seeds", default="0-7")
    ap.add_argument("--settings", nargs="*", default=["iterations=10", "tolerance=1e-4", "ls_iterations=5"])
    ap.add_argument("--output", type=Path, default=Path("outputs/benchmarks/physics_profile.json"))
    args = ap.parse_args()
    mujoco.set_mjcb_time(time.perf_counter)  # MuJoCo's timers read this clock (s)
    seeds = seed_range(args.seeds)
    base = [fold(args.task, s, None) for s in seeds]
    step = sum(r["timers"]["mjTIMER_STEP"] for r in base)
    print(
        f"{args.task}, seeds {args.seeds}: {sum(r['success'] for r in base)}/{len(base)} folded, "
        f"{sum(r['physics_s'] for r in base):.1f} s of physics"
    )
    for label, names in TIMERS.items():
        share = sum(r["timers"][n] for r in base for n in names) / step
        print(f"  {label:58s} {share:6.1%}")
    results = {"task": args.task, "seeds": seeds, "defaults": base, "settings": {}}
    for setting in args.settings:
        runs = [fold(args.task, s, setting) for s in seeds]
        speed = sum(r["physics_s"] for r in base) / sum(r["physics_s"] for r in runs)
        diff = max(abs(a["fold_error_m"] - b["fold_error_m"]) for a, b in zip(base, runs, strict=True))
        flipped = [a["seed"] for a, b in zip(base, runs, strict=True) if a["success"] != b["success"]]
        print(
            f"{setting:24s} {speed:5.2f}x the defaults' physics speed, fold error changed by up to "
            f"{1e3 * diff:.1f} mm, success changed on seeds {flipped}"
        )
        results["settings"][setting] = {
            "runs": runs,
            "speed": speed,
            "max_fold_error_change_m": diff,
            "success_changed": flipped,
        }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(results, indent=1))
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
