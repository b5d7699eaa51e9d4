"""`lerobot-fold-table`: Table I in simulation, fold x method cells trained with one recipe and scored by
`lerobot-eval` on the same held-out seeds.

Each cell is a folder ``<output_dir>/<method>/<fold>/``: ``train/`` (a `lerobot-fold-train` run with the
fold's recipe, only the cost changed: refined_stg ``--cost=graph``, stg ``--cost=stg``, tcn ``--cost=tcn``
with the TCN shipped for the fold, or one recorded and trained in the cell's ``tcn/``), ``eval/``
(`lerobot-eval`) and ``cell.json`` once it is done. A rerun reuses finished cells and resumes unfinished
training. ``--shipped=true`` scores the policies shipped under ``policies/pretrained/<method>/<fold>``
where one exists instead of training. The reference rows (``--references``) are folders
``<output_dir>/reference/<name>/<fold>/`` scored on the same seeds: hold, open-loop replay and the
scripted expert, which learn nothing (`lerobot_fold.evaluation.references`), and the oracle cost, a
cell like a method's, trained with ``--cost=oracle_video`` (or shipped under
``policies/ablations/oracle/<fold>``). ``--reuse_results=true`` counts the cells and rows recorded in
``--results_path`` with the same settings as finished (a fresh clone then runs only what is new).
``--backend=ray`` runs the cells as Ray tasks (each with the CPUs its two rollout envs use). Writes
``results/table1.json`` and ``docs/results.md`` with the plots.

    lerobot-fold-table --shipped=true
    lerobot-fold-table --methods='[refined_stg,stg]' --backend=ray --ray_address=auto
"""

import json
import shutil
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import draccus
from tqdm.auto import tqdm

import lerobot_fold  # noqa: F401
from lerobot_fold.evaluation.table import (
    METHOD_TITLES,
    REFERENCE_TITLES,
    REFERENCES,
    TRAINED_REFERENCES,
    markdown_table,
    plot_cost_curves,
    plot_success_bars,
    write_results,
)
from lerobot_fold.geometry.tasks import GARMENTS, TASKS
from lerobot_fold.sim.variations import VARIATIONS
from lerobot_fold.utils.cli import run_cli, run_logged
from lerobot_fold.utils.validation import require_at_least, require_choice

REPO = Path(__file__).resolve().parents[2]
# Table I's methods and the training cost each is: refined STG is Eq. (1) with the flags F; pure STG keeps
# every edge (F = 1); TCN compares camera frames in the time-contrastive embedding shipped for the fold.
METHOD_COST = {"refined_stg": "graph", "stg": "stg", "tcn": "tcn"}
# The reference rows trained like a method's cell, and their cost: the same protocol, its cost from simulator state.
REFERENCE_COST = {"oracle": "oracle_video"}
TRAINING_COST = METHOD_COST | REFERENCE_COST
DEFAULT_RECIPES = {"left_fold": "configs/train/left_fold_graph_video.json",
                   "right_fold": "configs/train/right_fold_graph_gapfix.json",
                   "mid_fold": "configs/train/mid_fold_graph_board.json"}
BACKENDS = ("local", "ray")
REFERENCE_NOTES = {"hold": "the initial hold controller without noise (stays at home)",
                   "replay": "the mean per-step action of the expert's recorded robot executions, open loop",
                   "expert": "the scripted expert, which sees the simulator's board pose",
                   "oracle": "PILQR with the fold's recipe, its training cost from simulator state (--cost=oracle_video), "
                             "scored from pixels like the methods"}
# What follows this line in the report is written by hand and kept when the table is written again.
NOTES_MARK = "<!-- notes: kept by lerobot-fold-table -->"
CPUS_PER_CELL = 2  # a cell's training steps two envs in parallel


