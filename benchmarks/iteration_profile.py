"""Where one PILQR iteration of the main job's recipe spends its time, against the physics and
rendering it contains.

The recipe by default is the one `lerobot-fold-demo` ran before the one recipe (docs/benchmarks.md's
figures): the left fold, the refined graph cost from the scripted demonstrator's video, the
video-initialised controller in the base frame, 10 rollouts per iteration on 2 envs in parallel, every
rollout written to the rollouts dataset with the robot camera's video. ``--recipe`` profiles a
`lerobot-fold-train` config instead (``configs/train/fold_graph.json``: the main job's now). The script
trains ``--iterations`` iterations (3) and reports the next-to-last: from the start of its sampling to
the start of the next one's, the trainer's steady cycle (the first iteration also starts the env
workers; an iteration's rollouts are written while the next one samples).

Every process (this one and each env worker) times the pieces below, each exclusive of the pieces
nested in it: physics (`FoldWorld.step`), rendering (`FoldWorld.render`), world building and resets,
the success judge, the rest of the env step (inverse kinematics, sub-process checks, observation),
perception and STG encoding (`StgEncoder`), the graph cost (Eq. (1)), the rest of the graph
transform, in CPU seconds (a worker waiting for a core does not inflate them), and the rest of each
worker's CPU (TorchRL); in this process, in wall seconds, the rollouts dataset's writing (video
encoding included), the PILQR update (cost model, dynamics fit, LQR-FLM and PI2) and the
checkpoint. The sampling's wall time not spent in the workers' CPU is their waiting (IPC, the other
worker, the trainer). The reference is the physics and rendering of the iteration spread over the
workers (their sum / ``width``): the wall time two cores need for them alone.

    .venv/bin/python benchmarks/iteration_profile.py [--iterations 3] \\
        [--recipe configs/train/fold_graph.json] [--output_dir outputs/benchmarks/iteration_profile]
"""

from __future__ import annotations

import argparse
import functools
import importlib
import json
import os
import shutil
import threading
import time
from collections import defaultdict
from pathlib import Path

# label: the (module, class, method) pieces it times, exclusive of nested pieces
PIECES = {
    "physics": [("lerobot_fold.sim.world", "FoldWorld", "step")],
    "rendering": [("lerobot_fold.sim.world", "FoldWorld", "render")],
    "world building and resets": [
        ("lerobot_fold.sim.world", "FoldWorld", "__init__"),
        ("lerobot_fold.sim.env", "FoldEnv", "reset"),
    ],
    "success judge": [("lerobot_fold.sim.judge", "ClassifierJudge", "accepts")],
    "env step (IK, sub-processes, observation)": [("lerobot_fold.sim.env", "FoldEnv", "step")],
    "perception and STG encoding": [
        ("lerobot_fold.stg.encoder", "StgEncoder", "update"),
        ("lerobot_fold.stg.encoder", "StgEncoder", "from_calibration"),
    ],
    "graph cost (Eq. 1)": [("lerobot_fold.learn.graph_cost", "GraphCost", "step_cost")],
    "graph transform (rest)": [
        ("lerobot_fold.learn.robot_graph", "RobotGraphObservation", "_step"),
        ("lerobot_fold.learn.robot_graph", "RobotGraphObservation", "_reset"),
        ("lerobot_fold.learn.robot_graph", "StepCostReward", "_step"),
    ],
    "rollouts dataset (video encoding included)": [
        ("lerobot_fold.pilqr.rollout_dataset", "RolloutDatasetWriter", "write")
    ],
    "PILQR update": [
        ("lerobot_fold.pilqr.algorithm", "PILQR", "update"),
        ("lerobot_fold.learn.graph_cost", "GraphCost", "model"),
    ],
    "checkpoint": [("lerobot_fold.pilqr.trainer", "PILQRTrainer", "save_checkpoint")],
}
# a worker writes its totals after each of these (an env step, its transform), so they are current
# whenever the trainer has a rollout back
DUMP_AFTER = ("env step (IK, sub-processes, observation)", "graph transform (rest)")
DIR_VAR = "LEROBOT_FOLD_PROFILE_DIR"
CPU_KEY = "cpu"  # a worker's whole CPU time
MAIN_VAR = "LEROBOT_FOLD_PROFILE_MAIN"
TOTALS: dict[str, float] = defaultdict(float)
_STACKS: dict[int, list[list[float]]] = {}  # each thread's stack of [start, nested seconds]


