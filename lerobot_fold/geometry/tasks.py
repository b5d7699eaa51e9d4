"""The fold tasks, the panel each one flips, the sub-processes a fold is scored by (Table I), the garments."""

# In the order a garment is folded.
TASKS = ("left_fold", "right_fold", "mid_fold")
# Which hinged panel of the board (`lerobot_fold.geometry.board.hinges`) each task flips.
TASK_PANEL = {"left_fold": "left", "right_fold": "right", "mid_fold": "bottom"}
# The paper's four sub-processes of a fold, in order (Sec. IV-C, Table I).
PHASES = ("approaching", "lifting", "rotating", "pushing")
# The garments the bench folds (their cloth models are `lerobot_fold.sim.garments`).
GARMENTS = ("tshirt", "shorts")
# The task string a recorded episode carries (LeRobot's ``task``), per fold.
TASK_DESCRIPTIONS = {
    "left_fold": "Fold the left side of the garment over the middle with the folding board.",
    "right_fold": "Fold the right side of the garment over the middle with the folding board.",
    "mid_fold": "Fold the bottom of the garment up over the middle with the folding board.",
}
# How a task string names each garment (a description says "the garment" when it names none).
GARMENT_PHRASES = {"tshirt": "the T-shirt", "shorts": "the shorts"}


def task_description(task: str, garment: str | None = None) -> str:
    """The task string of ``task`` (`TASK_DESCRIPTIONS`), naming ``garment`` when one is given: the
    string the simulated recorders and env write, so that a recording says which garment it folds."""
    text = TASK_DESCRIPTIONS[task]
    return text if garment is None else text.replace("the garment", GARMENT_PHRASES[garment])
