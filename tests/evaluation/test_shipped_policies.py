"""The learned refined-STG policies shipped under policies/pretrained/refined_stg/<fold>: LeRobot
pretrained folders that read pixels through their `stg_encoder` step, and fold in `lerobot-eval`; the
baselines' (pure STG, TCN) beside them, each from the same recipe and budget."""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = ROOT / ".venv" / "bin"
SHIPPED = ROOT / "policies" / "pretrained" / "refined_stg"


def _shipped(method: str, kind: str = "pretrained") -> list[str]:
    folder = ROOT / "policies" / kind / method
    return sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.exists() else []


FOLDS = _shipped("refined_stg")


def _eval_one_episode(policy: Path, fold: str, seed: int, tmp_path: Path, *flags: str) -> dict:
    """The issue's `lerobot-eval` command for one episode of ``seed``: its metrics (successes,
    max_rewards)."""
    env = dict(os.environ, HF_HUB_OFFLINE="1", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    ev = subprocess.run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={policy}",
            "--env.type=fold",
            f"--env.task={fold}",
            *flags,
            "--eval.n_episodes=1",
            f"--seed={seed}",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        env=env,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert ev.returncode == 0, ev.stderr[-3000:]
    return json.loads((tmp_path / "eval" / "eval_info.json").read_text())["per_task"][0]["metrics"]


def test_every_fold_is_shipped_with_both_baselines_beside_it():
    assert set(FOLDS) == {"left_fold", "right_fold", "mid_fold"}
    assert set(_shipped("stg")) == set(_shipped("tcn")) == set(FOLDS)


@pytest.mark.parametrize("fold", FOLDS)
def test_a_shipped_policy_loads_and_reads_pixels(fold):
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_policy_stg_pilqr import StgPilqrConfig, StgPilqrPolicy

    path = SHIPPED / fold
    cfg = StgPilqrConfig.from_pretrained(path)
    assert cfg.task == fold and cfg.graph_source == "perception" and cfg.device == "cpu"
    policy = StgPilqrPolicy.from_pretrained(path)
    assert policy.K.shape[0] == cfg.horizon
    pre, _ = make_pre_post_processors(cfg, pretrained_path=str(path))
    assert any(type(step).__name__ == "StgEncoderProcessorStep" for step in pre.steps)
    card = json.loads((path / "train_summary.json").read_text())
    assert card["task"] == fold and card["cost"] == "graph" and card["rollouts_used"] <= 200
    assert cfg.action_frame == card.get("action_frame", "base")  # the frame it was trained in


@pytest.mark.slow
@pytest.mark.parametrize("fold", FOLDS)
def test_a_shipped_fold_folds_a_held_out_seed(fold, tmp_path):
    """The issue's command, one episode: the board placed by held-out seed 1000, pixels only."""
    metrics = _eval_one_episode(SHIPPED / fold, fold, 1000, tmp_path)
    assert metrics["successes"] == [True]
    assert metrics["max_rewards"] == [1.0]  # all four sub-processes


def _baseline_beside_refined(method: str, fold: str, kind: str = "pretrained") -> tuple[dict, dict]:
    """The training cards of the ``method`` baseline's shipped ``fold`` policy and of the refined one,
    once the baseline loads as a pixel-reading policy of that fold."""
    from lerobot_policy_stg_pilqr import StgPilqrConfig, StgPilqrPolicy

    path = ROOT / "policies" / kind / method / fold
    cfg = StgPilqrConfig.from_pretrained(path)
    assert cfg.task == fold and cfg.graph_source == "perception"
    assert StgPilqrPolicy.from_pretrained(path).K.shape[0] == cfg.horizon
    card = json.loads((path / "train_summary.json").read_text())
    refined = json.loads((SHIPPED / fold / "train_summary.json").read_text())
    assert card["rollouts_used"] == refined["rollouts_used"] and card["init"] == refined["init"]
    frame = refined.get("action_frame", "base")  # the same recipe: the same frame of the controller
    assert card.get("action_frame", "base") == cfg.action_frame == frame
    return card, refined


@pytest.mark.parametrize("fold", _shipped("stg"))
def test_the_pure_stg_baseline_ships_beside_the_refined_policies(fold):
    """Table I's STG column (docs/results.md): each fold's, trained with the refined run's recipe and
    budget, its cost every edge of the graph (--cost=stg)."""
    card, refined = _baseline_beside_refined("stg", fold)
    assert card["cost"] == "stg" and refined["cost"] == "graph"


@pytest.mark.parametrize("fold", _shipped("tcn"))
def test_the_tcn_baseline_ships_beside_the_refined_policies_with_the_tcn_it_learned_from(fold):
    """Table I's TCN column: the refined run's recipe and budget, its cost the TCN reward (--cost=tcn)
    under the TCN weights shipped for the fold."""
    from lerobot_fold.baselines.tcn import load_tcn, shipped_tcn

    card, refined = _baseline_beside_refined("tcn", fold)
    assert card["cost"] == "tcn" and card["horizon"] == refined["horizon"]
    assert (ROOT / card["tcn_model"]).resolve() == shipped_tcn(fold).resolve()
    assert load_tcn(shipped_tcn(fold)).config.embedding_dim == 32  # the paper's


@pytest.mark.parametrize("fold", _shipped("oracle", "ablations"))
def test_the_oracle_cost_reference_ships_beside_the_refined_policies(fold):
    """Table I's oracle-cost row: the refined run's recipe and budget, its training cost from simulator
    state (--cost=oracle_video); the policy itself reads pixels like the methods'. Its demonstration was
    recorded anew from the same seed, so its horizon is that recording's (docs/results.md: the mid fold's
    came out 5 frames shorter than the methods')."""
    card, _ = _baseline_beside_refined("oracle", fold, "ablations")
    assert card["cost"] == "oracle_video" and card["init"] == "video"
    assert card["horizon"] > card["demo_last_sighting"]  # the lead-out's return follows the last sighting


def test_every_shipped_oracle_policy_has_a_fold_with_a_refined_one():
    assert set(_shipped("oracle", "ablations")) == set(FOLDS)


def test_no_policy_under_pretrained_learned_from_simulator_state():
    """policies/pretrained holds what learned from the video alone; the oracle ablation ships elsewhere."""
    configs = sorted((ROOT / "policies" / "pretrained").rglob("config.json"))
    assert len(configs) >= 9
    for path in configs:
        cfg = json.loads(path.read_text())
        assert (
            "oracle" not in (cfg.get("cost"), cfg.get("graph_source")) and cfg.get("cost") != "oracle_video"
        ), path


TABLE_TRAINED = ROOT / "policies" / "pretrained" / "refined_stg_table"
TABLE_FOLDS = _shipped("refined_stg_table")


def _table_recipe(fold: str) -> Path:
    """The fold's recipe learned under `--variation=table`: its Table I recipe's file with ``_table``."""
    from lerobot_fold.cli.table import DEFAULT_RECIPES

    nominal = ROOT / DEFAULT_RECIPES[fold]
    return nominal.with_name(f"{nominal.stem}_table.json")


def test_every_fold_is_shipped_learned_on_tables_of_varying_height():
    assert set(TABLE_FOLDS) == set(FOLDS)


@pytest.mark.parametrize("fold", FOLDS)
def test_a_table_recipe_is_its_folds_recipe_with_the_variation(fold):
    from lerobot_fold.cli.table import DEFAULT_RECIPES

    nominal = json.loads((ROOT / DEFAULT_RECIPES[fold]).read_text())
    table = json.loads(_table_recipe(fold).read_text())
    assert table.pop("variation") == "table" and "variation" not in nominal
    assert table.pop("output_dir") != nominal.pop("output_dir")
    assert table == nominal


@pytest.mark.parametrize("fold", TABLE_FOLDS)
def test_a_fold_learned_on_tables_of_varying_height_ships_with_its_recipe(fold):
    from lerobot_policy_stg_pilqr import StgPilqrConfig, StgPilqrPolicy

    path = TABLE_TRAINED / fold
    cfg = StgPilqrConfig.from_pretrained(path)
    assert cfg.task == fold and cfg.graph_source == "perception" and cfg.cost == "graph"
    assert StgPilqrPolicy.from_pretrained(path).K.shape[0] == cfg.horizon
    card = json.loads((path / "train_summary.json").read_text())
    recipe = json.loads(_table_recipe(fold).read_text())
    assert card["task"] == recipe["task"] == fold
    assert card["variation"] == recipe["variation"] == "table" and card["rollouts_used"] <= 200
    assert card["iterations"] == recipe["iterations"] and card["init"] == recipe["init"]
    assert cfg.action_frame == card["action_frame"] == recipe.get("action_frame", "base")


@pytest.mark.slow
@pytest.mark.parametrize("fold", TABLE_FOLDS)
def test_a_fold_learned_on_tables_of_varying_height_folds_the_lowest_held_out_table(fold, tmp_path):
    """Held-out seed 1004 puts the table 3.0 cm low, where the left and right policies learned at one
    height miss the approach."""
    from lerobot_fold.sim.variations import apply_variation
    from lerobot_fold.sim.world import sample_randomization

    assert apply_variation(sample_randomization(1004), "table", 1004).table_height < -0.029
    metrics = _eval_one_episode(TABLE_TRAINED / fold, fold, 1004, tmp_path, "--env.variation=table")
    assert metrics["successes"] == [True] and metrics["max_rewards"] == [1.0]
