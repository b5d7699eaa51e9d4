"""The TCN baseline (Sermanet et al. 2018, arXiv 1704.06888; the paper's Sec. IV-B): a multi-view
time-contrastive network and the imitation reward the paper compares against.

- `TCN`: a trunk (convolutions trained here: ImageNet-pretrained Inception weights cannot be
  downloaded, docs/deviations.md) and the TCN paper's head: two convolutional layers, a spatial
  softmax (`spatial_softmax`) and a fully connected layer to a 32-D embedding.
- `sample_triplets`: anchor and positive are the same instant seen from two synchronised viewpoints,
  the negative the anchor's view at another time (at least ``min_gap`` frames away).
- `tcn_reward`: R = -alpha ||z_E - z_R||^2 - beta sqrt(gamma + ||z_E - z_R||^2), alpha = 0.8,
  beta = 0.001, gamma = 1e-5 (the paper's); its cost is -R.
- `alignment_error`: how well embeddings align an execution with the demonstration in time (the
  nearest demonstration frame's phase against the execution's own).
- `save_tcn` / `load_tcn`: a folder of ``model.safetensors`` and ``tcn_config.json``; `shipped_tcn`:
  the folder shipped for a fold (``lerobot_fold/baselines/weights/<fold>``, no download at run time).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from lerobot_fold.utils.validation import require_at_least

EMBEDDING_DIM = 32
ALPHA, BETA, GAMMA = 0.8, 0.001, 1e-5
SHIPPED_WEIGHTS = Path(__file__).resolve().parent / "weights"


def spatial_softmax(features: torch.Tensor) -> torch.Tensor:
    """Expected image coordinates of each channel's softmax over its pixels: [B, C, H, W] -> [B, 2C]
    as (x_1, y_1, x_2, y_2, ...) in [-1, 1] (x along the width)."""
    b, c, h, w = features.shape
    weights = torch.softmax(features.reshape(b, c, h * w), dim=-1).reshape(b, c, h, w)
    ys = torch.linspace(-1.0, 1.0, h, device=features.device, dtype=features.dtype)
    xs = torch.linspace(-1.0, 1.0, w, device=features.device, dtype=features.dtype)
    x = (weights.sum(dim=2) * xs).sum(dim=-1)
    y = (weights.sum(dim=3) * ys).sum(dim=-1)
    return torch.stack([x, y], dim=-1).reshape(b, 2 * c)


@dataclass
class TCNConfig:
    """Args:
    embedding_dim: the embedding's size (the paper's 32).
    trunk_channels: the trunk's convolution widths (each halves the resolution).
    head_channels: the head's two convolutions before the spatial softmax.
    image_height, image_width: frames are resized to this before the trunk.
    """

    embedding_dim: int = EMBEDDING_DIM
    trunk_channels: tuple[int, ...] = (32, 64, 128)
    head_channels: tuple[int, int] = (64, 32)
    image_height: int = 96
    image_width: int = 128

    def __post_init__(self):
        require_at_least(
            "TCNConfig",
            1,
            embedding_dim=self.embedding_dim,
            image_height=self.image_height,
            image_width=self.image_width,
        )
        if not self.trunk_channels or len(self.head_channels) != 2:
            raise ValueError(
                f"TCNConfig: trunk_channels={self.trunk_channels} must not be empty and "
                f"head_channels={self.head_channels} must hold two widths"
            )


class TCN(nn.Module):
    """Frames [B, 3, H, W] (float in [0, 1], or uint8) -> embeddings [B, embedding_dim]."""

    def __init__(self, config: TCNConfig | None = None):
        super().__init__()
        self.config = config = config or TCNConfig()
        layers, width = [], 3
        for out in config.trunk_channels:
            layers += [
                nn.Conv2d(width, out, 3, stride=2, padding=1),
                nn.GroupNorm(8 if out % 8 == 0 else 1, out),
                nn.ReLU(inplace=True),
            ]
            width = out
        self.trunk = nn.Sequential(*layers)
        c1, c2 = config.head_channels
        self.head = nn.Sequential(
            nn.Conv2d(width, c1, 3, padding=1), nn.ReLU(inplace=True), nn.Conv2d(c1, c2, 3, padding=1)
        )
        self.fc = nn.Linear(2 * c2, config.embedding_dim)

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        x = frames.float() / 255.0 if frames.dtype == torch.uint8 else frames
        size = (self.config.image_height, self.config.image_width)
        if tuple(x.shape[-2:]) != size:
            x = nn.functional.interpolate(x, size=size, mode="bilinear", align_corners=False)
        return self.fc(spatial_softmax(self.head(self.trunk(x))))


def tcn_reward(
    z_demo: np.ndarray | torch.Tensor,
    z_robot: np.ndarray | torch.Tensor,
    alpha: float = ALPHA,
    beta: float = BETA,
    gamma: float = GAMMA,
):
    """R_t = -alpha ||z_E - z_R||^2 - beta sqrt(gamma + ||z_E - z_R||^2) over the last axis (the TCN
    imitation reward as the paper sets it); the cost is -R."""
    lib = torch if isinstance(z_demo, torch.Tensor) else np
    d2 = ((z_demo - z_robot) ** 2).sum(-1)
    return -alpha * d2 - beta * lib.sqrt(gamma + d2)


def sample_triplets(
    videos: list[np.ndarray], batch: int, min_gap: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(anchors, positives, negatives) [batch, 3, H, W] uint8 from multi-view episodes ``videos``
    (each [T, V, 3, H, W], V >= 2 synchronised views): the anchor and positive share an instant in two
    different views, the negative is the anchor's view ``min_gap`` or more frames away."""
    usable = [v for v in videos if v.shape[0] > min_gap and v.shape[1] >= 2]
    if not usable:
        raise ValueError(
            f"no episode has two views and more than min_gap={min_gap} frames: record each with "
            "two cameras (time-contrastive training needs synchronised viewpoints)"
        )
    out = [], [], []
    for _ in range(batch):
        video = usable[rng.integers(len(usable))]
        n, views = video.shape[:2]
        t = int(rng.integers(n))
        va, vp = rng.choice(views, size=2, replace=False)
        far = np.flatnonzero(np.abs(np.arange(n) - t) >= min_gap)
        tn = int(rng.choice(far))
        for dst, frame in zip(out, (video[t, va], video[t, vp], video[tn, va]), strict=True):
            dst.append(frame)
    return tuple(np.stack(x) for x in out)


