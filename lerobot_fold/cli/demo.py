"""`lerobot-fold-demo`: the main job on the embedded default, the paper's pipeline from one
demonstration video to an evaluated robot policy.

1. Record: the scripted demonstrator folds the garment once, recorded with `lerobot-record`
   (`--robot.type=fold_demonstrator --teleop.type=fold_expert`): a LeRobot dataset with its RGB-D video.
   Its seed's world is replayed to check that the demonstration folded before anything learns from it
   (`lerobot_fold.learn.demo_outcome`).
2. Encode: `lerobot-fold-encode` writes the demonstration's spatio-temporal graph beside it.
3. Learn: `lerobot-fold-train --config_path=configs/train/fold_graph.json`, the one recipe every fold
   and garment learns with (``--recipe``; docs/experiments/one_recipe.md): PILQR from the home pose, the
   refined Eq. (1) between the demonstration's graph and the robot's own camera's (with the lead-out
   home), every rollout on a board put down anew (the paper's protocol), until the cost stops falling
   within the recipe's budget of iterations. The initial controller follows the plate path perceived in
   the video; ``--init=hold`` starts from standing still instead.
4. Evaluate: `lerobot-eval` on held-out seeds; the policy reads the robot's camera through its
   ``stg_encoder`` step.
5. Report: ``report.png`` (demonstration strip, the learned episodes' first and last frames, the
   learning curve, the sub-process counts) and ``report.json``.
``--expert_folds=true`` also films the scripted expert's folds (both embodiments, every fold) as
videos and strips. ``--quick=true``: the smallest run of every stage, for a test.

    lerobot-fold-demo --output_dir=outputs/demo
"""

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import numpy as np

import lerobot_fold  # noqa: F401
from lerobot_fold.geometry.tasks import FOLDS, GARMENTS, TASK_PANEL, TASKS, task_description
from lerobot_fold.learn.demo_outcome import require_scripted_demonstration_folded
from lerobot_fold.learn.imitation import GRAPH_INITS
from lerobot_fold.sim.env import FoldEnv, FoldExpert
from lerobot_fold.sim.mid_fold_start import lay_open
from lerobot_fold.sim.world import EMBODIMENTS
from lerobot_fold.utils.cli import run_cli, run_logged
from lerobot_fold.utils.files import write_json
from lerobot_fold.utils.validation import require_at_least, require_choice, require_non_negative
from lerobot_fold.utils.video import write_mp4

# Held-out evaluation seeds start here (disjoint from the training rollouts' seeds, `iteration_seed`).
EVAL_SEED = 1000
# The one recipe (a `lerobot-fold-train` config) the main job learns every fold of every garment with.
ONE_RECIPE = Path(__file__).resolve().parents[2] / "configs" / "train" / "fold_graph.json"
# Exploration std per step (m, and quaternion units) of each initial controller, as measured
# (configs/train/fold_graph.json, left_fold_graph.json): what ``--init`` sets beside it.
INIT_STD = {"video": 0.003, "hold": 0.01}
# The demonstration each fold's main job records by default. MuJoCo's cloth differs between CPUs: the
# mid fold's seed 0 misses the push on an AMD EPYC (AVX-512) though it folds elsewhere; its seed 3 has
# the smallest fold error of seeds 0-5 there and folds under a perturbed solver (tests/test_expert.py).
DEMO_SEEDS = {task: spec.demo_seed for task, spec in FOLDS.items()}  # `FoldSpec.demo_seed`


