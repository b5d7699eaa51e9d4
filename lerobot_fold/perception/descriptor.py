"""`DenseDescriptor`: the trained dense correspondence descriptor as a perception component.

D(I): R^{h x w x 3} -> R^{h x w x d} of the paper's Sec. III-A-2, trained as Dense Object Nets (Florence et
al., arXiv 1806.08756) with the pixel-wise contrastive loss of the paper's Eq. (2).

    d = DenseDescriptor.from_pretrained()        # the shipped weights (default board, D = 8)
    desc = d.compute(rgb)                        # float32 H x W x D for a uint8 RGB frame
    uv_b = d.match(desc_a, uv_a, desc_b)         # best matches in B of pixels (u, v) of A

Weights are safetensors written by `lerobot-fold-descriptor train` (their metadata holds D).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from safetensors import safe_open
from safetensors.torch import load_file

from lerobot_fold.perception.descriptor_network import DescriptorNet, DescriptorNetConfig
from lerobot_fold.perception.images import require_mask, require_pixels, require_rgb
from lerobot_fold.utils.validation import require_instance

DEFAULT_WEIGHTS = Path(__file__).resolve().parents[1] / "descriptor" / "weights" / "descriptor_d8.safetensors"


class DenseDescriptor:
    """A descriptor network in eval mode on ``device`` (cpu by default)."""

    def __init__(self, net: DescriptorNet, device: str = "cpu"):
        require_instance("DenseDescriptor net", net, DescriptorNet)
        self.net, self.device = net.to(device).eval(), device

    @property
    def dim(self) -> int:
        return self.net.config.descriptor_dim

    @classmethod
    def from_pretrained(cls, path: str | Path | None = None, device: str = "cpu") -> "DenseDescriptor":
        """Load weights from ``path`` (a .safetensors file or a folder holding model.safetensors); None:
        shipped."""
        p = Path(path) if path is not None else DEFAULT_WEIGHTS
        if p.is_dir():
            p = p / "model.safetensors"
        if not p.is_file():
            raise FileNotFoundError(
                f"no descriptor weights at {p}; train them with `lerobot-fold-descriptor train`"
            )
        try:
            with safe_open(str(p), framework="pt") as f:
                meta = f.metadata() or {}
        except Exception as exc:  # safetensors raises its own SafetensorError for a file that is not one
            raise ValueError(
                f"{p} is not a safetensors file ({exc}); give descriptor weights written by "
                "`lerobot-fold-descriptor train`, or None for the shipped ones"
            ) from None
        if meta.get("format") != "lerobot_fold.DescriptorNet":
            raise ValueError(f"{p} does not hold lerobot_fold descriptor weights (metadata {meta})")
        net = DescriptorNet(
            DescriptorNetConfig(
                descriptor_dim=int(meta["descriptor_dim"]), top_layer=int(meta.get("top_layer", 3))
            )
        )
        try:
            net.load_state_dict(load_file(str(p)))
        except RuntimeError as exc:
            raise ValueError(
                f"{p}'s tensors do not fit the descriptor network its metadata describes "
                f"({str(exc).splitlines()[0]}); retrain with `lerobot-fold-descriptor train`"
            ) from None
        return cls(net, device)

    @torch.no_grad()
    def compute(self, rgb: np.ndarray) -> np.ndarray:
        """Descriptors of every pixel, D(I) of Sec. III-A-2 of the paper: float32 H x W x D for an H x W x 3
        uint8 RGB frame."""
        x = torch.from_numpy(np.ascontiguousarray(require_rgb(rgb, "rgb"))).to(self.device)
        x = x.permute(2, 0, 1)[None].float().div(255.0)
        return self.net(x)[0].permute(1, 2, 0).cpu().numpy().astype(np.float32)

    @staticmethod
    def match(
        desc_a: np.ndarray, uv_a: np.ndarray, desc_b: np.ndarray, mask_b: np.ndarray | None = None
    ) -> np.ndarray:
        """For pixels ``uv_a`` (N x 2, u v) of image A, the pixel of B (N x 2) with the nearest descriptor
        (L2, Dense Object Nets' best match), searched over ``mask_b`` (H x W bool) or the whole image."""
        desc_a, desc_b = _require_descriptors("desc_a", desc_a), _require_descriptors("desc_b", desc_b)
        h, w, d = desc_b.shape
        if desc_a.shape[2] != d:
            raise ValueError(f"DenseDescriptor.match: desc_b has D = {d}, must be desc_a's {desc_a.shape[2]}")
        if desc_a.dtype != desc_b.dtype:  # torch compares descriptors of one dtype
            common = np.result_type(desc_a, desc_b)
            desc_a, desc_b = desc_a.astype(common), desc_b.astype(common)
        uv_a = require_pixels(uv_a, desc_a.shape[1], desc_a.shape[0], "DenseDescriptor.match uv_a")
        q = torch.from_numpy(desc_a[uv_a[:, 1], uv_a[:, 0]])
        flat = torch.from_numpy(desc_b.reshape(-1, d))
        if mask_b is not None:
            mask_b = require_mask(mask_b, "mask_b")
            if mask_b.shape != (h, w):
                raise ValueError(
                    f"DenseDescriptor.match: mask_b has shape {mask_b.shape}, must be desc_b's H x W {(h, w)}"
                )
        idx = np.arange(h * w) if mask_b is None else np.flatnonzero(mask_b)
        if len(idx) == 0:
            raise ValueError("mask_b selects no pixel of image B")
        best = torch.cdist(q, flat[idx]).argmin(1).numpy()
        pick = idx[best]
        return np.stack([pick % w, pick // w], -1)


def _require_descriptors(name: str, desc: np.ndarray) -> np.ndarray:
    """``desc`` as a finite H x W x D float array (`DenseDescriptor.compute`); ``ValueError`` otherwise."""
    a = np.asarray(desc)
    if a.ndim != 3 or 0 in a.shape or not np.issubdtype(a.dtype, np.floating):
        raise ValueError(
            f"DenseDescriptor.match: {name} must be float H x W x D descriptors (DenseDescriptor.compute), "
            f"got shape {a.shape}, dtype {a.dtype}"
        )
    if not np.all(np.isfinite(a)):
        raise ValueError(f"DenseDescriptor.match: {name} contains NaN or inf")
    return a