def _clock() -> float:
    """The env workers' pieces in CPU seconds of the whole process (the renderer's threads included), so
    that a worker waiting for a core does not inflate them; this process's in wall seconds."""
    return time.perf_counter() if os.environ.get(MAIN_VAR) == str(os.getpid()) else time.process_time()


def _timed(label: str, fn):
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        stack = _STACKS.setdefault(threading.get_ident(), [])
        stack.append([_clock(), 0.0])
        try:
            return fn(*args, **kwargs)
        finally:
            start, nested = stack.pop()
            elapsed = _clock() - start
            TOTALS[label] += elapsed - nested
            if stack:
                stack[-1][1] += elapsed
            if label in DUMP_AFTER:
                _dump()

    return wrapper


def install_timers() -> None:
    """Wrap every piece of `PIECES` in this process (once)."""
    for label, targets in PIECES.items():
        for module, cls_name, method in targets:
            cls = getattr(importlib.import_module(module), cls_name)
            fn = cls.__dict__[method]
            kind = type(fn) if isinstance(fn, (classmethod, staticmethod)) else None
            inner = fn.__func__ if kind else fn
            if not getattr(inner, "_profiled", False):
                wrapped = _timed(label, inner)
                wrapped._profiled = True
                setattr(cls, method, kind(wrapped) if kind else wrapped)


def _dump() -> None:
    """This process's totals into the profile folder (read by the main process between iterations)."""
    folder = os.environ.get(DIR_VAR)
    if folder:
        path = Path(folder) / f"{os.getpid()}.json"
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps({**TOTALS, CPU_KEY: time.process_time()}))
        tmp.replace(path)


def worker_totals(folder: Path, main_pid: int) -> dict[int, dict[str, float]]:
    return {int(p.stem): json.loads(p.read_text()) for p in folder.glob("*.json") if int(p.stem) != main_pid}