@dataclass
class DemoConfig:
    """Args:
    output_dir: where the datasets, the policy, the evaluation and the report go.
    task: the fold to demonstrate, learn and evaluate.
    garment: tshirt or shorts.
    demo_seed: the demonstrator's world seed (default: the fold's `DEMO_SEEDS` entry).
    recipe: the `lerobot-fold-train` config that learns (default: the one recipe, `ONE_RECIPE`); the
        task, garment, demonstration and output folder are the main job's.
    init: the initial controller, video (the plate path perceived in the video) or hold (the home pose),
        each with the exploration measured for it (3 mm and 1 cm per step); default: the recipe's.
    iterations, rollouts: PILQR's budget of iterations and its rollouts per iteration (default: the
        recipe's).
    eval_episodes: lerobot-eval episodes, on seeds EVAL_SEED, EVAL_SEED + 1, ...
    expert_folds: also film the scripted expert's folds (embodiments x tasks, seed demo_seed).
    embodiments, tasks: which expert folds to film.
    quick: one iteration of three rollouts and one evaluation episode (a test of the pipeline).
    """

    output_dir: Path = Path("outputs/demo")
    task: str = "left_fold"
    garment: str = "tshirt"
    demo_seed: int | None = None
    recipe: Path = ONE_RECIPE
    init: str | None = None
    iterations: int | None = None
    rollouts: int | None = None
    eval_episodes: int = 8
    expert_folds: bool = False
    embodiments: list[str] = field(default_factory=lambda: ["human", "robot"])
    tasks: list[str] = field(default_factory=lambda: list(TASKS))
    quick: bool = False

    def __post_init__(self):
        require_choice("--task", self.task, TASKS)
        require_choice("--garment", self.garment, GARMENTS)
        if not Path(self.recipe).is_file():
            raise ValueError(f"--recipe={self.recipe} is not a file: name a lerobot-fold-train config")
        self._recipe_settings = json.loads(Path(self.recipe).read_text())  # read once
        if self.quick:
            self.iterations, self.rollouts, self.eval_episodes = 1, 3, 1  # 3: PI2 needs log N > its KL step
        if (init := self.recipe_value("init")) is not None:
            require_choice("--init", init, GRAPH_INITS)
        if self.demo_seed is None:
            self.demo_seed = DEMO_SEEDS[self.task]
        require_non_negative("DemoConfig", demo_seed=self.demo_seed)
        for embodiment in self.embodiments:
            require_choice("--embodiments", embodiment, EMBODIMENTS)
        for task in self.tasks:
            require_choice("--tasks", task, TASKS)
        require_at_least("DemoConfig", 1, eval_episodes=self.eval_episodes)
        iterations, rollouts = self.recipe_value("iterations"), self.recipe_value("rollouts_per_iteration")
        if iterations is not None:  # None: the trainer's default
            require_at_least("DemoConfig", 1, iterations=iterations)
        if rollouts is not None:  # PI2's KL step (1.0) must stay under log(rollouts): checked before filming
            require_at_least("DemoConfig", 3, rollouts=rollouts)

    def recipe_value(self, key: str):
        """``key`` as the main job trains with it: its own flag where given, else the recipe's (else
        the trainer's default, None)."""
        own = {"init": self.init, "iterations": self.iterations, "rollouts_per_iteration": self.rollouts}
        if own.get(key) is not None:
            return own[key]
        return self._recipe_settings.get(key)

    def training_flags(self) -> list[str]:
        """What the main job sets beside the recipe: the flags given."""
        flags = []
        if self.init is not None:
            std = INIT_STD[self.init]
            flags += [f"--init={self.init}", f"--init_std_position={std}", f"--init_std_orientation={std}"]
        if self.iterations is not None:
            flags.append(f"--iterations={self.iterations}")
        if self.rollouts is not None:
            flags.append(f"--rollouts_per_iteration={self.rollouts}")
        return flags


