"""The descriptor network: a stride-8 fully convolutional ResNet trunk, upsampled to full resolution.

torchvision's ResNet-18 built with ``weights=None`` (no ImageNet weights can be downloaded here; the
reference code starts from ImageNet ResNet-34), cut after ``layer2`` (stride 8, 128 channels), a
1x1 convolution to D channels, bilinear upsampling to the input size. Input: float RGB in [0, 1]
(N x 3 x H x W, normalised inside); output N x D x H x W.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn
from torchvision.models import resnet18

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


@dataclass(frozen=True)
class DescriptorNetConfig:
    """Args: descriptor_dim: D (3 in the reference code's figures; 8 by default here: better matches, still small)."""

    descriptor_dim: int = 8


class DescriptorNet(nn.Module):
    def __init__(self, config: DescriptorNetConfig = DescriptorNetConfig()):
        super().__init__()
        self.config = config
        trunk = resnet18(weights=None)
        self.trunk = nn.Sequential(trunk.conv1, trunk.bn1, trunk.relu, trunk.maxpool, trunk.layer1, trunk.layer2)
        self.head = nn.Conv2d(128, config.descriptor_dim, kernel_size=1)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        h, w = rgb.shape[-2:]
        x = self.head(self.trunk((rgb - self.mean) / self.std))
        return nn.functional.interpolate(x, size=(h, w), mode="bilinear", align_corners=False)
