"""Perception from pixels: saliency, optical flow, the paper's refined flow, the dense descriptor."""

from lerobot_fold.perception.flow import FLOW_METHODS, FlowConfig, compute_flow, flow_to_hsv_image
from lerobot_fold.perception.refined_flow import (
    RefinedFlow,
    RefinedFlowConfig,
    edge_flags,
    motion_contours,
    refined_flow,
)
from lerobot_fold.perception.saliency import spectral_residual_saliency


def __getattr__(name):  # the descriptor pulls in torch: load it only when asked for
    if name == "DenseDescriptor":
        from lerobot_fold.perception.descriptor import DenseDescriptor

        return DenseDescriptor
    raise AttributeError(name)


__all__ = [
    "FLOW_METHODS",
    "FlowConfig",
    "compute_flow",
    "flow_to_hsv_image",
    "RefinedFlow",
    "RefinedFlowConfig",
    "edge_flags",
    "motion_contours",
    "refined_flow",
    "spectral_residual_saliency",
    "DenseDescriptor",
]