@dataclass
class TableConfig:
    """Args:
    output_dir: one folder per cell (<method>/<fold>/); a rerun reuses finished cells, resumes training.
    folds, methods: the table's sub-tables and columns (refined_stg, stg, tcn).
    recipes: the lerobot-fold-train config of each fold, the same for every method but its cost.
    shipped: score the policy shipped under policies/pretrained/<method>/<fold> where there is one.
    retrain: methods (or the oracle reference) trained here even where --shipped finds a shipped policy for them.
    garment: the garment of every cell's worlds (tshirt; shorts: trained cells learn the shorts, shipped
        T-shirt policies are scored on them).
    variation: the held-out worlds' generalisation condition (none, viewpoint, colours, placement, table;
        `lerobot_fold.sim.variations`): cells are trained as usual and scored in those worlds.
    references: the reference rows scored beside the methods (hold, replay, expert, and oracle: trained like a
        method's cell, or shipped); [] for none.
    replay_executions: the expert's robot executions (seeds 0, 1, ...) the replay reference averages.
    iterations: each trained cell's PILQR iterations (None: the recipe's budget); shipped cells are only scored.
    eval_episodes, eval_seed: lerobot-eval's held-out seeds eval_seed, eval_seed + 1, ...
    backend: local (cells one after another) or ray (each cell a Ray task of CPUS_PER_CELL CPUs).
    ray_address: an existing Ray cluster (auto, host:port); None starts a local one.
    results_path, report_path, images_dir: the results file, the Markdown report and its plots.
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


# A cell's world conditions at these values are left out of its recorded settings and arguments.
DEFAULT_CONDITIONS = {"garment": "tshirt", "variation": "none"}


def set_conditions(garment: str = "tshirt", variation: str = "none") -> dict:
    """The world conditions that differ from `DEFAULT_CONDITIONS`."""
    return {k: v for k, v in {"garment": garment, "variation": variation}.items() if v != DEFAULT_CONDITIONS[k]}


def eval_args(policy_path: str, fold: str, episodes: int, seed: int, garment: str = "tshirt",
              variation: str = "none") -> list[str]:
    """The `lerobot-eval` arguments that score a cell (without ``--output_dir``)."""
    conditions = [f"--env.{k}={v}" for k, v in set_conditions(garment, variation).items()]
    return [f"--policy.path={policy_path}", "--env.type=fold", f"--env.task={fold}", *conditions,
            f"--eval.n_episodes={episodes}", "--eval.batch_size=1", f"--seed={seed}", "--policy.device=cpu"]


def _in_repo(path: str) -> Path:
    """``path``, or the repository's file of that name when it is relative and not here (a shipped policy,
    a recipe, from another working directory)."""
    p = Path(path)
    return p if p.is_absolute() or p.exists() else REPO / p


def _finished(folder: Path, settings: dict, report_only: bool = False) -> dict | None:
    """The cell recorded in ``folder`` (None if there is none yet); one run with other settings is refused
    (``report_only``: the error asks for the flags the cell ran with, never to delete it)."""
    done = folder / "cell.json"
    if not done.exists():
        return None
    cell = json.loads(done.read_text())
    if cell.get("extra", {}).get("settings", settings) != settings:
        todo = ("pass the flags it was run with (--shipped, --iterations, --garment, --variation, ...) to "
                "--report_only=true" if report_only else "delete it to run it again, or use another --output_dir")
        raise ValueError(f"{folder} holds a cell run with {cell['extra']['settings']}, not {settings}: {todo}")
    return cell


def cell_settings(spec: CellSpec) -> dict:
    """What a finished cell must have been run with to be reused: the spec but its folder, and its world
    conditions only where they are not the defaults (a cell recorded before they existed stays valid)."""
    kept = {k: v for k, v in asdict(spec).items() if k not in ("folder", *DEFAULT_CONDITIONS)}
    return kept | set_conditions(spec.garment, spec.variation)


def tcn_model_commands(fold: str, folder: Path, bin_dir: Path, quick: bool = False,
                       garment: str = "tshirt") -> tuple[Path, list[list[str]]]:
    """The TCN a tcn cell's training costs with, and the commands still to run to have it: the weights
    shipped for ``fold`` (none to run; they are the T-shirt's), else ``lerobot-fold-tcn record`` (the
    paper's 8 + 8 two-view episodes of ``garment``; 1 + 1 with ``quick``) into ``folder/data`` and
    ``train`` into ``folder/model``. What is already there is kept, a recording only once `record`
    marked it complete (one cut off is recorded again: `run_cell` clears it first)."""
    from lerobot_fold.baselines.tcn import SHIPPED_WEIGHTS
    from lerobot_fold.cli.tcn import RECORDED

    if garment == "tshirt" and (SHIPPED_WEIGHTS / fold / "model.safetensors").exists():
        return SHIPPED_WEIGHTS / fold, []
    data, model, tcn = folder / "data", folder / "model", str(bin_dir / "lerobot-fold-tcn")
    if (model / "model.safetensors").exists():
        return model, []
    steps = []
    if not (data / RECORDED).exists():
        steps.append([tcn, "record", f"--task={fold}", f"--root={data}", f"--garment={garment}"]
                     + (["--episodes=1"] if quick else []))
    steps.append([tcn, "train", f"--root={data}", f"--output_dir={model}"] + (["--steps=5"] if quick else []))
    return model, steps


def run_cell(spec: CellSpec) -> dict:
    """Train (or take the shipped policy), evaluate and record one cell; a finished cell is read back."""
    from lerobot_fold.evaluation.table import episodes_from_eval

    folder = Path(spec.folder)
    done = folder / "cell.json"
    settings = cell_settings(spec)
    if (cell := _finished(folder, settings)) is not None:
        return cell
    folder.mkdir(parents=True, exist_ok=True)
    bin_dir, train_dir, eval_dir = Path(sys.executable).parent, folder / "train", folder / "eval"
    t0 = time.perf_counter()
    if spec.shipped_policy:
        policy_path, train_dir = spec.shipped_policy, None
        summary_path = _in_repo(spec.shipped_policy) / "train_summary.json"
    else:
        cmd = [str(bin_dir / "lerobot-fold-train"), f"--config_path={_in_repo(spec.recipe)}",
               f"--cost={TRAINING_COST[spec.method]}", f"--output_dir={train_dir}"]
        if spec.iterations is not None:
            cmd.append(f"--iterations={spec.iterations}")
        if "garment" in set_conditions(spec.garment):
            cmd.append(f"--garment={spec.garment}")
        if spec.quick:
            cmd += ["--rollouts_per_iteration=3", "--num_envs=1", "--parallel=false", "--world_pool=0",
                    "--rollouts.video=false"]
        if any(train_dir.glob("checkpoints/iteration_*")):
            cmd.append("--resume=true")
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
    run_args = eval_args(str(_in_repo(policy_path)), spec.fold, spec.eval_episodes, spec.eval_seed, **conditions)
    run_logged([str(bin_dir / "lerobot-eval"), *run_args, f"--output_dir={eval_dir}"], folder / "eval.log")
    cell = {"fold": spec.fold, "method": spec.method, "policy_path": str(policy_path),
            "rollouts_used": summary.get("rollouts_used"), "eval_args": args,
            "episodes": episodes_from_eval(json.loads((eval_dir / "eval_info.json").read_text())),
            "train_dir": None if train_dir is None else str(train_dir),
            "extra": {"shipped": bool(spec.shipped_policy), "settings": settings,
                      "seconds": round(time.perf_counter() - t0, 1),
                      "mean_cost_per_iteration": summary.get("mean_cost_per_iteration")}}
    done.write_text(json.dumps(cell, indent=1))
    return cell


def reference_settings(cfg: TableConfig, name: str, fold: str) -> dict:
    """What a finished reference row without learning must have been scored with to be reused."""
    seeds = list(range(cfg.eval_seed, cfg.eval_seed + cfg.eval_episodes))
    settings = {"fold": fold, "reference": name, "eval_seeds": seeds,
                "replay_executions": cfg.replay_executions if name == "replay" else None}
    return settings | set_conditions(cfg.garment, cfg.variation)


def run_references(cfg: TableConfig, run: bool = True) -> list[dict]:
    """Every reference row without learning of every fold, on this machine: ``{"fold", "reference",
    "episodes", "extra"}``; a finished one is read back (``run=False``: only those)."""
    from lerobot_fold.evaluation.references import reference_policy, score_episodes

    seeds = list(range(cfg.eval_seed, cfg.eval_seed + cfg.eval_episodes))
    pairs = [(name, fold) for fold in cfg.folds for name in cfg.references if name in REFERENCES]
    rows = []
    for name, fold in tqdm(pairs, desc="Table I references"):
        folder = Path(cfg.output_dir) / "reference" / name / fold
        settings = reference_settings(cfg, name, fold)
        if (row := _finished(folder, settings)) is None and not run:
            continue
        if row is None:
            t0 = time.perf_counter()
            act = reference_policy(name, fold, list(range(cfg.replay_executions)), cfg.garment)
            episodes = score_episodes(fold, seeds, act, desc=f"{name}/{fold}", garment=cfg.garment,
                                      variation=cfg.variation)
            row = {"fold": fold, "reference": name, "episodes": episodes,
                   "extra": {"settings": settings, "seconds": round(time.perf_counter() - t0, 1)}}
            folder.mkdir(parents=True, exist_ok=True)
            (folder / "cell.json").write_text(json.dumps(row, indent=1))
        rows.append(row)
    return rows


def _cell_spec(cfg: TableConfig, fold: str, method: str, folder: Path) -> CellSpec:
    # policies/pretrained holds learners of the video alone; an oracle row's training read the simulator
    shipped = REPO / "policies" / ("ablations" if method in REFERENCE_COST else "pretrained") / method / fold
    use_shipped = cfg.shipped and method not in cfg.retrain and (shipped / "config.json").exists()
    return CellSpec(fold, method, str(folder), cfg.recipes[fold], str(shipped.relative_to(REPO)) if use_shipped else None,
                    None if use_shipped else cfg.iterations,  # a shipped cell is not trained
                    cfg.eval_episodes, cfg.eval_seed, cfg.quick, cfg.garment, cfg.variation)


def cell_specs(cfg: TableConfig) -> list[CellSpec]:
    """The fold x method cells, in the table's order."""
    return [_cell_spec(cfg, fold, method, Path(cfg.output_dir) / method / fold)
            for fold in cfg.folds for method in cfg.methods]


def trained_reference_specs(cfg: TableConfig) -> list[CellSpec]:
    """The cells of the reference rows that are trained (`TRAINED_REFERENCES`), in
    ``<output_dir>/reference/<name>/<fold>``."""
    return [_cell_spec(cfg, fold, name, Path(cfg.output_dir) / "reference" / name / fold)
            for fold in cfg.folds for name in cfg.references if name in TRAINED_REFERENCES]


def reuse_recorded(cfg: TableConfig, specs: list[CellSpec]) -> None:
    """Write each cell and reference row recorded in ``cfg.results_path`` with the settings asked for into
    its folder of ``cfg.output_dir`` where that folder holds none (`--reuse_results`)."""
    path = Path(cfg.results_path)
    if not path.exists():
        return
    body = json.loads(path.read_text())
    recorded = [*body.get("cells", []), *body.get("references", [])]

    def reuse(folder: Path, settings: dict, same) -> None:
        if (folder / "cell.json").exists():
            return
        row = next((r for r in recorded if same(r) and r.get("extra", {}).get("settings") == settings), None)
        if row is not None:
            folder.mkdir(parents=True, exist_ok=True)
            (folder / "cell.json").write_text(json.dumps(row, indent=1))

    for spec in specs:
        reuse(Path(spec.folder), cell_settings(spec), lambda r, s=spec: (r["fold"], r.get("method")) == (s.fold, s.method))
    for fold in cfg.folds:
        for name in (k for k in cfg.references if k in REFERENCES):
            reuse(Path(cfg.output_dir) / "reference" / name / fold, reference_settings(cfg, name, fold),
                  lambda r, f=fold, k=name: (r["fold"], r.get("reference")) == (f, k))


def run_cells(specs: list[CellSpec], backend: str, ray_address: str | None = None) -> list[dict]:
    """Every cell, on this machine one after another or as Ray tasks; in ``specs``' order."""
    bar = tqdm(total=len(specs), desc="Table I cells")
    if backend == "local":
        cells = []
        for spec in specs:
            bar.set_postfix_str(f"{spec.method}/{spec.fold}")
            cells.append(run_cell(spec))
            bar.update()
        bar.close()
        return cells
    import ray

    from lerobot_fold.utils.ray_cluster import connect

    own = connect(ray_address)
    try:
        task = ray.remote(num_cpus=CPUS_PER_CELL)(run_cell)
        futures = {task.remote(spec): i for i, spec in enumerate(specs)}
        cells: list[dict | None] = [None] * len(specs)
        pending = list(futures)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            cells[futures[ready[0]]] = ray.get(ready[0])
            bar.update()
        bar.close()
        return cells
    finally:
        if own:
            ray.shutdown()


def write_report(cfg: TableConfig, cells: list[dict], wall_s: float, command: str,
                 references: list[dict] = ()) -> Path:
    """docs/results.md: the paper's layout per fold (ours beside the paper's), the plots, how to re-run."""
    images = Path(cfg.images_dir)
    images.mkdir(parents=True, exist_ok=True)
    bars = plot_success_bars(cells, cfg.folds, cfg.methods, images / "table1_success.png", references)
    trained = [r for r in references if r["reference"] in TRAINED_REFERENCES]
    curves = plot_cost_curves([*cells, *trained], cfg.folds, images / "table1_cost_curves.png")
    report = Path(cfg.report_path)
    rel = lambda p: Path(p).resolve().relative_to(report.parent.resolve(), walk_up=True)  # noqa: E731
    this_run = ("this command ran none of them (--report_only)" if cfg.report_only else
                f"this command {wall_s / 60:.1f} min (a rerun reuses finished cells)")
    lines = ["# Table I in simulation", "",
             f"Written by `{command}`: the cells took "
             f"{sum(c['extra'].get('seconds', 0) for c in [*cells, *references]) / 60:.1f} "
             f"min of their own runs, {this_run}. "
             f"Held-out seeds {cfg.eval_seed}-{cfg.eval_seed + cfg.eval_episodes - 1}, "
             "start at the home pose 50 cm above the board; a sub-process reads \"k/n\": k of the n runs "
             "that reached it (the paper's convention), Summary the runs that solved all four and whose "
             "garment the clothing-state classifier accepted.", ""]
    if set_conditions(cfg.garment, cfg.variation):
        lines += [f"Worlds: garment {cfg.garment}, variation {cfg.variation} (`lerobot_fold.sim.variations`); "
                  "the paper's columns are its own runs, under its nominal conditions.", ""]
    if references:
        notes = {**REFERENCE_NOTES, "replay": REFERENCE_NOTES["replay"] + f" (seeds 0-{cfg.replay_executions - 1})"}
        names = dict.fromkeys(r["reference"] for r in references)
        lines += ["Reference rows, not in the paper. " + "; ".join(f"{REFERENCE_TITLES[n]}: {notes[n]}" for n in names)
                  + ".", ""]
    for fold in cfg.folds:
        lines += [f"## {fold.replace('_', ' ').capitalize()}", "", markdown_table(cells, fold, cfg.methods, references), ""]
    lines += [f"![success]({rel(bars)})", "", f"![cost curves]({rel(curves)})", "", "## Cells", "",
              "| fold | method | policy | rollouts | source | re-run |", "| --- | --- | --- | --- | --- | --- |"]
    titles = {**METHOD_TITLES, **REFERENCE_TITLES}
    for c in [*cells, *trained]:
        source = "shipped" if c["extra"].get("shipped") else "trained here"
        lines.append(f"| {c['fold']} | {titles[c['method']]} | `{c['policy_path']}` | {c['rollouts_used']} | "
                     f"{source} | `lerobot-eval {' '.join(c['eval_args'])}` |")
    kept = report.read_text().partition(NOTES_MARK)[2] if report.exists() else ""
    report.parent.mkdir(parents=True, exist_ok=True)
    report.write_text("\n".join(lines) + "\n" + (NOTES_MARK + kept if kept else ""))
    return report


def make_table(cfg: TableConfig, command: str = "lerobot-fold-table") -> dict:
    t0 = time.perf_counter()
    specs, reference_specs = cell_specs(cfg), trained_reference_specs(cfg)
    if cfg.reuse_results:
        reuse_recorded(cfg, [*specs, *reference_specs])
    if cfg.report_only:
        found = (_finished(Path(spec.folder), cell_settings(spec), report_only=True) for spec in [*specs, *reference_specs])
        done = [cell for cell in found if cell is not None]
    else:
        done = run_cells([*specs, *reference_specs], cfg.backend, cfg.ray_address)
    cells = [c for c in done if c["method"] in METHOD_COST]
    rows = {(r["reference"], r["fold"]): r for r in run_references(cfg, run=not cfg.report_only)}
    rows |= {(c["method"], c["fold"]): {**c, "reference": c["method"]} for c in done if c["method"] in REFERENCE_COST}
    references = [rows[k] for k in ((name, fold) for fold in cfg.folds for name in cfg.references) if k in rows]
    wall = time.perf_counter() - t0
    results = write_results(cells, cfg.results_path, {"references": references, "wall_time_s": round(wall, 1),
                                                      "config": asdict(cfg), "command": command})
    report = write_report(cfg, cells, wall, command, references)
    return {"cells": cells, "references": references, "results": str(results), "report": str(report),
            "wall_time_s": wall}


@draccus.wrap()
def _main(cfg: TableConfig) -> None:
    out = make_table(cfg, "lerobot-fold-table " + " ".join(sys.argv[1:]))
    for c in out["cells"]:
        print(f"{c['method']}/{c['fold']}: {sum(e['success'] for e in c['episodes'])}/{len(c['episodes'])} folded")
    for r in out["references"]:
        print(f"reference {r['reference']}/{r['fold']}: {sum(e['success'] for e in r['episodes'])}/"
              f"{len(r['episodes'])} folded")
    print(f"results {out['results']}, report {out['report']}, {out['wall_time_s']:.0f} s")


def main() -> None:
    run_cli(_main)


if __name__ == "__main__":
    main()
