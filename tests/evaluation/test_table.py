"""Table I: the paper's conditional counts, the results schema, and `lerobot-fold-table` end to end."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from lerobot_fold.evaluation.table import (
    PAPER_TABLE,
    conditional_counts,
    episodes_from_eval,
    markdown_table,
    write_results,
)

BIN = Path(sys.executable).parent


def _episode(solved: int, success: bool) -> dict:
    phases = ("approaching", "lifting", "rotating", "pushing")
    return {**{p: solved > k for k, p in enumerate(phases)}, "success": success}


def test_counts_are_conditional_as_the_paper_prints_them():
    # The paper's TCN left fold: 3 of 8 approach, 2 of those 3 lift, both rotate, 1 of 2 pushes, 1/8 summary.
    episodes = [_episode(4, True), _episode(3, False), _episode(1, False)] + [_episode(0, False)] * 5
    assert conditional_counts(episodes) == PAPER_TABLE["left_fold"]["tcn"]


def test_episodes_come_from_lerobot_evals_rewards_and_successes():
    info = {
        "per_task": [
            {"metrics": {"max_rewards": [1.0, 0.75, 0.25, 0.0], "successes": [True, False, False, False]}}
        ]
    }
    episodes = episodes_from_eval(info)
    assert [sum(e[p] for p in ("approaching", "lifting", "rotating", "pushing")) for e in episodes] == [
        4,
        3,
        1,
        0,
    ]
    assert [e["success"] for e in episodes] == [True, False, False, False]
    with pytest.raises(ValueError, match="expected per_task"):
        episodes_from_eval({"overall": {}})


def test_results_file_has_the_designs_schema_and_the_markdown_both_columns(tmp_path):
    cells = [
        {
            "fold": "left_fold",
            "method": "stg",
            "policy_path": "p",
            "rollouts_used": 30,
            "eval_args": ["--seed=1000"],
            "episodes": [_episode(4, True), _episode(2, False)],
        }
    ]
    body = json.loads(write_results(cells, tmp_path / "t.json").read_text())
    assert set(body["cells"][0]) >= {
        "fold",
        "method",
        "policy_path",
        "rollouts_used",
        "eval_args",
        "episodes",
    }
    table = markdown_table(cells, "left_fold", ["refined_stg", "stg"])
    assert "| Lifting | not run | 8/8 | 2/2 | 7/8 |" in table
    assert "| Rotating | not run | 8/8 | 1/2 | 6/7 |" in table
    assert "| Summary | not run | 7/8 | 1/2 | 5/8 |" in table
    hold = {"fold": "left_fold", "reference": "hold", "episodes": [_episode(0, False)] * 8}
    other_fold = {"fold": "right_fold", "reference": "expert", "episodes": [_episode(4, True)] * 8}
    with_refs = markdown_table(cells, "left_fold", ["stg"], [hold, other_fold])
    assert with_refs.splitlines()[0] == "| Process | STG (ours) | STG (paper) | Hold |"
    assert "| Approaching | 2/2 | 8/8 | 0/8 |" in with_refs and "| Lifting | 2/2 | 7/8 | 0/0 |" in with_refs


def test_unknown_methods_and_folds_are_refused():
    res = subprocess.run(
        [str(BIN / "lerobot-fold-table"), "--methods=[bc]"], capture_output=True, text=True, timeout=120
    )
    assert res.returncode != 0 and "--methods" in res.stderr and "refined_stg" in res.stderr


def test_shipped_cells_score_the_shipped_policy_unless_their_method_is_retrained(tmp_path, monkeypatch):
    from lerobot_fold.evaluation import table_cells
    from lerobot_fold.evaluation.table_cells import cell_specs
    from lerobot_fold.evaluation.table_config import TableConfig

    repo = tmp_path / "repo"  # the left fold's refined and pure-STG policies ship, no mid-fold one
    for method in ("refined_stg", "stg"):
        (repo / "policies" / "pretrained" / method / "left_fold").mkdir(parents=True)
        (repo / "policies" / "pretrained" / method / "left_fold" / "config.json").write_text("{}")
    (repo / "policies" / "pretrained" / "stg" / "mid_fold").mkdir()  # no config.json: not a policy
    monkeypatch.setattr(table_cells, "REPO", repo)

    def sources(**kw):
        cfg = TableConfig(
            folds=["left_fold", "mid_fold"], methods=["refined_stg", "stg"], output_dir=tmp_path, **kw
        )
        return {(s.method, s.fold): s.shipped_policy for s in cell_specs(cfg)}

    shipped = sources(shipped=True)
    assert shipped[("refined_stg", "left_fold")] == "policies/pretrained/refined_stg/left_fold"
    assert shipped[("stg", "left_fold")] == "policies/pretrained/stg/left_fold"
    assert shipped[("stg", "mid_fold")] is None  # nothing shipped: trained
    retrained = sources(shipped=True, retrain=["stg"])
    assert retrained[("refined_stg", "left_fold")] == shipped[("refined_stg", "left_fold")]
    assert retrained[("stg", "left_fold")] is None
    assert set(sources().values()) == {None}
    budgets = {
        s.shipped_policy is None: s.iterations
        for s in cell_specs(TableConfig(folds=["left_fold", "mid_fold"], shipped=True, iterations=8))
    }
    assert budgets == {True: 8, False: None}  # only trained cells carry (and are checked for) a budget
    with pytest.raises(ValueError, match="--retrain"):
        TableConfig(retrain=["bc"])


def test_a_world_condition_reaches_lerobot_eval_and_is_recorded_only_when_set(tmp_path):
    from lerobot_fold.evaluation.table_cells import cell_specs, eval_args
    from lerobot_fold.evaluation.table_config import TableConfig

    nominal = eval_args("p", "left_fold", 8, 1000)
    assert not any(a.startswith(("--env.garment", "--env.variation")) for a in nominal)
    varied = eval_args("p", "left_fold", 8, 1000, garment="shorts", variation="viewpoint")
    assert {"--env.garment=shorts", "--env.variation=viewpoint"} <= set(varied)
    (spec,) = cell_specs(
        TableConfig(folds=["left_fold"], methods=["stg"], variation="colours", output_dir=tmp_path)
    )
    assert (spec.garment, spec.variation) == ("tshirt", "colours")
    with pytest.raises(ValueError, match="--variation"):
        TableConfig(variation="fog")


@pytest.mark.slow
def test_lerobot_fold_table_quick_then_reused(tmp_path):
    """A shipped refined-STG cell (scored only), a pure-STG cell trained for one iteration although a
    pure-STG policy ships too (--retrain) and the oracle-cost reference row trained as a cell; the rerun
    reuses them all, and the recorded lerobot-eval arguments are what scored them."""
    args = [
        str(BIN / "lerobot-fold-table"),
        "--quick=true",
        "--folds=[left_fold]",
        "--methods=[refined_stg,stg]",
        "--shipped=true",
        "--retrain=[stg,oracle]",
        f"--output_dir={tmp_path / 'cells'}",
        f"--results_path={tmp_path / 'table1.json'}",
        f"--report_path={tmp_path / 'results.md'}",
        f"--images_dir={tmp_path / 'images'}",
    ]
    res = subprocess.run(args, capture_output=True, text=True, timeout=1800)
    assert res.returncode == 0, res.stderr[-3000:]
    body = json.loads((tmp_path / "table1.json").read_text())
    cells = {c["method"]: c for c in body["cells"]}
    assert cells["refined_stg"]["policy_path"] == "policies/pretrained/refined_stg/left_fold"
    assert cells["refined_stg"]["rollouts_used"] == 130
    assert cells["stg"]["rollouts_used"] == 3 and cells["stg"]["extra"]["shipped"] is False
    for c in cells.values():
        assert (
            len(c["episodes"]) == 1
            and "--seed=1000" in c["eval_args"]
            and "--env.task=left_fold" in c["eval_args"]
        )
    refs = {r["reference"]: r["episodes"] for r in body["references"]}
    assert set(refs) == {"hold", "replay", "expert", "oracle"} and all(len(e) == 1 for e in refs.values())
    oracle = next(
        r for r in body["references"] if r["reference"] == "oracle"
    )  # trained like a cell: re-runnable
    assert oracle["rollouts_used"] == 3 and "--env.task=left_fold" in oracle["eval_args"]
    assert (
        json.loads(
            (
                tmp_path / "cells" / "reference" / "oracle" / "left_fold" / "train" / "train_summary.json"
            ).read_text()
        )["cost"]
        == "oracle_video"
    )
    assert (
        not refs["hold"][0]["approaching"] and not refs["hold"][0]["success"]
    )  # standing still folds nothing
    assert refs["expert"][0]["success"]  # the scripted expert sees the board: it folds
    report = (tmp_path / "results.md").read_text()
    assert "## Left fold" in report and "| Approaching |" in report
    assert (
        "| Hold | Replay | Expert (sim. board) | Oracle cost |" in report
        and "| left_fold | Oracle cost |" in report
    )
    assert (tmp_path / "images" / "table1_success.png").stat().st_size > 5000
    mtime = (tmp_path / "cells" / "stg" / "left_fold" / "cell.json").stat().st_mtime
    replay_mtime = (tmp_path / "cells" / "reference" / "replay" / "left_fold" / "cell.json").stat().st_mtime
    again = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr[-3000:]
    assert (tmp_path / "cells" / "stg" / "left_fold" / "cell.json").stat().st_mtime == mtime
    assert (
        tmp_path / "cells" / "reference" / "replay" / "left_fold" / "cell.json"
    ).stat().st_mtime == replay_mtime
    assert json.loads((tmp_path / "table1.json").read_text())["cells"] == body["cells"]


def test_the_report_keeps_its_hand_written_notes(tmp_path):
    from lerobot_fold.evaluation.table_config import TableConfig
    from lerobot_fold.evaluation.table_report import NOTES_MARK, write_table_report

    cfg = TableConfig(
        folds=["left_fold"],
        methods=["stg"],
        report_path=tmp_path / "results.md",
        images_dir=tmp_path / "images",
    )
    cells = [
        {
            "fold": "left_fold",
            "method": "stg",
            "policy_path": "p",
            "rollouts_used": 3,
            "eval_args": ["--seed=1000"],
            "episodes": [_episode(1, False)],
            "extra": {"seconds": 60.0},
        }
    ]
    write_table_report(cfg, cells, 1.0, "lerobot-fold-table")
    report = tmp_path / "results.md"
    report.write_text(report.read_text() + NOTES_MARK + "\nwhy the mid fold is open\n")
    write_table_report(cfg, cells, 2.0, "lerobot-fold-table")
    text = report.read_text()
    assert text.count("why the mid fold is open") == 1 and text.count("# Table I in simulation") == 1
    assert "| Approaching | 1/1 | 8/8 |" in text


def test_a_finished_cell_of_other_settings_is_refused(tmp_path):
    from dataclasses import replace

    from lerobot_fold.evaluation.table_cells import CellSpec, cell_settings, run_cell

    spec = CellSpec(
        "left_fold",
        "stg",
        str(tmp_path),
        "configs/train/left_fold_graph_video.json",
        None,
        13,
        8,
        1000,
        False,
    )
    settings = cell_settings(spec)
    assert (
        "variation" not in settings
        and cell_settings(replace(spec, variation="colours"))["variation"] == "colours"
    )
    (tmp_path / "cell.json").write_text(json.dumps({"fold": "left_fold", "extra": {"settings": settings}}))
    assert run_cell(spec)["fold"] == "left_fold"  # the same settings: reused as it is
    with pytest.raises(ValueError, match="holds a cell run with"):
        run_cell(CellSpec(*[*spec.__dict__.values()][:6], 1, 1000, False))  # one evaluation episode, not 8


def test_a_tcn_cell_uses_the_shipped_tcn_or_records_and_trains_its_own(tmp_path, monkeypatch):
    import lerobot_fold.baselines.tcn as tcn
    from lerobot_fold.evaluation.table_cells import tcn_model_commands

    shipped = tmp_path / "weights"
    (shipped / "left_fold").mkdir(parents=True)
    (shipped / "left_fold" / "model.safetensors").write_bytes(b"")
    monkeypatch.setattr(tcn, "SHIPPED_WEIGHTS", shipped)
    assert tcn_model_commands("left_fold", tmp_path / "cell", BIN) == (shipped / "left_fold", [])
    shorts_model, shorts = tcn_model_commands("left_fold", tmp_path / "shorts", BIN, garment="shorts")
    assert (
        shorts_model == tmp_path / "shorts" / "model" and "--garment=shorts" in shorts[0]
    )  # shipped: T-shirt
    cell = tmp_path / "cell"
    model, steps = tcn_model_commands("mid_fold", cell, BIN, quick=True)
    assert model == cell / "model" and [s[1] for s in steps] == ["record", "train"]
    assert (
        "--task=mid_fold" in steps[0] and "--episodes=1" in steps[0] and f"--output_dir={model}" in steps[1]
    )
    (cell / "data" / "executions" / "meta").mkdir(parents=True)
    (cell / "data" / "executions" / "meta" / "info.json").write_text("{}")  # LeRobot writes it at creation
    assert [s[1] for s in tcn_model_commands("mid_fold", cell, BIN)[1]] == ["record", "train"]  # cut off
    (cell / "data" / "recorded.json").write_text("{}")  # what `record` writes once both datasets are done
    assert [s[1] for s in tcn_model_commands("mid_fold", cell, BIN)[1]] == ["train"]  # the recording is kept
    (cell / "model").mkdir()
    (cell / "model" / "model.safetensors").write_bytes(b"")
    assert tcn_model_commands("mid_fold", cell, BIN) == (model, [])


def test_report_only_writes_the_finished_cells_and_marks_the_rest_not_run(tmp_path):
    from lerobot_fold.cli.table import make_table
    from lerobot_fold.evaluation.table_cells import cell_settings, cell_specs
    from lerobot_fold.evaluation.table_config import TableConfig

    cfg = TableConfig(
        folds=["left_fold"],
        methods=["refined_stg", "tcn"],
        references=["hold"],
        report_only=True,
        output_dir=tmp_path / "cells",
        results_path=tmp_path / "table1.json",
        report_path=tmp_path / "results.md",
        images_dir=tmp_path / "images",
    )
    spec = next(s for s in cell_specs(cfg) if s.method == "refined_stg")
    folder = Path(spec.folder)
    folder.mkdir(parents=True)
    episodes = [_episode(4, True)] * 7 + [_episode(2, False)]
    (folder / "cell.json").write_text(
        json.dumps(
            {
                "fold": "left_fold",
                "method": "refined_stg",
                "policy_path": "p",
                "rollouts_used": 130,
                "eval_args": ["a"],
                "episodes": episodes,
                "train_dir": None,
                "extra": {"settings": cell_settings(spec), "seconds": 1.0},
            }
        )
    )
    out = make_table(cfg)
    assert [(c["method"], c["fold"]) for c in out["cells"]] == [("refined_stg", "left_fold")] and out[
        "references"
    ] == []
    assert not (tmp_path / "cells" / "tcn").exists()  # nothing was run
    assert json.loads((tmp_path / "table1.json").read_text())["cells"][0]["episodes"] == episodes
    summary = next(
        line for line in (tmp_path / "results.md").read_text().splitlines() if line.startswith("| Summary")
    )
    assert summary.split(" | ")[1:4] == ["7/8", "7/8", "not run"]  # ours, the paper's, TCN (ours)
    other = TableConfig(**{**vars(cfg), "iterations": 3})  # not the settings the cell ran with
    with pytest.raises(ValueError, match="pass the flags it was run with") as error:
        make_table(other)
    assert "delete" not in str(error.value) and (folder / "cell.json").exists()  # it loses nothing


def test_cells_and_rows_recorded_in_the_results_file_are_reused_only_with_their_settings(tmp_path):
    from lerobot_fold.cli.table import make_table
    from lerobot_fold.evaluation.table_cells import cell_settings, cell_specs, trained_reference_specs
    from lerobot_fold.evaluation.table_config import TableConfig
    from lerobot_fold.evaluation.table_references import reference_settings

    paths = dict(
        output_dir=tmp_path / "cells",
        results_path=tmp_path / "table1.json",
        report_path=tmp_path / "results.md",
        images_dir=tmp_path / "images",
    )
    cfg = TableConfig(
        folds=["left_fold"],
        methods=["refined_stg", "stg"],
        references=["hold", "oracle"],
        report_only=True,
        reuse_results=True,
        **paths,
    )
    refined = next(s for s in cell_specs(cfg) if s.method == "refined_stg")
    (oracle,) = trained_reference_specs(cfg)
    assert (oracle.method, Path(oracle.folder)) == (
        "oracle",
        tmp_path / "cells" / "reference" / "oracle" / "left_fold",
    )
    folded, missed = _episode(4, True), _episode(1, False)
    recorded = {
        "cells": [
            {
                "fold": "left_fold",
                "method": "refined_stg",
                "policy_path": "p",
                "rollouts_used": 130,
                "eval_args": ["a"],
                "episodes": [folded] * 8,
                "extra": {"settings": cell_settings(refined)},
            },
            {
                "fold": "left_fold",
                "method": "stg",
                "policy_path": "q",
                "rollouts_used": 9,
                "eval_args": ["b"],
                "episodes": [missed] * 8,
                "extra": {"settings": {"iterations": 1}},
            },
        ],  # other settings
        "references": [
            {
                "fold": "left_fold",
                "reference": "hold",
                "episodes": [missed] * 8,
                "extra": {"settings": reference_settings(cfg, "hold", "left_fold")},
            },
            {
                "fold": "left_fold",
                "method": "oracle",
                "reference": "oracle",
                "policy_path": "o",
                "rollouts_used": 130,
                "eval_args": ["c"],
                "episodes": [folded] * 6 + [missed] * 2,
                "extra": {"settings": cell_settings(oracle)},
            },
        ],
    }
    (tmp_path / "table1.json").write_text(json.dumps(recorded))
    out = make_table(cfg)
    assert [c["method"] for c in out["cells"]] == ["refined_stg"]  # the pure-STG cell ran with other settings
    assert [r["reference"] for r in out["references"]] == ["hold", "oracle"]
    assert not (tmp_path / "cells" / "stg").exists()
    report = (tmp_path / "results.md").read_text()
    summary = next(line for line in report.splitlines() if line.startswith("| Summary"))
    assert summary.split(" | ")[1:] == [
        "8/8",
        "7/8",
        "not run",
        "5/8",
        "0/8",
        "6/8 |",
    ]  # ours, paper, ...; refs
    assert "| left_fold | Oracle cost | `o` | 130 |" in report
    again = make_table(
        TableConfig(**{**vars(cfg), "reuse_results": False})
    )  # the cells are in their folders now
    assert again["references"] == out["references"]


def test_a_table_of_reference_rows_alone_has_one_column_per_row():
    oracle = {
        "fold": "left_fold",
        "reference": "oracle",
        "episodes": [_episode(4, True)] * 4 + [_episode(0, False)] * 4,
    }
    lines = markdown_table([], "left_fold", [], [oracle]).splitlines()
    assert lines[:2] == ["| Process | Oracle cost |", "| --- | --- |"]
    assert lines[2] == "| Approaching | 4/8 |" and lines[-1] == "| Summary | 4/8 |"