def profiled_task(task):
    """``task`` whose env factory installs the timers in the process that builds the env (a worker)."""
    make_env = task.make_env

    def make_profiled_env():
        install_timers()
        return make_env()

    task.make_env = make_profiled_env
    return task


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=3)
    ap.add_argument("--rollouts", type=int, default=10)
    ap.add_argument("--output_dir", type=Path, default=Path("outputs/benchmarks/iteration_profile"))
    ap.add_argument("--output", type=Path, default=None, help="the figures as JSON (default: in output_dir)")
    ap.add_argument(
        "--demo_root",
        type=Path,
        default=None,
        help="a recorded demonstration (e.g. the main job's outputs/demo/demonstration); default: "
        "the scripted demonstrator records one into output_dir/demo, kept for the next run",
    )
    ap.add_argument(
        "--recipe",
        type=Path,
        default=None,
        help="a lerobot-fold-train config to profile instead (e.g. configs/train/fold_graph.json; its "
        "patience off, its iterations and rollouts these flags')",
    )
    args = ap.parse_args()

    import lerobot_policy_stg_pilqr.train as train_cli
    from lerobot_fold.learn import graph_task
    from lerobot_fold.pilqr import sampling, trainer

    out = args.output_dir
    shutil.rmtree(out / "train", ignore_errors=True)
    profile_dir = out / "workers"
    shutil.rmtree(profile_dir, ignore_errors=True)
    profile_dir.mkdir(parents=True)
    os.environ[DIR_VAR] = str(profile_dir.resolve())  # inherited by the spawned workers
    os.environ[MAIN_VAR] = str(os.getpid())
    install_timers()

    make_graph_task = graph_task.make_graph_task
    train_cli.make_graph_task = lambda *a, **k: profiled_task(make_graph_task(*a, **k))
    marks: list[dict] = []  # at each iteration's start (its sampling) and at the end of the run

    def mark(width: int | None = None) -> None:
        marks.append(
            {
                "t": time.perf_counter(),
                "main": dict(TOTALS),
                "width": width,
                "workers": worker_totals(profile_dir, os.getpid()),
            }
        )

    collect = sampling.LocalRollouts.collect

    def timed_collect(self, *a, **k):
        mark(self.env.batch_size[0])
        result = collect(self, *a, **k)
        marks[-1]["sampling_s"] = time.perf_counter() - marks[-1]["t"]
        marks[-1]["workers_sampled"] = worker_totals(profile_dir, os.getpid())
        return result

    sampling.LocalRollouts.collect = timed_collect
    train = trainer.PILQRTrainer.train

    def timed_train(self, *a, **k):
        try:
            return train(self, *a, **k)
        finally:
            mark()

    trainer.PILQRTrainer.train = timed_train

    demo_root = args.demo_root or out / "demo"
    if args.recipe is None:
        cfg = train_cli.FoldTrainConfig(
            task="left_fold",
            cost="graph",
            init="video",
            init_std_position=0.003,
            init_std_orientation=0.003,
            graph_weights=graph_task.GraphCostWeights(rotation=20.0),
        )
    else:
        import draccus

        cfg = draccus.parse(train_cli.FoldTrainConfig, config_path=args.recipe, args=[])
        cfg.patience = None  # every iteration asked for is sampled
    cfg.iterations, cfg.rollouts_per_iteration, cfg.output_dir = args.iterations, args.rollouts, out / "train"
    if (demo_root / "meta" / "info.json").exists():
        cfg.demo.root = demo_root
    t0 = time.perf_counter()
    summary = train_cli.train_fold_policy(cfg, progress=False)
    if cfg.demo.root is None and args.demo_root is None:  # keep the recorded demonstration for the next run
        shutil.rmtree(demo_root, ignore_errors=True)
        shutil.copytree(out / "train" / "demo", demo_root)
    total = time.perf_counter() - t0

    # the iteration reported: from its sampling's start to the next one's (the trainer's steady cycle:
    # the previous iteration's rollouts are written during it, its own during the next)
    k = max(0, len(marks) - 3)
    it, nxt = marks[k], marks[k + 1]
    width, wall = it["width"], nxt["t"] - it["t"]
    workers = {
        pid: {key: v - it["workers"].get(pid, {}).get(key, 0.0) for key, v in after.items()}
        for pid, after in it["workers_sampled"].items()
    }
    shares: dict[str, float] = defaultdict(float)
    for totals in workers.values():
        cpu = totals.pop(CPU_KEY)
        for key, v in totals.items():
            shares[key] += v / width  # the wall time the width workers take for it, spread evenly
        shares["TorchRL in the workers (CPU)"] += (cpu - sum(totals.values())) / width
    busy = sum(shares.values())
    shares["workers waiting (IPC, the other worker, the trainer)"] = it["sampling_s"] - busy
    main = {key: nxt["main"].get(key, 0.0) - it["main"].get(key, 0.0) for key in nxt["main"]}
    main_pieces = ("rollouts dataset (video encoding included)", "PILQR update", "checkpoint")
    for key in main_pieces:
        shares[key] += main.get(key, 0.0)
    # this process's pieces run beside the sampling and each other (the writer thread): the time they
    # share with the rest of the cycle is counted once (a negative share)
    shares["run beside other pieces (overlap)"] = (wall - it["sampling_s"]) - sum(
        main.get(p, 0.0) for p in main_pieces
    )
    reference = shares["physics"] + shares["rendering"]
    steps = args.rollouts * summary["horizon"]
    print(
        f"PILQR iteration {k} of {args.recipe or 'the main job'}'s recipe: {args.rollouts} rollouts x "
        f"{summary['horizon']} steps on {width} envs ({len(workers)} worker processes)"
    )
    print(f"{'piece':52s} {'s':>7s} {'share':>6s}")
    for key, v in sorted(shares.items(), key=lambda kv: -kv[1]):
        print(f"{key:52s} {v:7.2f} {v / wall:6.1%}")
    print(f"{'iteration wall time (sampling start to the next)':52s} {wall:7.2f}")
    print(
        f"physics + rendering it contains (over {width} workers): {reference:.2f} s "
        f"({1e3 * reference * width / steps:.1f} ms per step on one core)"
    )
    print(f"ratio wall / (physics + rendering): {wall / reference:.2f}x")
    result = {
        "iteration": k,
        "recipe": None if args.recipe is None else str(args.recipe),
        "rollouts": args.rollouts,
        "horizon": summary["horizon"],
        "width": width,
        "wall_s": wall,
        "sampling_s": it["sampling_s"],
        "physics_rendering_s": reference,
        "ratio": wall / reference,
        "shares_s": dict(shares),
        "cycle_walls_s": [b["t"] - a["t"] for a, b in zip(marks[:-1], marks[1:], strict=True)],
        "run_s": total,
        "workers": {str(p): w for p, w in workers.items()},
    }
    path = args.output or out / "iteration_profile.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