@dataclass
class TCNTrainConfig:
    """Args: steps, batch, lr: Adam on the triplet loss; margin: its margin; min_gap: frames between an
    anchor and its negative; seed: the triplets' and the weights' seed."""

    steps: int = 2000
    batch: int = 32
    lr: float = 1e-3
    margin: float = 0.2
    min_gap: int = 5
    seed: int = 0

    def __post_init__(self):
        require_at_least("TCNTrainConfig", 1, steps=self.steps, batch=self.batch, min_gap=self.min_gap)


def train_tcn(
    videos: list[np.ndarray],
    config: TCNTrainConfig,
    model: TCN | None = None,
    progress: bool = True,
    device: str = "cpu",
) -> tuple[TCN, list[float]]:
    """Fit ``model`` (a new `TCN` by default) to the multi-view episodes ``videos`` with the
    time-contrastive triplet loss; returns it and the loss per step. A non-finite loss stops with an
    error naming the step."""
    torch.manual_seed(config.seed)
    model = (model or TCN()).to(device).train()
    optimiser = torch.optim.Adam(model.parameters(), lr=config.lr)
    loss_fn = nn.TripletMarginLoss(margin=config.margin)
    rng, losses = np.random.default_rng(config.seed), []
    for step in tqdm(range(config.steps), desc="TCN", disable=not progress):
        a, p, n = (
            torch.as_tensor(x, device=device)
            for x in sample_triplets(videos, config.batch, config.min_gap, rng)
        )
        loss = loss_fn(model(a), model(p), model(n))
        if not torch.isfinite(loss):
            raise FloatingPointError(
                f"TCN training: the triplet loss is {loss.item()} at step {step}; lower --lr"
            )
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        losses.append(loss.item())
    return model.eval(), losses


@torch.no_grad()
def embed(model: TCN, frames: np.ndarray, batch: int = 64, device: str = "cpu") -> np.ndarray:
    """Embeddings [T, D] of frames [T, 3, H, W] (uint8)."""
    model = model.to(device).eval()
    out = [
        model(torch.as_tensor(frames[i : i + batch], device=device)).cpu().numpy()
        for i in range(0, len(frames), batch)
    ]
    return np.concatenate(out) if out else np.zeros((0, model.config.embedding_dim), np.float32)


def phase_error(distance: np.ndarray) -> float:
    """Mean |phase of the nearest demonstration frame - the execution frame's own phase| over the
    execution, from a distance matrix [N demonstration frames, M execution frames]; phases in [0, 1]
    (0: aligned; about 1/3 for a representation that carries no time)."""
    n, m = distance.shape
    if n < 2 or m < 2:
        raise ValueError(
            f"alignment needs two frames or more on each side (demonstration {n}, execution {m})"
        )
    nearest = np.argmin(distance, axis=0)
    return float(np.abs(nearest / (n - 1) - np.arange(m) / (m - 1)).mean())


def alignment_error(z_demo: np.ndarray, z_exec: np.ndarray) -> float:
    """`phase_error` under the embedding's squared distance (the TCN reward's term)."""
    return phase_error(((z_demo[:, None, :] - z_exec[None, :, :]) ** 2).sum(-1))


def save_tcn(model: TCN, folder: Path) -> Path:
    """Write ``model`` as ``folder/model.safetensors`` and ``folder/tcn_config.json``."""
    from safetensors.torch import save_file

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    save_file(
        {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()},
        folder / "model.safetensors",
    )
    (folder / "tcn_config.json").write_text(json.dumps(asdict(model.config), indent=1))
    return folder


def load_tcn(folder: Path) -> TCN:
    """The TCN `save_tcn` wrote to ``folder`` (in eval mode)."""
    from safetensors.torch import load_file

    path = Path(folder)
    if not (path / "model.safetensors").exists() or not (path / "tcn_config.json").exists():
        raise FileNotFoundError(
            f"{path} holds no TCN (model.safetensors and tcn_config.json): run "
            "lerobot-fold-tcn train --output_dir=... first"
        )
    config = json.loads((path / "tcn_config.json").read_text())
    model = TCN(TCNConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in config.items()}))
    model.load_state_dict(load_file(path / "model.safetensors"))
    return model.eval()


def shipped_tcn(task: str) -> Path:
    """The TCN weights shipped for the fold ``task``; FileNotFoundError naming how to make them."""
    folder = SHIPPED_WEIGHTS / task
    if not (folder / "model.safetensors").exists():
        have = (
            sorted(p.name for p in SHIPPED_WEIGHTS.iterdir() if p.is_dir())
            if SHIPPED_WEIGHTS.exists()
            else []
        )
        raise FileNotFoundError(
            f"no TCN weights ship for {task} (shipped: {have}): record and train them with "
            f"lerobot-fold-tcn record --task={task} --root=data/tcn_{task} and lerobot-fold-tcn "
            f"train --root=data/tcn_{task} --output_dir=<folder>, then pass "
            "--tcn_model=<folder> to lerobot-fold-train"
        )
    return folder
