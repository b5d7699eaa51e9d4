"""Table I's baselines beside the refined STG: the TCN (`tcn`); pure STG is the graph cost with every
edge kept (`lerobot-fold-train --cost=stg`)."""
