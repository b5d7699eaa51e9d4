"""Drive a `FoldWorld` through the scripted expert's plan, one control step at a time.

The one loop that runs the expert on a world directly (no env, no observations): ground truth for
perception checks, the classifier's and the descriptor's rendered data, the mid fold's start state.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from lerobot_fold.sim.expert import expert_params, plan_fold
from lerobot_fold.sim.world import FoldWorld


def expert_fold_steps(world: FoldWorld, task: str, control_dt: float = 0.1) -> Iterator[tuple[int, str]]:
    """Run the expert's ``task`` on ``world``, yielding (step index, phase) after each step.

    The plan starts at the home pose (`FoldWorld.home_in_board`) whatever the world's state, as the
    expert's does.

    Step k commands the plan's pose at ``k * control_dt`` seconds; stopping the iteration stops the fold.
    """
    plan = plan_fold(
        task, world.home_in_board, world.board, world.tool, expert_params(world.config.embodiment)
    )
    n = int(round(control_dt / world.model.opt.timestep))
    for k in range(1, int(np.ceil(plan.duration / control_dt)) + 1):
        world.set_plate_target(world.board_pose @ plan.pose_at(k * control_dt))
        world.step(n)
        yield k, plan.phase_at(k * control_dt)


def run_expert_fold(world: FoldWorld, task: str, control_dt: float = 0.1) -> None:
    """Run the expert's whole ``task`` on ``world`` from its current state."""
    for _ in expert_fold_steps(world, task, control_dt):
        pass
