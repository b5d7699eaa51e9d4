"""The fold registry: one `FoldSpec` per task (the panel it flips, the garment it starts from, what a
wrong execution does instead, its demonstration's default seed, its task string), the sub-processes a
fold is scored by (Table I) and the garments. A new fold is a new entry in `FOLDS` (and its test)."""

from dataclasses import dataclass


@dataclass(frozen=True)
class FoldSpec:
    """What makes a fold.

    Args:
        task: its name (``--task``, ``--env.task``).
        panel: the hinged panel of the board it flips (`lerobot_fold.geometry.board.hinges`).
        description: the task string a recorded episode carries (LeRobot's ``task``); "the garment" is
            replaced by the garment's phrase (`task_description`).
        after: the folds done, in order, before its episode starts: it starts from the garment they
            leave, each panel laid open again after its fold (`sim.mid_fold_start`); () for a flat garment.
        wrong_fold: the fold a wrong execution does instead (another panel flipped: the imitations of
            Fig. 4(e), `sim.imitations`, and the clothing-state classifier's wrong states,
            `renders.clothing_states`).
        demo_seed: the seed of the demonstration `lerobot-fold-demo` records by default (one the
            scripted demonstrator folds under the spread of another CPU, tests/sim/test_expert.py).
    """

    task: str
    panel: str
    description: str
    after: tuple[str, ...]
    wrong_fold: str
    demo_seed: int


# In the order a garment is folded.
FOLDS = {
    spec.task: spec
    for spec in (
        FoldSpec(
            "left_fold",
            "left",
            "Fold the left side of the garment over the middle with the folding board.",
            after=(),
            wrong_fold="right_fold",
            demo_seed=0,
        ),
        FoldSpec(
            "right_fold",
            "right",
            "Fold the right side of the garment over the middle with the folding board.",
            after=(),
            wrong_fold="left_fold",
            demo_seed=0,
        ),
        FoldSpec(
            "mid_fold",
            "bottom",
            "Fold the bottom of the garment up over the middle with the folding board.",
            after=("left_fold", "right_fold"),
            wrong_fold="left_fold",
            demo_seed=3,
        ),
    )
}
TASKS = tuple(FOLDS)
# Which hinged panel each task flips, and the task string of each (views of `FOLDS`).
TASK_PANEL = {task: spec.panel for task, spec in FOLDS.items()}
TASK_DESCRIPTIONS = {task: spec.description for task, spec in FOLDS.items()}
# The paper's four sub-processes of a fold, in order (Sec. IV-C, Table I).
PHASES = ("approaching", "lifting", "rotating", "pushing")
# The garments the bench folds (their cloth models are `lerobot_fold.sim.garments`).
GARMENTS = ("tshirt", "shorts")
# How a task string names each garment (a description says "the garment" when it names none).
GARMENT_PHRASES = {"tshirt": "the T-shirt", "shorts": "the shorts"}


def task_description(task: str, garment: str | None = None) -> str:
    """The task string of ``task`` (`TASK_DESCRIPTIONS`), naming ``garment`` when one is given: the
    string the simulated recorders and env write, so that a recording says which garment it folds."""
    text = TASK_DESCRIPTIONS[task]
    return text if garment is None else text.replace("the garment", GARMENT_PHRASES[garment])
