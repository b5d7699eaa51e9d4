"""`lerobot-fold-cost-curves`: Eq. (1) against time for correct and wrong imitations, and ROC AUCs.

    lerobot-fold-cost-curves --tasks='[left_fold]' --output=docs/images/cost_curves.png

Refined STG (the demonstration's flags), pure STG (every edge) and, on the folds whose TCN weights
ship, the TCN baseline's loss (``--tcn=false``: without it), as the paper's Fig. 4(e); see
`lerobot_fold.evaluation.cost_curves`. Prints each fold's AUC per method as JSON.
"""

import json
import logging

import draccus

from lerobot_fold.evaluation.cost_curves import (
    CostCurvesConfig,
    plot_cost_curves,
    run_cost_curves,
    write_cost_curve_report,
)
from lerobot_fold.utils.cli import run_cli


@draccus.wrap()
def _main(cfg: CostCurvesConfig) -> None:
    report = run_cost_curves(cfg)
    write_cost_curve_report(report, cfg.report)
    plot_cost_curves(report, cfg.output)
    print(
        json.dumps(
            {
                task: {"auc": entry["auc"], "separation": entry["separation"]}
                for task, entry in report["tasks"].items()
            }
        )
    )


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    run_cli(_main)


if __name__ == "__main__":
    main()
