"""`lerobot-fold-train`'s settings (`FoldTrainConfig`): the fold, its demonstration, cost, initial
controller, protocol and PILQR's trainer."""

from dataclasses import dataclass, field
from pathlib import Path

from lerobot.robots import RobotConfig

from lerobot_fold.geometry.action import ACTION_FRAMES
from lerobot_fold.geometry.tasks import GARMENTS, TASKS
from lerobot_fold.learn.fold_task import INITS, OracleCostWeights
from lerobot_fold.learn.graph_cost import GraphCostWeights
from lerobot_fold.learn.imitation import GRAPH_INITS
from lerobot_fold.learn.tcn_task import TcnCostWeights
from lerobot_fold.pilqr.algorithm import PILQRConfig
from lerobot_fold.pilqr.ray_backend import BACKENDS
from lerobot_fold.pilqr.rollout_dataset import RolloutsConfig
from lerobot_fold.sim.variations import VARIATIONS
from lerobot_fold.utils.validation import require_choice
from lerobot_policy_stg_pilqr.configuration_stg_pilqr import COSTS


@dataclass
class DemoArgs:
    """Args:
    repo_id: the demonstration dataset's id.
    root: its folder (recorded with lerobot-record --robot.type=fold_demonstrator, or already encoded
        by lerobot-fold-encode); None: the scripted demonstrator records one (seed ``demo_seed``).
    episode: the episode that is the demonstration.
    check: judge the recording (or its encoded copy) before learning from it
        (`lerobot_fold.learn.demo_check`): one that did not complete its fold is refused; one whose
        last frame cannot be judged (a panel still turned over, no depth) is named in a warning.
    """

    repo_id: str = "local/fold_demo"
    root: Path | None = None
    episode: int = 0
    check: bool = True


