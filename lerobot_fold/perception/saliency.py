"""Spectral residual saliency (Hou & Zhang, "Saliency Detection: A Spectral Residual Approach", CVPR 2007),
in numpy + OpenCV: the static saliency map S_t of the paper's Sec. III-B.

Variant: OpenCV-contrib's ``StaticSaliencySpectralResidual`` (the de-facto reference; opencv-contrib
cannot be installed beside LeRobot's OpenCV): grey image resized to 64 x 64 (bilinear), DFT,
L = log(|F| + 1), R = L − mean3x3(L), inverse DFT of exp(R + iP), magnitude, squared (as in the
paper), Gaussian blur (5 x 5, σ = 8) at 64 x 64, resized back (bilinear), normalised by its maximum.
"""

from __future__ import annotations

import cv2
import numpy as np

from lerobot_fold.perception.images import require_gray_or_rgb

WORKING_SIZE = 64


def spectral_residual_saliency(image: np.ndarray, working_size: int = WORKING_SIZE) -> np.ndarray:
    """Saliency of an H x W (x 3) uint8 image: float32 H x W in [0, 1] (1 at the most salient pixel).

    S_t of Sec. III-B of the paper, by Hou & Zhang's spectral residual (CVPR 2007).

    A constant image (no spectral residual anywhere) gives all zeros.
    """
    if isinstance(working_size, bool) or not isinstance(working_size, (int, np.integer)) or working_size < 8:
        raise ValueError(
            f"working_size={working_size!r} must be an integer >= 8 (pixels of the square the "
            "spectrum is taken on; the paper's 64 is the default)"
        )
    grey = require_gray_or_rgb(image)
    h, w = grey.shape
    small = cv2.resize(grey, (working_size, working_size), interpolation=cv2.INTER_LINEAR).astype(np.float64)
    spectrum = np.fft.fft2(small)
    log_amplitude = np.log(np.abs(spectrum) + 1.0)
    phase = np.angle(spectrum)
    residual = log_amplitude - cv2.blur(log_amplitude, (3, 3), borderType=cv2.BORDER_REPLICATE)
    recon = np.abs(np.fft.ifft2(np.exp(residual + 1j * phase))) ** 2
    recon = cv2.GaussianBlur(recon, (5, 5), 8)
    if np.ptp(small) == 0:
        return np.zeros((h, w), np.float32)
    full = np.maximum(cv2.resize(recon.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR), 0.0)
    return full / full.max()
