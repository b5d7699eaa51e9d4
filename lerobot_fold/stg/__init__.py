"""The refined-flow spatio-temporal graph (Sec. II-III of the paper): its frames, the sources that
build it (from pixels, or from simulator state as the ablation), the paper's Eq. (1) and the local
quadratic model of Eq. (1) the LQR step needs. Built from `perception` and `geometry`; it never
imports the simulator."""

from lerobot_fold.stg.cost import graph_cost
from lerobot_fold.stg.graph import GraphFrame, SpatioTemporalGraph
from lerobot_fold.stg.quadratic import graph_cost_expansion, quadratic_model
from lerobot_fold.stg.sources import GraphSourceConfig, OracleGraphSource, PerceptionGraphSource

__all__ = [
    "GraphFrame",
    "GraphSourceConfig",
    "OracleGraphSource",
    "PerceptionGraphSource",
    "SpatioTemporalGraph",
    "graph_cost",
    "graph_cost_expansion",
    "quadratic_model",
]