@dataclass
class FoldTrainConfig:
    """Args:
    task: left_fold, right_fold or mid_fold.
    garment: tshirt or shorts.
    cost: graph (refined Eq. 1 from pixels), stg (pure STG), tcn (the TCN baseline), oracle_video (Table
        I's oracle-cost reference: the video protocol of the three, its cost from simulator state,
        `lerobot_fold.learn.oracle_task`) or oracle (the simulator-state bench: its state, start
        and reference from the simulator).
    demo: the demonstration (graph, stg, tcn and oracle_video costs).
    init: the initial controller: hold (K = 0, k = 0: the home pose, with exploration noise), video
        (k_t follows the plate path perceived in the demonstration video, mapped into the robot's
        frame through the board its camera sees at the start; graph, stg) or oracle (the scripted
        demonstrator's own delta poses from the simulator; the oracle ablation only). Default: hold
        for graph and stg, oracle for oracle.
    horizon: the controller's T (default: the demonstration's length with its lead-out; the oracle's
        is its own).
    lead_out: the demonstration's frames after the marker's last sighting become the robot's return
        to its start, costed (graph and stg; `DemoGraph.with_lead_out`); false: they cost nothing.
    approach_anchors: the refined flags also keep the anchor edges (plate to the folded panel's free
        edge) on every frame before that panel first moves in the video (graph;
        `DemoGraph.with_approach_anchors`); false: the online rule alone.
    action_frame: where the controller's delta poses are: base (the robot's base frame, as the env takes
        them) or board (the board the robot's camera perceives at each episode's first frame; the policy
        sends the same motion in the base frame; graph, stg, tcn and oracle_video costs). auto: board
        where the demonstration's plate allows it (`learn.imitation.chosen_action_frame`: not a half turn
        against the board), else base; the oracle ablation's is base.
    variation: the training worlds' generalisation condition (`lerobot_fold.sim.variations`; graph, stg,
        tcn and oracle_video costs): none, or e.g. table (the work table up to 3 cm higher or lower).
    init_std_position: initial exploration std of the position deltas (m per step).
    init_std_orientation: initial std of the quaternion deltas (per step).
    demo_seed: world seed of the scripted demonstration (oracle; oracle_video replays its world, checked
        against the video; and the recorded one without --demo.root).
    iterations, rollouts_per_iteration, num_envs, parallel, seed, logger: the trainer's (num_envs,
        default 2: on a robot, the simulated workspace's envs per round whose worlds and noise its
        rollouts take, one after another; the same flags give the same rollouts on ``ur5_sim``).
    robot: train on a robot through the LeRobot Robot API (``--robot.type=ur5_sim`` or ``ur5`` with its
        flags): the rollouts are its, one at a time, the cost from its own camera (graph, stg, tcn);
        None: the simulated workspace (`FoldEnv`).
    reset_time_s: on a robot that cannot lay the garment out itself (the real ur5), the seconds the
        operator gets between two rollouts; None: until Enter is pressed.
    resume: continue the run in output_dir with the settings recorded in its train_config.json; a
        resume may give other values only to iterations (to train longer), patience, keep, logger,
        parallel, backend, ray_address, ray_workers and rollouts.* (`RESUME_MAY_CHANGE`), another value
        of any other setting is refused, naming it.
    rollouts: every training rollout as an episode of the LeRobot dataset output_dir/rollouts
        (``--rollouts.enabled``, ``--rollouts.video``: with the robot camera's frames).
    backend: local (this machine) or ray (each iteration's rounds of num_envs rollouts on Ray actors;
        the same rollouts); ray_address: an existing cluster (None: a local one); ray_workers: actors
        (None: one per round).
    world_pool: 0: every training rollout a fresh seeded world; N (a multiple of num_envs): the same N
        worlds every iteration, fresh noise (GPS-style conditions; the mid fold's resets are dear: each
        new world's start is the expert's left and right folds, cached per world).
    keep: the controller saved as the policy: last (after the last update) or lowest_cost (the one whose
        own training rollouts cost least on average: the learner's measure, no held-out world's).
    patience: stop before ``iterations`` once this many iterations in a row sampled no lower mean cost
        than the lowest so far (None: every iteration); ``iterations`` is then the budget.
    output_dir: checkpoints, logs, and the policy in output_dir/pretrained_model.
    weights: the oracle costs'; graph_weights: the graph costs'; tcn_weights: the TCN cost's.
    tcn_model: the TCN (a `lerobot-fold-tcn train` folder; None: the one shipped for the fold).
    """

    task: str = "left_fold"
    garment: str = "tshirt"
    cost: str = "graph"
    demo: DemoArgs = field(default_factory=DemoArgs)
    init: str | None = None
    horizon: int | None = None
    lead_out: bool = True
    approach_anchors: bool = False
    action_frame: str = "base"
    variation: str = "none"
    init_std_position: float = 0.003
    init_std_orientation: float = 0.003
    demo_seed: int = 0
    iterations: int = 10
    rollouts_per_iteration: int = 10
    num_envs: int | None = None
    parallel: bool = True
    seed: int = 0
    logger: str = "csv"
    resume: bool = False
    rollouts: RolloutsConfig = field(default_factory=RolloutsConfig)
    backend: str = "local"
    ray_address: str | None = None
    ray_workers: int | None = None
    world_pool: int = 0
    keep: str = "last"
    patience: int | None = None
    output_dir: Path = Path("outputs/train/stg_pilqr")
    weights: OracleCostWeights = field(default_factory=OracleCostWeights)
    graph_weights: GraphCostWeights = field(default_factory=GraphCostWeights)
    tcn_weights: TcnCostWeights = field(default_factory=TcnCostWeights)
    tcn_model: Path | None = None
    pilqr: PILQRConfig = field(default_factory=lambda: PILQRConfig(damping=10.0, pi2_kl_step=1.0))
    robot: RobotConfig | None = None
    reset_time_s: float | None = None

    def __post_init__(self):
        if self.num_envs is None:
            self.num_envs = 2
        self._check_robot()
        require_choice("--task", self.task, TASKS)
        require_choice("--garment", self.garment, GARMENTS)
        require_choice("--cost", self.cost, COSTS)
        require_choice("--backend", self.backend, BACKENDS)
        require_choice("--action_frame", self.action_frame, (*ACTION_FRAMES, "auto"))
        if self.action_frame == "board" and self.cost == "oracle":
            raise ValueError(
                "--action_frame=board belongs to the video protocol (graph, stg, tcn, oracle_video): the "
                "oracle ablation's policy perceives no board"
            )
        require_choice("--variation", self.variation, VARIATIONS)
        if self.variation != "none" and self.cost == "oracle":
            raise ValueError(
                "--variation belongs to the video protocol (graph, stg, tcn, oracle_video): the "
                "oracle ablation trains in the nominal worlds"
            )
        if self.ray_workers is not None and self.ray_workers < 1:
            raise ValueError(f"--ray_workers={self.ray_workers} must be >= 1")
        self._check_protocol()
        if self.world_pool < 0 or self.world_pool % min(self.num_envs, self.rollouts_per_iteration):
            raise ValueError(
                f"--world_pool={self.world_pool} must be 0 or a positive multiple of --num_envs="
                f"{self.num_envs}"
            )
        if self.init is None:
            self.init = "oracle" if self.cost == "oracle" else "hold"
        if self.tcn_model is not None and self.cost != "tcn":
            raise ValueError(f"--tcn_model belongs to --cost=tcn, not --cost={self.cost}")
        require_choice(
            f"--init (with --cost={self.cost})", self.init, INITS if self.cost == "oracle" else GRAPH_INITS
        )
        if self.horizon is not None and self.horizon < 2:
            raise ValueError(f"--horizon={self.horizon} must be >= 2")
        if self.cost == "oracle" and (self.horizon is not None or self.demo.root is not None):
            raise ValueError(
                "--horizon and --demo.root belong to the graph costs: --cost=oracle compares "
                "with the scripted demonstrator's own run (seed --demo_seed) over its own "
                "length"
            )
        if self.init_std_position <= 0 or self.init_std_orientation <= 0:
            raise ValueError("--init_std_position and --init_std_orientation must be > 0")

    def _check_robot(self) -> None:
        """A robot learns from its own camera on the video protocol, one rollout at a time."""
        if self.robot is None:
            if self.reset_time_s is not None:
                raise ValueError("--reset_time_s belongs to training on a robot (--robot.type=...)")
            return
        if self.cost in ("oracle", "oracle_video"):
            raise ValueError(
                f"--cost={self.cost} reads simulator state, which a robot does not have: train on a "
                "robot with --cost=graph, stg or tcn"
            )
        if self.variation != "none":
            raise ValueError("--variation sets the simulated worlds: a robot's world is its own")
        if self.backend != "local" or self.world_pool:
            raise ValueError(
                f"a robot samples its rollouts one at a time on this machine, each in the world laid "
                f"out for it: --backend=local, --world_pool=0 (got {self.backend}, {self.world_pool})"
            )
        for name in ("task", "garment"):
            given = getattr(self.robot, name, None)
            if given is not None and given != getattr(self, name):
                raise ValueError(
                    f"--robot.{name}={given} but --{name}={getattr(self, name)}: the simulated bench "
                    f"must be set up for the fold it learns (--robot.{name}={getattr(self, name)})"
                )
        if self.reset_time_s is not None and self.reset_time_s < 0:
            raise ValueError(f"--reset_time_s={self.reset_time_s} must be >= 0")

    def _check_protocol(self) -> None:
        """The counts of the training protocol and the output folder."""
        for flag, value, low in (
            ("--iterations", self.iterations, 1),
            ("--rollouts_per_iteration", self.rollouts_per_iteration, 2),  # a fit needs two rollouts
            ("--num_envs", self.num_envs, 1),
        ):
            if value < low:
                raise ValueError(f"{flag}={value} must be >= {low}")
        out = Path(self.output_dir)
        if out.exists() and not out.is_dir():
            raise ValueError(
                f"--output_dir={out} is a file: give a folder (it holds the checkpoints, logs and the policy)"
            )
