"""The pinhole intrinsics (fx, fy, cx, cy, pixels) of a connected LeRobot camera, for the robot to send.

A `ReplayCamera` gives its recording's; a `RealSenseCamera` its colour stream's, read from its running
pyrealsense2 pipeline profile (LeRobot 0.6.1 keeps it as ``rs_profile``) and turned with the camera's
``rotation`` as its frames are. Any other camera reports none: the robot config gives them.
"""

from __future__ import annotations

from lerobot_robot_ur5.replay_camera import ReplayCamera

FLAG = "--robot.camera_intrinsics='{workspace: [fx, fy, cx, cy]}'"


def rotated(intrinsics: tuple[float, float, float, float], width: int, height: int, rotation: int | None):
    """``intrinsics`` of a ``width`` x ``height`` image after ``cv2.rotate(image, rotation)``."""
    import cv2

    fx, fy, cx, cy = intrinsics
    if rotation == cv2.ROTATE_90_CLOCKWISE:  # (u, v) -> (height - 1 - v, u)
        return fy, fx, height - 1 - cy, cx
    if rotation == cv2.ROTATE_90_COUNTERCLOCKWISE:  # (u, v) -> (v, width - 1 - u)
        return fy, fx, cy, width - 1 - cx
    if rotation == cv2.ROTATE_180:
        return fx, fy, width - 1 - cx, height - 1 - cy
    return fx, fy, cx, cy


def camera_intrinsics(camera) -> tuple[float, float, float, float]:
    """fx, fy, cx, cy (pixels) of the frames a connected ``camera`` serves (`read_latest`)."""
    if isinstance(camera, ReplayCamera):
        return camera.intrinsics
    from lerobot.cameras.realsense.camera_realsense import RealSenseCamera  # pyrealsense2 is optional

    if isinstance(camera, RealSenseCamera):
        if not camera.is_connected:
            raise ConnectionError(f"{camera} is not connected: connect it before reading its intrinsics")
        if not camera.use_rgb:
            raise ValueError(f"{camera} streams no colour (use_rgb=False); give the intrinsics: {FLAG}")
        import pyrealsense2 as rs

        stream = camera.rs_profile.get_stream(rs.stream.color).as_video_stream_profile()
        k = stream.get_intrinsics()
        raw = float(k.fx), float(k.fy), float(k.ppx), float(k.ppy)
        return rotated(raw, int(k.width), int(k.height), camera.rotation)
    raise ValueError(
        f"{type(camera).__name__} does not report its intrinsics; give them in the robot config: {FLAG}"
    )
