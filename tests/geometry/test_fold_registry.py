"""The fold registry (`FOLDS`) and what reads it."""

import numpy as np
import pytest

from lerobot_fold.geometry.board import HINGED, BoardGeometry, hinges
from lerobot_fold.geometry.tasks import FOLDS, TASK_DESCRIPTIONS, TASK_PANEL, TASKS, task_description
from lerobot_fold.geometry.tool import ToolGeometry
from lerobot_fold.geometry.transforms import Pose


def test_every_fold_flips_its_own_panel_after_folds_that_come_before_it():
    assert TASKS == ("left_fold", "right_fold", "mid_fold")
    assert sorted(TASK_PANEL.values()) == sorted(HINGED)  # one fold per hinged panel
    for i, (task, spec) in enumerate(FOLDS.items()):
        assert spec.task == task and TASK_DESCRIPTIONS[task] == spec.description
        assert all(TASKS.index(before) < i for before in spec.after), task  # folded earlier in the order
        assert spec.wrong_fold in FOLDS and spec.wrong_fold != task
        assert "the garment" in spec.description and "the shorts" in task_description(task, "shorts")
    assert FOLDS["mid_fold"].after == ("left_fold", "right_fold") and not FOLDS["left_fold"].after


@pytest.mark.parametrize("task", TASKS)
def test_the_other_side_imitation_flips_the_specs_wrong_panel(task):
    """`sim.imitations`' other_side mistake is the expert's plan of the spec's wrong fold: its grasp lies
    at that fold's hinge, not at the task's."""
    from lerobot_fold.sim.expert import plan_fold
    from lerobot_fold.sim.imitations import mistaken_plan

    board, tool = BoardGeometry(), ToolGeometry()
    start = Pose([0.0, -0.3, 0.5], [0.0, 1.0, 0.0, 0.0])
    wrong = mistaken_plan("other_side", task, start, board, tool)
    expected = plan_fold(FOLDS[task].wrong_fold, start, board, tool)
    np.testing.assert_allclose(
        [w.pose.position for w in wrong.waypoints], [w.pose.position for w in expected.waypoints]
    )
    hinge = hinges(board)[FOLDS[FOLDS[task].wrong_fold].panel]
    own = hinges(board)[FOLDS[task].panel]
    lowest = min(wrong.waypoints, key=lambda w: w.pose.position[2]).pose.position
    assert np.linalg.norm(lowest[:2] - hinge.point[:2]) < np.linalg.norm(lowest[:2] - own.point[:2])
