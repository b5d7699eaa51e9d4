"""When a PILQR run stops and which of its controllers it returns, from its own rollouts' costs only.

Iteration i's rollouts are sampled with the controller after i updates (checkpoint ``iteration_<i>``;
0: the initial controller), so a run's mean cost per iteration scores its controllers one by one.
"""

from __future__ import annotations

import numpy as np

KEEP = ("last", "lowest_cost")  # which controller a run returns


def lowest_cost_iteration(mean_costs: list[float]) -> int:
    """The iteration whose rollouts had the lowest mean cost (the first of equals)."""
    return int(np.argmin(mean_costs))


def stopped_improving(mean_costs: list[float], patience: int | None) -> bool:
    """The last ``patience`` of the iterations' ``mean_costs`` are none of them below every earlier one
    (None: never)."""
    if patience is None or not mean_costs:
        return False
    return len(mean_costs) - 1 - lowest_cost_iteration(mean_costs) >= patience
