"""Table I's fold x method cells: what each runs, where it lives, and running one.

A cell is a folder ``<output_dir>/<method>/<fold>/`` (a trained reference row's:
``<output_dir>/reference/<name>/<fold>/``): ``train/`` (a `lerobot-fold-train` run with the fold's
recipe, only the cost changed; or the shipped policy instead), ``eval/`` (`lerobot-eval`) and
``cell.json`` once it is done. A finished cell is read back, an unfinished one resumes its training.
"""

import json
import shutil
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from lerobot_fold.baselines.tcn_data import RECORDED as TCN_RECORDED  # `lerobot-fold-tcn record`'s
from lerobot_fold.evaluation.table import TRAINED_REFERENCES, episodes_from_eval
from lerobot_fold.evaluation.table_config import REFERENCE_COST, TRAINING_COST, TableConfig
from lerobot_fold.utils.cli import run_logged
from lerobot_fold.utils.files import read_json, write_json

REPO = Path(__file__).resolve().parents[2]
# A cell's world conditions at these values are left out of its recorded settings and arguments.
DEFAULT_CONDITIONS = {"garment": "tshirt", "variation": "none"}


@dataclass(frozen=True)
class CellSpec:
    """What one cell runs (picklable: a Ray task's argument)."""

    fold: str
    method: str
    folder: str
    recipe: str
    shipped_policy: str | None
    iterations: int | None
    eval_episodes: int
    eval_seed: int
    quick: bool
    garment: str = "tshirt"
    variation: str = "none"


def set_conditions(garment: str = "tshirt", variation: str = "none") -> dict:
    """The world conditions that differ from `DEFAULT_CONDITIONS`."""
    return {
        k: v for k, v in {"garment": garment, "variation": variation}.items() if v != DEFAULT_CONDITIONS[k]
    }


def eval_args(
    policy_path: str, fold: str, episodes: int, seed: int, garment: str = "tshirt", variation: str = "none"
) -> list[str]:
    """The `lerobot-eval` arguments that score a cell (without ``--output_dir``)."""
    conditions = [f"--env.{k}={v}" for k, v in set_conditions(garment, variation).items()]
    return [
        f"--policy.path={policy_path}",
        "--env.type=fold",
        f"--env.task={fold}",
        *conditions,
        f"--eval.n_episodes={episodes}",
        "--eval.batch_size=1",
        f"--seed={seed}",
        "--policy.device=cpu",
    ]


def in_repo(path: str) -> Path:
    """``path``, or the repository's file of that name when it is relative and not here (a shipped policy,
    a recipe, from another working directory)."""
    p = Path(path)
    return p if p.is_absolute() or p.exists() else REPO / p


def finished_cell(folder: Path, settings: dict, report_only: bool = False) -> dict | None:
    """The cell recorded in ``folder`` (None if there is none yet); one run with other settings is refused
    (``report_only``: the error asks for the flags the cell ran with, never to delete it)."""
    done = folder / "cell.json"
    if not done.exists():
        return None
    cell = read_json(done, "delete it to run the cell again")
    if cell.get("extra", {}).get("settings", settings) != settings:
        todo = (
            "pass the flags it was run with (--shipped, --iterations, --garment, --variation, ...) to "
            "--report_only=true"
            if report_only
            else "delete it to run it again, or use another --output_dir"
        )
        raise ValueError(
            f"{folder} holds a cell run with {cell['extra']['settings']}, not {settings}: {todo}"
        )
    return cell


def cell_settings(spec: CellSpec) -> dict:
    """What a finished cell must have been run with to be reused: the spec but its folder, and its world
    conditions only where they are not the defaults (recorded settings that name no condition are the
    nominal worlds')."""
    kept = {k: v for k, v in asdict(spec).items() if k not in ("folder", *DEFAULT_CONDITIONS)}
    return kept | set_conditions(spec.garment, spec.variation)


def tcn_model_commands(
    fold: str, folder: Path, bin_dir: Path, quick: bool = False, garment: str = "tshirt"
) -> tuple[Path, list[list[str]]]:
    """The TCN a tcn cell's training costs with, and the commands still to run to have it: the weights
    shipped for ``fold`` (none to run; they are the T-shirt's), else ``lerobot-fold-tcn record`` (the
    paper's 8 + 8 two-view episodes of ``garment``; 1 + 1 with ``quick``) into ``folder/data`` and
    ``train`` into ``folder/model``. What is already there is kept, a recording only once `record`
    marked it complete (one cut off is recorded again: `run_cell` clears it first)."""
    from lerobot_fold.baselines.tcn import SHIPPED_WEIGHTS

    if garment == "tshirt" and (SHIPPED_WEIGHTS / fold / "model.safetensors").exists():
        return SHIPPED_WEIGHTS / fold, []
    data, model, tcn = folder / "data", folder / "model", str(bin_dir / "lerobot-fold-tcn")
    if (model / "model.safetensors").exists():
        return model, []
    steps = []
    if not (data / TCN_RECORDED).exists():
        steps.append(
            [tcn, "record", f"--task={fold}", f"--root={data}", f"--garment={garment}"]
            + (["--episodes=1"] if quick else [])
        )
    steps.append([tcn, "train", f"--root={data}", f"--output_dir={model}"] + (["--steps=5"] if quick else []))
    return model, steps


