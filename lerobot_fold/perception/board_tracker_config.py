"""The board vertex tracker's parameters (`lerobot_fold.perception.board_vertices`): the Harris detector,
the snapping and planar fit of the first frame, and the panel-angle search of later frames."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot_fold.perception.garment_mask import GarmentMaskConfig
from lerobot_fold.utils.validation import (
    require_finite,
    require_in_range,
    require_instance,
    require_integer,
    require_non_negative,
    require_positive,
)


@dataclass(frozen=True)
class BoardTrackerConfig:
    """Args:
    prior_yaw: the board's expected yaw in the calibration frame (radians): the structure prior that
        resolves the outline rectangle's 180° ambiguity. None (the default): the camera looks on from
        behind the board, across it from the robot (the bottom panel faces the robot), so the board's
        +y axis points towards the camera; this holds in any calibration frame (the robot's base,
        the world).
    harris_*: `cv2.goodFeaturesToTrack` with the Harris detector (free parameter ``harris_k``) inside
        the board region (``harris_max_corners`` 0: no limit).
    snap_radius_px: a Harris corner within this distance of a predicted key point refines it.
    snap_plane_tolerance_m: a snapped corner, cast onto the board plane, is kept for the fit when it lies
        this close to its key point (board frame).
    refine_iterations: predict -> snap -> planar Kabsch rounds.
    plane_band_m: back-projected pixels within this distance of the median height are the board top.
    angle_coarse_deg, angle_track_deg: the coarse panel-angle grid step and its reach around the previous
        frame's angle (the whole sweep [0, π] when the panel is lost there).
    angle_fine_deg, angle_window_deg: the fine grid step and its reach around the coarse optimum.
    depth_tolerance_m: a sample agrees with the panel model when its measured depth is this close.
    min_samples: fewer agreeing samples keep the panel's previous angle (reported as not observed).
    size_tolerance: the fitted outline may differ from the known one by this fraction.
    """

    prior_yaw: float | None = None
    harris_max_corners: int = 300
    harris_quality: float = 0.005
    harris_min_distance_px: int = 4
    harris_block_size: int = 3
    harris_k: float = 0.04
    snap_radius_px: float = 6.0
    snap_plane_tolerance_m: float = 0.03
    refine_iterations: int = 3
    plane_band_m: float = 0.012
    angle_coarse_deg: float = 3.0
    angle_track_deg: float = 36.0
    angle_fine_deg: float = 0.2
    angle_window_deg: float = 3.0
    depth_tolerance_m: float = 0.012
    min_samples: int = 12
    size_tolerance: float = 0.1
    region: GarmentMaskConfig = field(default_factory=GarmentMaskConfig)

    def __post_init__(self):
        owner = "BoardTrackerConfig"
        if self.prior_yaw is not None:
            require_finite(owner, prior_yaw=self.prior_yaw)
        require_integer(
            owner, 0, harris_max_corners=self.harris_max_corners, refine_iterations=self.refine_iterations
        )
        require_integer(owner, 1, harris_block_size=self.harris_block_size, min_samples=self.min_samples)
        require_non_negative(
            owner,
            harris_min_distance_px=self.harris_min_distance_px,
            angle_track_deg=self.angle_track_deg,
            angle_window_deg=self.angle_window_deg,
            size_tolerance=self.size_tolerance,
        )
        require_positive(
            owner,
            harris_quality=self.harris_quality,
            harris_k=self.harris_k,
            snap_radius_px=self.snap_radius_px,
            snap_plane_tolerance_m=self.snap_plane_tolerance_m,
            plane_band_m=self.plane_band_m,
            angle_coarse_deg=self.angle_coarse_deg,
            angle_fine_deg=self.angle_fine_deg,
            depth_tolerance_m=self.depth_tolerance_m,
        )
        require_in_range(owner, "harris_quality", self.harris_quality, 0.0, 1.0)
        require_instance(f"{owner}.region", self.region, GarmentMaskConfig)
