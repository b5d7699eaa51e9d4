"""Where Table I's cells run: on this machine one after another (``local``), or as Ray tasks (``ray``)."""

from tqdm.auto import tqdm

from lerobot_fold.evaluation.table_cells import CellSpec, run_cell

CPUS_PER_CELL = 2  # a cell's training steps two envs in parallel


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
