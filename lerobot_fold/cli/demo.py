"""`lerobot-fold-demo`: the main job on the embedded default.

Until the learning pipeline lands, the demo runs the scripted expert on the three folds of the
T-shirt in the paper's order (left, right, then mid from the garment the side folds left), with the
UR5 and with the demonstrator's hand-held tool, and writes for each fold a summary, a video and a
picture strip (before, mid-flip, after with the panel laid open again):

    lerobot-fold-demo --output_dir=outputs/demo
"""

import json
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import numpy as np

import lerobot_fold  # noqa: F401
from lerobot_fold.sim.board import TASK_PANEL
from lerobot_fold.sim.env import FoldEnv, FoldExpert
from lerobot_fold.sim.expert import TASKS
from lerobot_fold.sim.mid_fold_start import reopen_panels, send_tool_home
from lerobot_fold.utils.video import write_mp4


@dataclass
class DemoConfig:
    """Args:
    output_dir: where summaries, videos and strips go.
    garment: tshirt or shorts.
    seed: world seed.
    embodiments: which embodiments fold (robot, human).
    tasks: which folds, in order.
    """

    output_dir: Path = Path("outputs/demo")
    garment: str = "tshirt"
    seed: int = 0
    embodiments: list[str] = field(default_factory=lambda: ["robot", "human"])
    tasks: list[str] = field(default_factory=lambda: list(TASKS))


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
    send_tool_home(env.world)  # the episode ends on success, with the plate still on the panel
    reopen_panels(env.world)  # show the folded garment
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


@draccus.wrap()
def _main(cfg: DemoConfig) -> None:
    results = run(cfg)
    ok = sum(r["success"] for r in results)
    print(f"{ok}/{len(results)} folds succeeded; outputs in {cfg.output_dir}")


def main() -> None:
    _main()


if __name__ == "__main__":
    main()
