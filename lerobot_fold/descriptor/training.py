"""Training the dense descriptor on self-generated correspondences (Dense Object Nets' recipe: Florence et
al., arXiv 1806.08756), with the pixel-wise contrastive loss of the paper's Eq. (2) (Sec. III-A-2).

Each step draws image pairs: two views of one scene (matches on the board and the garment), or, with
probability ``cross_scene``, views of two scenes (matches on the bare board through the board frame:
the demonstrator's and the robot's boards are the same object). Matches come from
`correspondence.correspondences`; non-matches are random pixels of the second view away from the
true match. Adam (lr 3e-4, weight decay 1e-4, x0.9 every 250 steps: the reference settings but
the learning rate, which is 1e-4 there for an ImageNet-initialised trunk; ours starts from scratch).
Checkpoints (model.safetensors + training_state.pt) every ``checkpoint_every`` steps; ``resume``
continues from the last one exactly (model, optimiser, scheduler, random generators).
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load_file, save_file
from tqdm import tqdm

from lerobot_fold.descriptor.augmentation import PairAugmenter
from lerobot_fold.descriptor.correspondence import board_surface_mask, correspondences, workspace_mask
from lerobot_fold.descriptor.dataset import SceneViews
from lerobot_fold.descriptor.loss import pixelwise_contrastive_loss
from lerobot_fold.descriptor.train_config import DescriptorTrainConfig
from lerobot_fold.perception.descriptor_network import DescriptorNet


class PairSampler:
    """Random training pairs with matches and non-matches over in-memory scenes."""

    def __init__(self, scenes: list[SceneViews], cfg: DescriptorTrainConfig, rng: np.random.Generator):
        if not scenes or min(len(s.rgb) for s in scenes) < 2:
            raise ValueError("the descriptor needs scenes with at least two views each")
        self.scenes, self.cfg, self.rng = scenes, cfg, rng
        self.augment = PairAugmenter(cfg.augment, rng) if cfg.augment.enabled else None

        def pixels(mask: np.ndarray) -> np.ndarray:  # int16: thousands of views' pixel lists stay in memory
            return np.argwhere(mask)[:, ::-1].astype(np.int16)

        self.work = [
            [
                pixels(workspace_mask(d, s.K, T, s.board_pose))
                for d, T in zip(s.depth, s.T_world_cam, strict=True)
            ]
            for s in scenes
        ]
        self.board = [
            [
                pixels(board_surface_mask(d, s.K, T, s.board_pose))
                for d, T in zip(s.depth, s.T_world_cam, strict=True)
            ]
            for s in scenes
        ]

    def sample(self):
        """(rgb_a, rgb_b, matches_a, matches_b, non_matches_a, non_matches_b), pixels as (u, v) int
        arrays."""
        cfg, rng = self.cfg, self.rng
        for _ in range(50):
            sa = int(rng.integers(len(self.scenes)))
            cross = len(self.scenes) > 1 and rng.random() < cfg.cross_scene
            sb = int(rng.choice([i for i in range(len(self.scenes)) if i != sa])) if cross else sa
            A, B = self.scenes[sa], self.scenes[sb]
            i = int(rng.integers(len(A.rgb)))
            j = int(rng.integers(len(B.rgb)))
            if sa == sb and i == j:
                continue
            pool = (self.board if cross else self.work)[sa][i]
            if len(pool) < 50:
                continue
            uv = pool[rng.integers(len(pool), size=min(cfg.matches * 3, len(pool)))].astype(np.int64)
            ua, ub = correspondences(
                uv,
                A.depth[i],
                A.T_world_cam[i],
                B.depth[j],
                B.T_world_cam[j],
                A.K,
                board_a=A.board_pose if cross else None,
                board_b=B.board_pose if cross else None,
            )
            if len(ua) < 20:
                continue
            ua, ub = ua[: cfg.matches], np.round(ub[: cfg.matches]).astype(int)
            ub[:, 0] = np.clip(ub[:, 0], 0, B.K.width - 1)
            ub[:, 1] = np.clip(ub[:, 1], 0, B.K.height - 1)
            n = cfg.non_matches_per_match
            na, true_b = np.repeat(ua, n, axis=0), np.repeat(ub, n, axis=0)
            nb = sample_non_matches(true_b, self.work[sb][j], B.K.width, B.K.height, cfg, rng)
            far = np.linalg.norm(nb - true_b, axis=1) >= cfg.min_non_match_px
            pair = A.rgb[i], B.rgb[j], ua, ub, na[far], nb[far]
            if self.augment is not None:
                pair = self.augment(*pair)
                if len(pair[2]) < 20:
                    continue
            return pair
        raise RuntimeError(
            "no view pair with enough correspondences in 50 draws: are the depth and poses right?"
        )


def sample_non_matches(
    true_b: np.ndarray,
    board_b: np.ndarray,
    width: int,
    height: int,
    cfg: DescriptorTrainConfig,
    rng: np.random.Generator,
) -> np.ndarray:
    """One non-match pixel (u, v) in view B per row of ``true_b`` (the true matches, repeated).

    A share (``cfg.masked_non_match_share``) from B's board region ``board_b`` (N x 2 pixels), a share
    (``cfg.local_non_match_share``) at ``min_non_match_px`` to ``local_radius_px`` from the true match,
    the rest anywhere in the ``width`` x ``height`` image.
    """
    shares = (cfg.masked_non_match_share, cfg.local_non_match_share)  # DescriptorTrainConfig checked them
    n = len(true_b)
    kind = rng.random(n)
    masked = (kind < shares[0]) & (len(board_b) > 0)
    local = (kind >= shares[0]) & (kind < sum(shares))
    nb = np.stack([rng.integers(width, size=n), rng.integers(height, size=n)], -1)
    nb[masked] = board_b[rng.integers(max(len(board_b), 1), size=int(masked.sum()))]
    r = rng.uniform(
        cfg.min_non_match_px, max(cfg.local_radius_px, cfg.min_non_match_px), size=int(local.sum())
    )
    a = rng.uniform(0, 2 * np.pi, size=len(r))
    nb[local] = np.round(true_b[local] + np.column_stack([r * np.cos(a), r * np.sin(a)])).astype(int)
    nb[:, 0] = np.clip(nb[:, 0], 0, width - 1)
    nb[:, 1] = np.clip(nb[:, 1], 0, height - 1)
    return nb


def to_tensor(rgb: np.ndarray, device: str) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(rgb)).to(device).permute(2, 0, 1).float().div(255.0)


class DescriptorTrainer:
    def __init__(self, scenes: list[SceneViews], cfg: DescriptorTrainConfig, output_dir: str | Path):
        self.cfg, self.out = cfg, Path(output_dir)
        if cfg.threads > 0:
            torch.set_num_threads(cfg.threads)
        torch.manual_seed(cfg.seed)
        self.rng = np.random.default_rng(cfg.seed)
        self.sampler = PairSampler(scenes, cfg, self.rng)
        self.net = DescriptorNet(cfg.net).to(cfg.device)
        if cfg.init_weights:
            from lerobot_fold.perception.descriptor import DenseDescriptor

            start = DenseDescriptor.from_pretrained(
                None if cfg.init_weights == "shipped" else cfg.init_weights
            ).net
            if start.config.descriptor_dim != cfg.net.descriptor_dim:
                raise ValueError(
                    f"init_weights={cfg.init_weights!r} has D = {start.config.descriptor_dim}, the"
                    f" network is configured with D = {cfg.net.descriptor_dim}:"
                    " set --train.net.descriptor_dim"
                )
            missing, unexpected = self.net.load_state_dict(start.state_dict(), strict=False)
            if unexpected or any(not k.startswith(("layer4.", "lateral.2.")) for k in missing):
                raise ValueError(
                    f"init_weights={cfg.init_weights!r} does not fit this network (missing {missing}, "
                    f"unexpected {unexpected}); --train.net.top_layer may only grow from 3 to 4"
                )
        self.opt = torch.optim.Adam(self.net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        self.sched = torch.optim.lr_scheduler.StepLR(self.opt, cfg.lr_decay_every, cfg.lr_decay)
        self.step = 0
        self.logger = self._logger()

    def _logger(self):
        from torchrl.record.loggers import CSVLogger, TensorboardLogger

        if self.cfg.logger == "tensorboard":
            return TensorboardLogger("descriptor", log_dir=str(self.out / "logs"))
        return CSVLogger("descriptor", log_dir=str(self.out / "logs"))  # the config admits csv or tensorboard

    def checkpoints(self) -> list[Path]:
        return sorted((self.out / "checkpoints").glob("step_*"))

    def save(self) -> Path:
        d = self.out / "checkpoints" / f"step_{self.step:06d}"
        d.mkdir(parents=True, exist_ok=True)
        save_descriptor(self.net, d / "model.safetensors")
        torch.save(
            {
                "step": self.step,
                "opt": self.opt.state_dict(),
                "sched": self.sched.state_dict(),
                "rng": self.rng.bit_generator.state,
                "torch_rng": torch.get_rng_state(),
            },
            d / "training_state.pt",
        )
        return d

    def resume(self) -> int:
        ckpts = self.checkpoints()
        if not ckpts:
            raise FileNotFoundError(f"no checkpoint under {self.out / 'checkpoints'} to resume from")
        last = ckpts[-1]
        self.net.load_state_dict(load_file(last / "model.safetensors"))
        state = torch.load(last / "training_state.pt", weights_only=False)
        self.opt.load_state_dict(state["opt"])
        self.sched.load_state_dict(state["sched"])
        self.rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])
        self.step = int(state["step"])
        return self.step

    def train(self, stop_after: int | None = None) -> dict:
        cfg = self.cfg
        self.net.train()
        start, t0, history = self.step, time.perf_counter(), []
        end = cfg.steps if stop_after is None else min(cfg.steps, self.step + stop_after)
        bar = tqdm(total=end - self.step, desc="descriptor", unit="step")
        while self.step < end:
            batch = [self.sampler.sample() for _ in range(cfg.pairs_per_step)]
            imgs = torch.stack([to_tensor(x, cfg.device) for a, b, *_ in batch for x in (a, b)])
            with torch.autocast(
                torch.device(cfg.device).type, dtype=torch.bfloat16, enabled=cfg.precision == "bf16"
            ):
                desc = self.net(imgs)
            losses, parts = [], []
            for k, (_, _, ma, mb, na, nb) in enumerate(batch):
                t = lambda a: torch.from_numpy(a).to(cfg.device)  # noqa: E731
                loss, info = pixelwise_contrastive_loss(
                    desc[2 * k], desc[2 * k + 1], t(ma), t(mb), t(na), t(nb), cfg.loss
                )
                losses.append(loss)
                parts.append(info)
            loss = torch.stack(losses).mean()
            if not torch.isfinite(loss):
                raise FloatingPointError(
                    f"descriptor loss is {loss.item()} at step {self.step}; lower --lr or check the data"
                )
            self.opt.zero_grad()
            loss.backward()
            self.opt.step()
            self.sched.step()
            self.step += 1
            bar.update(1)
            if self.step % cfg.log_every == 0 or self.step == end:
                rec = {
                    "loss": float(loss.detach()),
                    "match": float(np.mean([p["match"] for p in parts])),
                    "non_match": float(np.mean([p["non_match"] for p in parts])),
                    "hard_negative_share": float(
                        np.mean([p["hard_negatives"] / max(p["non_matches"], 1) for p in parts])
                    ),
                    "lr": self.sched.get_last_lr()[0],
                }
                for k, v in rec.items():
                    self.logger.log_scalar(k, v, step=self.step)
                history.append({"step": self.step, **rec})
                bar.set_postfix(loss=f"{rec['loss']:.4f}")
            if self.step % cfg.checkpoint_every == 0 or self.step == end:
                self.save()
        bar.close()
        return {
            "steps": self.step,
            "steps_this_run": self.step - start,
            "seconds": time.perf_counter() - t0,
            "history": history,
        }


def save_descriptor(net: DescriptorNet, path: str | Path) -> None:
    """Weights as safetensors, with the descriptor dimension in the metadata."""
    save_file(
        {k: v.detach().cpu().contiguous() for k, v in net.state_dict().items()},
        str(path),
        metadata={
            "descriptor_dim": str(net.config.descriptor_dim),
            "top_layer": str(net.config.top_layer),
            "format": "lerobot_fold.DescriptorNet",
        },
    )


def write_summary(out: Path, cfg: DescriptorTrainConfig, result: dict, extra: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "train_summary.json").write_text(
        json.dumps(
            {"config": asdict(cfg), **extra, **{k: v for k, v in result.items() if k != "history"}},
            indent=2,
            default=str,
        )
        + "\n"
    )
    logging.info("descriptor: %d steps in %.0f s -> %s", result["steps"], result["seconds"], out)
