"""Descriptor training speed: optimiser steps per second in float32 and in bfloat16 autocast.

Trains the default network on the scenes of a descriptor dataset (``lerobot-fold-descriptor
generate``) for a few steps in each precision, from the same initial weights, and prints steps per
second and the ratio (bfloat16 over float32), measured in the same run. The step includes sampling
pairs (correspondences, non-matches, augmentation), the forward and backward pass and Adam.

    .venv/bin/python benchmarks/descriptor_training_speed.py data/descriptor_eval_v2 [steps]
"""

import sys
import tempfile
import time

import torch

from lerobot_fold.descriptor.augmentation import AugmentConfig
from lerobot_fold.descriptor.dataset import load_scenes
from lerobot_fold.descriptor.training import DescriptorTrainConfig, DescriptorTrainer


def steps_per_second(scenes, precision: str, steps: int) -> float:
    cfg = DescriptorTrainConfig(
        steps=steps + 3,
        precision=precision,
        checkpoint_every=10**9,
        log_every=10**9,
        augment=AugmentConfig(enabled=True),
    )
    with tempfile.TemporaryDirectory() as out:
        trainer = DescriptorTrainer(scenes, cfg, out)
        trainer.train(stop_after=3)  # warm-up
        start = time.perf_counter()
        trainer.train(stop_after=steps)
        return steps / (time.perf_counter() - start)


def main() -> None:
    root, steps = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 40
    scenes = load_scenes(root)
    print(
        f"{len(scenes)} scenes, {sum(len(s.rgb) for s in scenes)} views, torch {torch.__version__}, "
        f"{torch.get_num_threads()} threads, {steps} steps each"
    )
    fp32 = steps_per_second(scenes, "fp32", steps)
    bf16 = steps_per_second(scenes, "bf16", steps)
    print(f"float32:  {fp32:.2f} steps/s")
    print(f"bfloat16: {bf16:.2f} steps/s = {bf16 / fp32:.2f}x float32")


if __name__ == "__main__":
    main()