def _train_command(spec: CellSpec, train_dir: Path, bin_dir: Path) -> list[str]:
    """The `lerobot-fold-train` command of a trained cell (it resumes a run cut off)."""
    cmd = [
        str(bin_dir / "lerobot-fold-train"),
        f"--config_path={in_repo(spec.recipe)}",
        f"--cost={TRAINING_COST[spec.method]}",
        f"--output_dir={train_dir}",
    ]
    if spec.iterations is not None:
        cmd.append(f"--iterations={spec.iterations}")
    if "garment" in set_conditions(spec.garment):
        cmd.append(f"--garment={spec.garment}")
    if spec.quick:
        cmd += [
            "--rollouts_per_iteration=3",
            "--num_envs=1",
            "--parallel=false",
            "--world_pool=0",
            "--rollouts.video=false",
        ]
    if any(train_dir.glob("checkpoints/iteration_*")):
        cmd.append("--resume=true")
    return cmd


def run_cell(spec: CellSpec) -> dict:
    """Train (or take the shipped policy), evaluate and record one cell; a finished cell is read back."""
    folder = Path(spec.folder)
    done = folder / "cell.json"
    settings = cell_settings(spec)
    if (cell := finished_cell(folder, settings)) is not None:
        return cell
    folder.mkdir(parents=True, exist_ok=True)
    bin_dir, train_dir, eval_dir = Path(sys.executable).parent, folder / "train", folder / "eval"
    t0 = time.perf_counter()
    if spec.shipped_policy:
        policy_path, train_dir = spec.shipped_policy, None
        summary_path = in_repo(spec.shipped_policy) / "train_summary.json"
    else:
        cmd = _train_command(spec, train_dir, bin_dir)
        if spec.method == "tcn":
            model, steps = tcn_model_commands(spec.fold, folder / "tcn", bin_dir, spec.quick, spec.garment)
            for step in steps:
                if step[1] == "record":
                    shutil.rmtree(folder / "tcn" / "data", ignore_errors=True)
                run_logged(step, folder / f"tcn_{step[1]}.log")
            cmd.append(f"--tcn_model={model}")
        run_logged(cmd, folder / "train.log")
        summary_path = train_dir / "train_summary.json"
        policy_path = json.loads(summary_path.read_text())["policy_path"]
    summary = json.loads(summary_path.read_text())
    conditions = {"garment": spec.garment, "variation": spec.variation}
    args = eval_args(policy_path, spec.fold, spec.eval_episodes, spec.eval_seed, **conditions)
    if eval_dir.exists():  # an evaluation cut off before cell.json: lerobot-eval starts it again
        shutil.rmtree(eval_dir)
    run_args = eval_args(
        str(in_repo(policy_path)), spec.fold, spec.eval_episodes, spec.eval_seed, **conditions
    )
    run_logged([str(bin_dir / "lerobot-eval"), *run_args, f"--output_dir={eval_dir}"], folder / "eval.log")
    cell = {
        "fold": spec.fold,
        "method": spec.method,
        "policy_path": str(policy_path),
        "rollouts_used": summary.get("rollouts_used"),
        "eval_args": args,
        "episodes": episodes_from_eval(json.loads((eval_dir / "eval_info.json").read_text())),
        "train_dir": None if train_dir is None else str(train_dir),
        "extra": {
            "shipped": bool(spec.shipped_policy),
            "settings": settings,
            "seconds": round(time.perf_counter() - t0, 1),
            "mean_cost_per_iteration": summary.get("mean_cost_per_iteration"),
        },
    }
    write_json(done, cell)
    return cell


def _cell_spec(cfg: TableConfig, fold: str, method: str, folder: Path) -> CellSpec:
    # policies/pretrained holds learners of the video alone; an oracle row's training read the simulator
    shipped = REPO / "policies" / ("ablations" if method in REFERENCE_COST else "pretrained") / method / fold
    use_shipped = cfg.shipped and method not in cfg.retrain and (shipped / "config.json").exists()
    return CellSpec(
        fold,
        method,
        str(folder),
        cfg.recipes[fold],
        str(shipped.relative_to(REPO)) if use_shipped else None,
        None if use_shipped else cfg.iterations,  # a shipped cell is not trained
        cfg.eval_episodes,
        cfg.eval_seed,
        cfg.quick,
        cfg.garment,
        cfg.variation,
    )


def cell_specs(cfg: TableConfig) -> list[CellSpec]:
    """The fold x method cells, in the table's order."""
    return [
        _cell_spec(cfg, fold, method, Path(cfg.output_dir) / method / fold)
        for fold in cfg.folds
        for method in cfg.methods
    ]


def trained_reference_specs(cfg: TableConfig) -> list[CellSpec]:
    """The cells of the reference rows that are trained (`TRAINED_REFERENCES`), in
    ``<output_dir>/reference/<name>/<fold>``."""
    return [
        _cell_spec(cfg, fold, name, Path(cfg.output_dir) / "reference" / name / fold)
        for fold in cfg.folds
        for name in cfg.references
        if name in TRAINED_REFERENCES
    ]