def fold_with_strip(env: FoldEnv, seed: int) -> tuple[dict, list[np.ndarray], np.ndarray]:
    """Run the expert; return its summary, the video frames and a before/flip/after strip."""
    obs, _ = env.reset(seed=seed)
    cam = env.cameras[0]
    frames = [obs["pixels"][cam]]
    expert, info, flip = FoldExpert(env), {}, None
    panel = TASK_PANEL[env.task]
    while True:
        obs, _, terminated, truncated, info = env.step(expert.act())
        frames.append(obs["pixels"][cam])
        if flip is None and env.world.panel_angle(panel) > np.deg2rad(80):
            flip = frames[-1]
        if terminated or truncated:
            break
    lay_open(env.world)  # the episode ends with the plate on the panel: clear it, show the garment
    after = env.render()
    strip = np.concatenate([frames[0], flip if flip is not None else frames[len(frames) // 2], after], axis=1)
    summary = {
        "task": env.task,
        "garment": env.garment,
        "seed": seed,
        "embodiment": env.embodiment,
        "phases": info["phases"],
        "success": bool(info["is_success"]),
        "fold_error_m": float(info["fold_error_m"]),
        "fold_fraction": float(info["fold_fraction"]),
        "sim_seconds": round((len(frames) - 1) * env.control_dt, 3),
    }
    return summary, frames, strip


def run(cfg: DemoConfig) -> list[dict]:
    """Film the scripted expert's folds (``cfg.embodiments`` x ``cfg.tasks``): videos, strips,
    summary.json."""
    import imageio.v3 as iio

    out = Path(cfg.output_dir) / "expert"
    out.mkdir(parents=True, exist_ok=True)
    results = []
    for embodiment in cfg.embodiments:
        for task in cfg.tasks:
            env = FoldEnv(
                task=task, garment=cfg.garment, embodiment=embodiment, seed=cfg.demo_seed, depth=False
            )
            try:
                summary, frames, strip = fold_with_strip(env, cfg.demo_seed)
            finally:
                env.close()
            stem = f"{task}_{embodiment}_{cfg.garment}_seed{cfg.demo_seed}"
            write_mp4(out / f"{stem}.mp4", frames, fps=env.metadata["render_fps"])
            iio.imwrite(out / f"{stem}_strip.png", strip)
            results.append(summary)
            print(
                f"{stem}: success={summary['success']} phases={summary['phases']} "
                f"fold_error={summary['fold_error_m']:.3f} m"
            )
    write_json(out / "summary.json", results, indent=2)
    return results


def _run(cmd: list[str], log: Path) -> None:
    """Run one pipeline command, its output in ``log``; on failure, say which and where to look."""
    print("$ " + " ".join(cmd), flush=True)
    run_logged(cmd, log, error=lambda message: SystemExit(f"error: {message}"))


def _has_episodes(root: Path) -> bool:
    """Whether ``root`` holds a LeRobot dataset with at least one saved episode (a finished stage)."""
    info = root / "meta" / "info.json"
    return info.exists() and json.loads(info.read_text()).get("total_episodes", 0) >= 1


def pipeline(cfg: DemoConfig) -> dict:
    """Record, encode, learn, evaluate and report (the module docstring); returns the result summary."""
    from lerobot_fold.evaluation.main_job_report import table_counts, write_main_job_report

    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    bin_dir, logs = Path(sys.executable).parent, out / "logs"
    logs.mkdir(exist_ok=True)
    demo, encoded, train_dir, eval_dir = (
        out / "demonstration",
        out / "demonstration_stg",
        out / "train",
        out / "eval",
    )
    # A rerun in the same folder continues it (the stages done are kept): only for the same demonstration.
    source, record = (
        {"task": cfg.task, "garment": cfg.garment, "demo_seed": cfg.demo_seed},
        out / "pipeline.json",
    )
    if record.exists() and json.loads(record.read_text()) != source:
        raise SystemExit(
            f"error: --output_dir={out} holds a run of {record.read_text().strip()}, not {source}: "
            "use another --output_dir"
        )
    write_json(record, source, indent=None)
    times, t0 = {}, time.perf_counter()
    if demo.exists() and not _has_episodes(demo):
        raise SystemExit(
            f"error: {demo} holds an unfinished recording (no saved episode): delete it to "
            "record again, or use another --output_dir"
        )
    if not _has_episodes(demo):
        _run(
            [
                str(bin_dir / "lerobot-record"),
                "--robot.type=fold_demonstrator",
                f"--robot.task={cfg.task}",
                f"--robot.garment={cfg.garment}",
                f"--robot.seed={cfg.demo_seed}",
                "--teleop.type=fold_expert",
                "--dataset.repo_id=local/fold_demo",
                f"--dataset.root={demo}",
                f"--dataset.single_task={task_description(cfg.task, cfg.garment)}",
                "--dataset.num_episodes=1",
                "--dataset.episode_time_s=40",
                "--dataset.reset_time_s=0",
                "--dataset.push_to_hub=false",
                "--dataset.fps=10",
                "--display_data=false",
                "--play_sounds=false",
            ],
            logs / "record.log",
        )
    times["record_s"] = time.perf_counter() - t0
    if not _has_episodes(encoded):
        # the demonstration is judged before anything is learned from it (its world replayed)
        require_scripted_demonstration_folded(cfg.task, cfg.garment, cfg.demo_seed, "local/fold_demo", demo)
        _run(
            [
                str(bin_dir / "lerobot-fold-encode"),
                "--dataset.repo_id=local/fold_demo",
                f"--dataset.root={demo}",
                f"--output_root={encoded}",
                f"--task={cfg.task}",
                "--progress=false",
            ],
            logs / "encode.log",
        )
    times["encode_s"] = time.perf_counter() - t0 - sum(times.values())
    _run(
        [
            str(bin_dir / "lerobot-fold-train"),
            f"--config_path={cfg.recipe}",
            f"--task={cfg.task}",
            f"--garment={cfg.garment}",
            "--cost=graph",
            *cfg.training_flags(),
            "--demo.repo_id=local/fold_demo_stg",
            f"--demo.root={encoded}",
            "--demo.check=false",  # judged above, by its seed's replay (the recording's own last frame
            # shows the panel still over the garment: not judgeable)
            f"--output_dir={train_dir}",
            *(["--resume=true"] if any(train_dir.glob("checkpoints/iteration_*")) else []),
        ],
        logs / "train.log",
    )
    times["train_s"] = time.perf_counter() - t0 - sum(times.values())
    train = json.loads((train_dir / "train_summary.json").read_text())
    _run(
        [
            str(bin_dir / "lerobot-eval"),
            f"--policy.path={train['policy_path']}",
            "--env.type=fold",
            f"--env.task={cfg.task}",
            f"--env.garment={cfg.garment}",
            f"--eval.n_episodes={cfg.eval_episodes}",
            # two envs in two processes: the same episodes per seed as one at a time (measured 2026-12-24)
            f"--eval.batch_size={min(2, cfg.eval_episodes)}",
            f"--seed={EVAL_SEED}",
            "--policy.device=cpu",
            f"--output_dir={eval_dir}",
        ],
        logs / "eval.log",
    )
    times["eval_s"] = time.perf_counter() - t0 - sum(times.values())
    demo_video = sorted((demo / "videos").rglob("*.mp4"))[0]
    counts = table_counts(json.loads((eval_dir / "eval_info.json").read_text()), EVAL_SEED)
    report = write_main_job_report(
        out,
        demo_video,
        train,
        eval_dir,
        counts,
        f"{cfg.task} from one demonstration video: PILQR from the home pose "
        f"({train['init']} start), refined Eq. (1), {train['rollouts_used']} rollouts",
    )
    result = {
        "task": cfg.task,
        "rollouts_used": train["rollouts_used"],
        "table": counts,
        "policy_path": train["policy_path"],
        "eval_dir": str(eval_dir),
        "report": str(report),
        "times_s": {k: round(v, 1) for k, v in times.items()},
        "wall_time_s": round(time.perf_counter() - t0, 1),
    }
    write_json(out / "result.json", result, indent=2)
    return result


@draccus.wrap()
def _main(cfg: DemoConfig) -> None:
    if cfg.expert_folds:
        results = run(cfg)
        print(f"{sum(r['success'] for r in results)}/{len(results)} expert folds succeeded")
    result = pipeline(cfg)
    t = result["table"]
    print(
        f"{cfg.task}: PILQR from home ({cfg.recipe_value('init')} start), "
        f"{result['rollouts_used']} rollouts -> lerobot-eval on "
        f"{t['episodes']} held-out seeds: {t['success']}/{t['episodes']} folded (approaching "
        f"{t['approaching']}, lifting {t['lifting']}, rotating {t['rotating']}, pushing {t['pushing']}); "
        f"report {result['report']}, {result['wall_time_s']:.0f} s"
    )


def main() -> None:
    run_cli(_main)


if __name__ == "__main__":
    main()
