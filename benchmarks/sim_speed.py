"""Simulation and rendering speed of the folding world on one core.

Prints simulated seconds per wall second for an expert left fold of the T-shirt (physics only, the
UR5 driven by IK at 10 Hz; then the demonstrator's tool) against real time, and render
milliseconds per frame (RGB, RGB + depth) at 320x240 and 640x480 against the 33 ms of a 30 fps
camera.

    OMP_NUM_THREADS=1 taskset -c 0 .venv/bin/python benchmarks/sim_speed.py
"""

import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import lerobot_fold  # noqa: E402,F401
from lerobot_fold.sim.expert import plan_fold  # noqa: E402
from lerobot_fold.sim.expert_steps import run_expert_fold  # noqa: E402
from lerobot_fold.sim.world import HOME_IN_BOARD, FoldWorld, WorldConfig  # noqa: E402


def physics_speed(world: FoldWorld) -> float:
    """Simulated seconds per wall second over one expert left fold."""
    sim = plan_fold("left_fold", HOME_IN_BOARD, world.board, world.tool).duration
    start = time.perf_counter()
    run_expert_fold(world, "left_fold")
    return sim / (time.perf_counter() - start)


def render_ms(world: FoldWorld, width: int, height: int, depth: bool, repeats: int = 30) -> float:
    world.render("workspace", depth=depth, width=width, height=height)  # warm-up
    start = time.perf_counter()
    for _ in range(repeats):
        world.render("workspace", depth=depth, width=width, height=height)
    return (time.perf_counter() - start) / repeats * 1000


def main() -> None:
    world = FoldWorld(WorldConfig(seed=0))
    nv = world.model.flex_vertnum[world.garment_flex]
    cloth = physics_speed(world)
    print(
        f"physics, T-shirt ({nv} cloth vertices), expert left fold: {cloth:.2f} sim s / wall s "
        f"= {cloth:.2f}x real time"
    )
    human = physics_speed(FoldWorld(WorldConfig(seed=0, embodiment="human")))
    print(
        f"physics, T-shirt, demonstrator's hand-held tool:            {human:.2f} sim s / wall s "
        f"= {human:.2f}x real time"
    )
    for w, h in ((320, 240), (640, 480)):
        rgb = render_ms(world, w, h, depth=False)
        both = render_ms(world, w, h, depth=True)
        print(
            f"render {w}x{h}: RGB {rgb:.1f} ms, RGB+depth {both:.1f} ms per frame "
            f"({33.3 / both:.1f}x the 33 ms budget of a 30 fps camera)"
        )
    world.close()


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
