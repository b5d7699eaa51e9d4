"""The options of a `FoldEnv` (`lerobot_fold/Fold-v0`): task, garment, embodiment, cameras, seeds, limits."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lerobot_fold.geometry.action import CONTROL_DT, ActionLimits
from lerobot_fold.geometry.tasks import GARMENTS, TASKS
from lerobot_fold.sim.phases import PhaseThresholds
from lerobot_fold.sim.variations import VARIATIONS
from lerobot_fold.sim.world import EMBODIMENTS
from lerobot_fold.utils.validation import require_choice

DEFAULT_CAMERA = {"robot": "workspace", "human": "demonstrator"}


@dataclass(frozen=True)
class FoldEnvOptions:
    """The options of a `FoldEnv` (the LeRobot env plugin's `FoldEnvConfig` maps onto them).
    Validated when built.

    Args:
        task: left_fold, right_fold or mid_fold (mid_fold starts from the side folds' result).
        garment: tshirt or shorts. embodiment: robot (the UR5) or human (the arm-less tool).
        seed: world seed of the first reset without a seed; randomize: vary the world by seed.
        cameras: cameras to render (default: the embodiment's own, workspace or demonstrator).
        image_width, image_height: rendered size, pixels. depth: render metric depth too.
        control_dt: seconds per action (a whole multiple of ``timestep``). max_episode_steps: truncation.
        limits: the action's safety limits. thresholds: the sub-processes' ground-truth checks.
        timestep: physics step (s). cloth_spacing: garment mesh spacing (m).
        pixels: render observations (off for fast training rollouts). oracle_state: also observe the
            simulator's graph state (``environment_state``; the labelled ablation).
        flat_keys: depth, calibration and the step index as top-level arrays (see the module docstring).
        robot_state: ``agent_pos`` also holds each camera's calibration after the proprioception, as
            the fold robots' ``observation.state`` does (`lerobot_fold.geometry.layout.robot_state_names`):
            the LeRobot env plugin's layout, so a policy trained on robot recordings runs in the env.
        success_classifier: success also needs the clothing-state classifier to accept the garment
            after the four sub-processes (Table I's rule); False: the sub-processes alone.
        classifier_model: a saved classifier for that check (None: the shipped one).
        variation: a generalisation condition of the worlds (`lerobot_fold.sim.variations`): none,
            viewpoint, colours, placement or table.
    """

    task: str = "left_fold"
    garment: str = "tshirt"
    embodiment: str = "robot"
    seed: int = 0
    randomize: bool = True
    cameras: tuple[str, ...] | None = None
    image_width: int = 320
    image_height: int = 240
    depth: bool = True
    control_dt: float = CONTROL_DT
    max_episode_steps: int = 120
    render_mode: str = "rgb_array"
    limits: ActionLimits | None = field(default_factory=ActionLimits)
    thresholds: PhaseThresholds | None = field(default_factory=PhaseThresholds)
    timestep: float = 0.005
    cloth_spacing: float = 0.03
    pixels: bool = True
    oracle_state: bool = False
    flat_keys: bool = False
    robot_state: bool = False
    success_classifier: bool = True
    classifier_model: str | None = None
    variation: str = "none"

    def __post_init__(self):
        owner = "FoldEnvOptions"
        require_choice(f"{owner}.task", self.task, TASKS)
        require_choice(f"{owner}.garment", self.garment, GARMENTS)
        require_choice(f"{owner}.embodiment", self.embodiment, EMBODIMENTS)
        require_choice(f"{owner}.render_mode", self.render_mode, ("rgb_array", None))
        require_choice(f"{owner}.variation", self.variation, VARIATIONS)
        # None stands for the defaults, as the keyword arguments of FoldEnv always allowed
        if self.limits is None:
            object.__setattr__(self, "limits", ActionLimits())
        if self.thresholds is None:
            object.__setattr__(self, "thresholds", PhaseThresholds())
        if self.seed < 0:
            raise ValueError(f"{owner}.seed={self.seed} must be >= 0")
        object.__setattr__(self, "seed", int(self.seed))
        if self.cameras is not None:
            object.__setattr__(self, "cameras", tuple(self.cameras))  # names are checked by the world
        if (
            not (self.timestep > 0 and np.isfinite(self.control_dt))
            or self.control_dt < self.timestep
            or abs(self.control_dt / self.timestep - round(self.control_dt / self.timestep)) > 1e-6
        ):
            raise ValueError(
                f"{owner}.control_dt={self.control_dt} must be a whole multiple of "
                f"timestep={self.timestep} (> 0)"
            )
        if self.max_episode_steps < 1:
            raise ValueError(f"{owner}.max_episode_steps={self.max_episode_steps} must be >= 1")
