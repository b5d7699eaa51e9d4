"""`lerobot-fold-demo`: the main job on the embedded default, from demonstration to evaluated policy.

1. Demonstrate: the scripted expert folds the T-shirt in the paper's order (left, right, then mid
   from the garment the side folds left), with the demonstrator's hand-held tool and with the UR5;
   per fold a summary, a video and a picture strip (before, mid-flip, after, panel laid open again).
2. Learn: PILQR learns ``learn_task`` from a demonstration video (`lerobot-fold-train`: the scripted
   demonstrator records one, it is STG-encoded, and the refined Eq. (1) between its graph and the
   robot's, both from pixels, is the cost) and writes an stg_pilqr LeRobot policy folder.
3. Evaluate: ``lerobot-eval`` scores that policy in the fold env (eval_info.json, videos); the
   policy reads the robot's camera through its ``stg_encoder`` step.

    lerobot-fold-demo --output_dir=outputs/demo
"""

import json
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import numpy as np

import lerobot_fold  # noqa: F401
from lerobot_fold.geometry.tasks import GARMENTS, TASK_PANEL, TASKS
from lerobot_fold.sim.env import FoldEnv, FoldExpert
from lerobot_fold.sim.mid_fold_start import lay_open
from lerobot_fold.sim.world import EMBODIMENTS
from lerobot_fold.utils.validation import require_at_least, require_choice, require_non_negative
from lerobot_fold.utils.video import write_mp4


@dataclass
class DemoConfig:
    """Args:
    output_dir: where summaries, videos and strips go.
    garment: tshirt or shorts.
    seed: world seed.
    embodiments: which embodiments fold (robot, human).
    tasks: which folds, in order.
    learn_task: the fold PILQR learns and lerobot-eval scores ("" skips stages 2 and 3).
    learn_cost: graph (refined Eq. 1 from pixels), stg (pure STG) or oracle (the simulator-state ablation).
    learn_iterations, learn_rollouts: PILQR iterations and rollouts per iteration.
    eval_episodes: lerobot-eval episodes (seeds 0 .. n-1).
    """

    output_dir: Path = Path("outputs/demo")
    garment: str = "tshirt"
    seed: int = 0
    embodiments: list[str] = field(default_factory=lambda: ["human", "robot"])
    tasks: list[str] = field(default_factory=lambda: list(TASKS))
    learn_task: str = "left_fold"
    learn_cost: str = "graph"
    learn_iterations: int = 3
    learn_rollouts: int = 10
    eval_episodes: int = 4

    def __post_init__(self):
        require_choice("DemoConfig.garment", self.garment, GARMENTS)
        require_non_negative("DemoConfig", seed=self.seed)
        for embodiment in self.embodiments:
            require_choice("DemoConfig.embodiments", embodiment, EMBODIMENTS)
        for task in self.tasks:
            require_choice("DemoConfig.tasks", task, TASKS)
        if self.learn_task and self.learn_task not in TASKS:
            raise ValueError(f"DemoConfig.learn_task={self.learn_task!r} is not one of {', '.join(TASKS)} "
                             "or '' (no learning)")
        require_choice("DemoConfig.learn_cost", self.learn_cost, ("graph", "stg", "oracle"))
        require_at_least("DemoConfig", 1, learn_iterations=self.learn_iterations,
                         learn_rollouts=self.learn_rollouts, eval_episodes=self.eval_episodes)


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
    summary = {"task": env.task, "garment": env.garment, "seed": seed, "embodiment": env.embodiment,
               "phases": info["phases"], "success": bool(info["is_success"]),
               "fold_error_m": float(info["fold_error_m"]), "fold_fraction": float(info["fold_fraction"]),
               "sim_seconds": round((len(frames) - 1) * env.control_dt, 3)}
    return summary, frames, strip


def run(cfg: DemoConfig) -> list[dict]:
    import imageio.v3 as iio

    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = []
    for embodiment in cfg.embodiments:
        for task in cfg.tasks:
            env = FoldEnv(task=task, garment=cfg.garment, embodiment=embodiment, seed=cfg.seed, depth=False)
            try:
                summary, frames, strip = fold_with_strip(env, cfg.seed)
            finally:
                env.close()
            stem = f"{task}_{embodiment}_{cfg.garment}_seed{cfg.seed}"
            write_mp4(out / f"{stem}.mp4", frames, fps=env.metadata["render_fps"])
            iio.imwrite(out / f"{stem}_strip.png", strip)
            results.append(summary)
            print(f"{stem}: success={summary['success']} phases={summary['phases']} "
                  f"fold_error={summary['fold_error_m']:.3f} m")
    (out / "summary.json").write_text(json.dumps(results, indent=2))
    return results


def learn_and_evaluate(cfg: DemoConfig) -> dict:
    """PILQR on ``cfg.learn_task`` with `lerobot-fold-train` (``cfg.learn_cost``), then `lerobot-eval` of the
    policy."""
    out = Path(cfg.output_dir)
    train_dir = out / f"train_{cfg.learn_task}"
    bin_dir = Path(sys.executable).parent
    cmd = [str(bin_dir / "lerobot-fold-train"), f"--task={cfg.learn_task}", f"--garment={cfg.garment}",
           f"--cost={cfg.learn_cost}", f"--demo_seed={cfg.seed}", f"--iterations={cfg.learn_iterations}",
           f"--rollouts_per_iteration={cfg.learn_rollouts}", f"--output_dir={train_dir}"]
    print(" ".join(cmd))
    subprocess.run(cmd, check=True)
    train = json.loads((train_dir / "train_summary.json").read_text())
    eval_dir = out / f"eval_{cfg.learn_task}"
    cmd = [str(bin_dir / "lerobot-eval"), f"--policy.path={train['policy_path']}",
           "--env.type=fold", f"--env.task={cfg.learn_task}", f"--env.garment={cfg.garment}",
           *(["--env.graph_state=oracle"] if cfg.learn_cost == "oracle" else []),
           f"--eval.n_episodes={cfg.eval_episodes}", "--eval.batch_size=2",
           "--seed=0", "--policy.device=cpu", f"--output_dir={eval_dir}"]
    print(" ".join(cmd))
    subprocess.run(cmd, check=True)
    overall = json.loads((eval_dir / "eval_info.json").read_text())["overall"]
    result = {"task": cfg.learn_task, "cost": cfg.learn_cost, "rollouts_used": train["rollouts_used"], "train_wall_time_s": train["wall_time_s"],
              "pc_success": overall["pc_success"], "n_episodes": overall["n_episodes"],
              "policy_path": train["policy_path"], "eval_dir": str(eval_dir)}
    (out / "learned_policy.json").write_text(json.dumps(result, indent=2))
    return result


@draccus.wrap()
def _main(cfg: DemoConfig) -> None:
    results = run(cfg)
    ok = sum(r["success"] for r in results)
    print(f"{ok}/{len(results)} expert folds succeeded; outputs in {cfg.output_dir}")
    if cfg.learn_task:
        learned = learn_and_evaluate(cfg)
        print(f"PILQR ({learned['rollouts_used']} rollouts, {learned['train_wall_time_s']:.0f} s) -> lerobot-eval "
              f"{cfg.learn_task}: {learned['pc_success']:.0f}% of {learned['n_episodes']} episodes")


def main() -> None:
    _main()


if __name__ == "__main__":
    main()
