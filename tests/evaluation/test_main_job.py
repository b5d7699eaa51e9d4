"""The main job (`lerobot-fold-demo`): the paper's pipeline end to end, and its report's counts."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lerobot_fold.cli.demo import ONE_RECIPE, DemoConfig
from lerobot_fold.evaluation.main_job_report import table_counts

BIN = Path(sys.executable).parent


def test_table_counts_read_the_sub_processes_from_max_reward():
    # lerobot-eval 0.6's eval_info.json layout, two tasks' episodes
    info = {
        "per_task": [
            {
                "task_group": "fold",
                "task_id": 0,
                "metrics": {"max_rewards": [0.0, 0.25, 1.0], "successes": [False, False, True]},
            },
            {
                "task_group": "fold",
                "task_id": 1,
                "metrics": {"max_rewards": [0.75, 1.0], "successes": [False, False]},
            },
        ],
        "overall": {},
    }
    counts = table_counts(info, first_seed=1000)
    assert counts == {
        "episodes": 5,
        "approaching": 4,
        "lifting": 3,
        "rotating": 3,
        "pushing": 2,
        "success": 1,
        "sub_processes": [0, 1, 4, 3, 4],
        "seeds": [1000, 1001, 1002, 1003, 1004],
    }
    with pytest.raises(ValueError, match="per_task"):
        table_counts({"per_episode": []})


def test_the_main_job_learns_with_the_one_recipe_and_only_the_flags_given_override_it(tmp_path):
    recipe = json.loads(ONE_RECIPE.read_text())
    cfg = DemoConfig(task="mid_fold", garment="shorts")
    assert cfg.recipe == ONE_RECIPE and cfg.training_flags() == []  # every setting the recipe's
    assert (cfg.recipe_value("iterations"), cfg.recipe_value("rollouts_per_iteration")) == (
        recipe["iterations"],
        recipe["rollouts_per_iteration"],
    )
    given = DemoConfig(init="hold", iterations=4)
    assert given.training_flags() == [
        "--init=hold",
        "--init_std_position=0.01",
        "--init_std_orientation=0.01",
        "--iterations=4",
    ]
    assert given.recipe_value("rollouts_per_iteration") == recipe["rollouts_per_iteration"]
    other = tmp_path / "recipe.json"
    other.write_text(json.dumps({"init": "hold", "rollouts_per_iteration": 2}))
    with pytest.raises(ValueError, match="rollouts=2"):  # the recipe's own values are checked too
        DemoConfig(recipe=other)
    with pytest.raises(ValueError, match="is not a file"):
        DemoConfig(recipe=tmp_path / "missing.json")


@pytest.mark.slow
def test_main_job_quick_records_encodes_learns_evaluates_and_reports(tmp_path):
    """The whole pipeline at its smallest: a demonstration recorded by lerobot-record, encoded, PILQR with
    the refined graph cost from its video (with the lead-out home; `lerobot-fold-train --cost=graph
    --demo.root=...` on two parallel envs, as the recipe runs it), lerobot-eval of a policy that reads
    the robot's camera through stg_encoder, the report."""
    res = subprocess.run(
        [str(BIN / "lerobot-fold-demo"), f"--output_dir={tmp_path}", "--quick=true"],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert res.returncode == 0, (res.stdout[-2000:], res.stderr[-3000:])
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["rollouts_used"] == 3 and result["table"]["episodes"] == 1
    assert result["table"]["seeds"] == [1000]  # held out: training rollouts use other seeds
    info = json.loads((tmp_path / "demonstration" / "meta" / "info.json").read_text())
    assert info["robot_type"] == "fold_demonstrator" and info["total_episodes"] == 1
    encoded = json.loads((tmp_path / "demonstration_stg" / "meta" / "info.json").read_text())
    assert "observation.stg.state" in encoded["features"]
    config = json.loads((Path(result["policy_path"]) / "config.json").read_text())
    assert (config["graph_source"], config["cost"]) == ("perception", "graph")  # it reads the robot's camera
    summary = json.loads((tmp_path / "train" / "train_summary.json").read_text())
    assert summary["cost"] == "graph" and 0 < summary["demo_measured"] <= summary["demo_frames"]
    # T: the frames up to the marker's last sighting, then the lead-out home (4 cm a frame, under 80 cm)
    lead_out = summary["horizon"] - summary["demo_last_sighting"] - 1
    assert 0 < lead_out <= 20, summary
    assert np.isfinite(summary["mean_cost_per_iteration"][0]) and summary["mean_cost_per_iteration"][0] > 0
    assert (tmp_path / "report.png").stat().st_size > 20_000
    assert set(result["times_s"]) == {"record_s", "encode_s", "train_s", "eval_s"}
    rollouts = json.loads((tmp_path / "train" / "rollouts" / "meta" / "info.json").read_text())
    assert rollouts["total_episodes"] == result["rollouts_used"]  # every training rollout, once
    assert rollouts["features"]["observation.images.workspace"]["dtype"] == "video"
