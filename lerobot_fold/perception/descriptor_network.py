"""The descriptor network: a fully convolutional ResNet with stride-8 output, upsampled to full resolution.

The paper's Sec. III-A-2 fully convolutional backbone; "the reference code" below is Dense Object Nets'
(Florence et al., arXiv 1806.08756: pytorch-dense-correspondence).

torchvision's ResNet-18 built with ``weights=None`` (no ImageNet weights can be downloaded here; the
reference code starts from an ImageNet ResNet-34 with dilated last stages), up to ``layer3``. Its
``layer2`` (stride 8) and ``layer3`` (stride 16, a receptive field of about 200 pixels) outputs are
projected to 64 channels (1x1), the coarser one upsampled and added at stride 8 (as FCN-8s / FPN do:
context from most of the image at stride-8 detail); with ``top_layer=4`` the ``layer4`` output
(stride 32, the whole image in view) is added the same way, its projection starting at zero so a
network fine-tuned from ``top_layer=3`` weights starts where they were. A 3x3 and a 1x1 convolution
give D channels, and bilinear upsampling the input size. Input: float RGB in [0, 1] (N x 3 x H x W,
normalised inside); output N x D x H x W.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn
from torchvision.models import resnet18

from lerobot_fold.utils.validation import require_integer

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


@dataclass(frozen=True)
class DescriptorNetConfig:
    """Args:
    descriptor_dim: D (3 in the reference code's figures; 8 by default here: better matches, still small).
    top_layer: the deepest ResNet stage whose features are added: 3 (stride 16) or 4 (stride 32).
    """

    descriptor_dim: int = 8
    top_layer: int = 3

    def __post_init__(self):
        require_integer("DescriptorNetConfig", 1, descriptor_dim=self.descriptor_dim)
        if self.top_layer not in (3, 4):
            raise ValueError(f"top_layer={self.top_layer}; choose 3 or 4")


class DescriptorNet(nn.Module):
    def __init__(self, config: DescriptorNetConfig = DescriptorNetConfig()):
        super().__init__()
        self.config = config
        trunk = resnet18(weights=None)
        self.stem = nn.Sequential(
            trunk.conv1, trunk.bn1, trunk.relu, trunk.maxpool, trunk.layer1, trunk.layer2
        )
        self.layer3 = trunk.layer3
        self.lateral = nn.ModuleList(
            [nn.Conv2d(c, 64, kernel_size=1) for c in (128, 256, 512)[: config.top_layer - 1]]
        )
        if config.top_layer == 4:
            self.layer4 = trunk.layer4
            nn.init.zeros_(self.lateral[2].weight)
            nn.init.zeros_(self.lateral[2].bias)
        self.head = nn.Sequential(
            nn.Conv2d(64, 64, kernel_size=3, padding=1),
            nn.ReLU(inplace=True),
            nn.Conv2d(64, config.descriptor_dim, kernel_size=1),
        )
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        h, w = rgb.shape[-2:]
        c2 = self.stem((rgb - self.mean) / self.std)
        c3 = self.layer3(c2)
        x = self.lateral[0](c2) + self._up(self.lateral[1](c3), c2)
        if self.config.top_layer == 4:
            x = x + self._up(self.lateral[2](self.layer4(c3)), c2)
        with torch.autocast(
            rgb.device.type, enabled=False
        ):  # the descriptor itself in float32, under autocast too
            desc = self.head(x.float())
            return nn.functional.interpolate(desc, size=(h, w), mode="bilinear", align_corners=False)

    @staticmethod
    def _up(x: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        return nn.functional.interpolate(x, size=like.shape[-2:], mode="bilinear", align_corners=False)
