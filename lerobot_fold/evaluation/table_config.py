"""`lerobot-fold-table`'s configuration: the table's folds, methods and reference rows, how each cell is
trained and scored, and where the results go."""

from dataclasses import dataclass, field
from pathlib import Path

from lerobot_fold.evaluation.table import REFERENCES, TRAINED_REFERENCES
from lerobot_fold.geometry.tasks import GARMENTS, TASKS
from lerobot_fold.sim.variations import VARIATIONS
from lerobot_fold.utils.validation import require_at_least, require_choice

# Table I's methods and the training cost each is: refined STG is Eq. (1) with the flags F; pure STG keeps
# every edge (F = 1); TCN compares camera frames in the time-contrastive embedding shipped for the fold.
METHOD_COST = {"refined_stg": "graph", "stg": "stg", "tcn": "tcn"}
# The reference rows trained like a method's cell, and their cost: the same protocol, its cost from
# simulator state.
REFERENCE_COST = {"oracle": "oracle_video"}
TRAINING_COST = METHOD_COST | REFERENCE_COST
DEFAULT_RECIPES = {
    "left_fold": "configs/train/left_fold_graph_video.json",
    "right_fold": "configs/train/right_fold_graph_approach_rotation.json",
    "mid_fold": "configs/train/mid_fold_graph_board.json",
}
BACKENDS = ("local", "ray")  # cells one after another, or as Ray tasks (`table_backends`)


@dataclass
class TableConfig:
    """Args:
    output_dir: one folder per cell (<method>/<fold>/); a rerun reuses finished cells, resumes training.
    folds, methods: the table's sub-tables (at least one) and columns (refined_stg, stg, tcn; [] with
        --references for a table of reference rows alone).
    recipes: the lerobot-fold-train config of each fold, the same for every method but its cost.
    shipped: score the policy shipped under policies/pretrained/<method>/<fold> where there is one.
    retrain: methods (or the oracle reference) trained here even where --shipped finds a shipped policy
        for them.
    garment: the garment of every cell's worlds (tshirt; shorts: trained cells learn the shorts, shipped
        T-shirt policies are scored on them).
    variation: the held-out worlds' generalisation condition (none, viewpoint, colours, placement, table;
        `lerobot_fold.sim.variations`): cells are trained as usual and scored in those worlds.
    references: the reference rows scored beside the methods (hold, replay, expert, and oracle: trained like a
        method's cell, or shipped); [] for none.
    replay_executions: the expert's robot executions (seeds 0, 1, ...) the replay reference averages.
    iterations: each trained cell's PILQR iterations (None: the recipe's budget); shipped cells are only
        scored.
    eval_episodes, eval_seed: lerobot-eval's held-out seeds eval_seed, eval_seed + 1, ...
    backend: local (cells one after another) or ray (each cell a Ray task of CPUS_PER_CELL CPUs).
    ray_address: an existing Ray cluster (auto, host:port); None starts a local one.
    results_path, report_path, images_dir: the results file, the Markdown report and its plots. The run's
        cells and reference rows are merged into the results file (those of the same fold, method or
        reference and settings replaced, the others kept); a run that fails leaves it as it was.
    quick: one iteration of three rollouts and one evaluation episode per cell (a test).
    report_only: run nothing: write the results and the report from the cells and reference rows already
        finished in output_dir (a cell not finished reads "not run").
    reuse_results: a cell or reference row recorded in results_path with the settings asked for counts as
        finished: it is written into its folder of output_dir and not run again.
    """

    output_dir: Path = Path("outputs/table1")
    folds: list[str] = field(default_factory=lambda: list(TASKS))
    methods: list[str] = field(default_factory=lambda: list(METHOD_COST))
    recipes: dict[str, str] = field(default_factory=lambda: dict(DEFAULT_RECIPES))
    shipped: bool = False
    retrain: list[str] = field(default_factory=list)
    garment: str = "tshirt"
    variation: str = "none"
    references: list[str] = field(default_factory=lambda: [*REFERENCES, *TRAINED_REFERENCES])
    replay_executions: int = 8
    iterations: int | None = None
    eval_episodes: int = 8
    eval_seed: int = 1000
    backend: str = "local"
    ray_address: str | None = None
    results_path: Path = Path("results/table1.json")
    report_path: Path = Path("docs/results.md")
    images_dir: Path = Path("docs/images")
    quick: bool = False
    report_only: bool = False
    reuse_results: bool = False

    def __post_init__(self):
        if not self.folds:
            raise ValueError(f"--folds={self.folds} names no fold: give at least one of {', '.join(TASKS)}")
        if not self.methods and not self.references:
            raise ValueError(
                f"--methods={self.methods} and --references={self.references} leave the table without a "
                f"column: give a method ({', '.join(METHOD_COST)}) or a reference row"
            )
        for fold in self.folds:
            require_choice("--folds", fold, TASKS)
            if fold not in self.recipes:
                raise ValueError(f"--recipes has no config for {fold} (it has {sorted(self.recipes)})")
        for method in self.methods:
            require_choice("--methods", method, tuple(METHOD_COST))
        for method in self.retrain:
            require_choice("--retrain", method, tuple(TRAINING_COST))
        require_choice("--garment", self.garment, GARMENTS)
        require_choice("--variation", self.variation, VARIATIONS)
        for name in self.references:
            require_choice("--references", name, (*REFERENCES, *TRAINED_REFERENCES))
        require_at_least("TableConfig", 1, replay_executions=self.replay_executions)
        require_choice("--backend", self.backend, BACKENDS)
        require_at_least("TableConfig", 1, eval_episodes=self.eval_episodes)
        if self.iterations is not None:
            require_at_least("TableConfig", 1, iterations=self.iterations)
        if self.quick:
            self.iterations, self.eval_episodes, self.replay_executions = 1, 1, 1
