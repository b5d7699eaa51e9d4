"""`--robot.cameras='{workspace: {type: fold_replay, root: <dataset>}}'`: a LeRobot camera that replays
one recorded episode's RGB-D frames, so the real-arm plugin runs (in dry run) without a camera.

The frames are ``observation.images.<camera>`` (RGB) and ``observation.images.<camera>_depth`` (as
`lerobot-record` names a robot's ``<camera>_depth``; ``observation.depth.<camera>`` as the expert
recordings name it) of a local LeRobot v3 dataset, decoded on `connect`. Each read serves the next
frame; each stream gets every frame once, in order, so a colour read and a depth read per step stay
one capture, as a RealSense's do. At the episode's end the replay starts again (``loop``) or holds the
last frame. Depth comes back as RealSenseCamera gives it: H x W x 1 uint16 millimetres.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from threading import Lock

import numpy as np
from lerobot.cameras import Camera, CameraConfig
from lerobot.utils.decorators import check_if_already_connected, check_if_not_connected
from lerobot.utils.errors import DeviceNotConnectedError

from lerobot_fold.geometry.layout import INTRINSICS_NAMES

logger = logging.getLogger(__name__)
DECODE_CHUNK = 100  # video frames decoded per call: bounds the decoder's copy of the episode


def depth_keys(camera: str) -> tuple[str, str]:
    """The features a recorded depth of ``camera`` may have, in the order they are looked for."""
    return f"observation.images.{camera}_depth", f"observation.depth.{camera}"


@CameraConfig.register_subclass("fold_replay")
@dataclass
class ReplayCameraConfig(CameraConfig):
    """Args:
    root: folder of a local LeRobot v3 dataset (meta/, data/, videos/); the Hub is never asked.
    repo_id: the dataset's name for LeRobotDataset; default ``local/<root's folder name>``.
    camera: the recorded camera's name: its features are ``observation.images.<camera>`` and its depth.
    episode: the episode replayed (0-based).
    loop: at the episode's end, replay again from its first frame (else hold the last frame).
    use_depth: serve the recorded depth too (`read_depth`, `read_latest_depth`).
    fps, width, height: the recording's when left out; when given they must be the recording's.
    """

    root: Path
    repo_id: str | None = None
    camera: str = "workspace"
    episode: int = 0
    loop: bool = True
    use_depth: bool = True

    def __post_init__(self) -> None:
        from lerobot_fold.utils.datasets import check_local_dataset

        self.root = Path(self.root)
        if self.repo_id is None:
            self.repo_id = f"local/{self.root.name}"
        where = f"fold_replay camera {self.camera!r}"
        info = check_local_dataset(self.root, videos=False, arg=f"{where}: root")
        total = int(info["total_episodes"])
        if not 0 <= self.episode < total:
            raise ValueError(
                f"{where}: episode={self.episode} is not in {self.root}, which has {total} episode(s) "
                f"(0..{total - 1}); pick one of them"
            )
        features = info["features"]
        color = f"observation.images.{self.camera}"
        if color not in features:
            recorded = sorted(
                k.removeprefix("observation.images.")
                for k, f in features.items()
                if k.startswith("observation.images.") and f.get("shape", [0, 0, 0])[-1] == 3
            )
            raise ValueError(
                f"{where}: {self.root} has no {color} (episode {self.episode}); its colour cameras are "
                f"{recorded}: set camera to one of them"
            )
        height, width = features[color]["shape"][:2]
        if self.use_depth:
            key = self.depth_key(features)
            if tuple(features[key]["shape"][:2]) != (height, width):
                raise ValueError(
                    f"{where}: {self.root}'s {key} is {features[key]['shape'][:2]} (H x W) but {color} is "
                    f"{[height, width]}; the replay serves depth aligned to colour: set use_depth=false"
                )
        for name, value in (("fps", int(info["fps"])), ("width", int(width)), ("height", int(height))):
            given = getattr(self, name)
            if given is None:
                setattr(self, name, value)
            elif given != value:
                raise ValueError(
                    f"{where}: {name}={given} but {self.root} recorded {color} at {name} {value}; "
                    f"leave {name} out to take the recording's, or replay a recording made at {given}"
                )

    def depth_key(self, features: dict) -> str:
        """The recorded depth feature of `camera` among a dataset's ``features``."""
        for key in depth_keys(self.camera):
            if key in features:
                return key
        raise ValueError(
            f"fold_replay camera {self.camera!r}: {self.root} has no depth for it (episode {self.episode}; "
            f"looked for {' and '.join(depth_keys(self.camera))}); set use_depth=false to replay colour "
            "only, or record with depth (the RealSense's use_depth: true)"
        )


def intrinsics_entries(features: dict, camera: str) -> tuple[str, list[int]] | None:
    """(feature, indices of fx, fy, cx, cy) of ``camera``'s recorded intrinsics, or None: entries
    ``<camera>.fx.pos`` .. (or ``<camera>.fx`` ..) of ``observation.state``, else the feature
    ``observation.intrinsics.<camera>`` (entries named ``<camera>.fx`` or ``fx`` .., else in that order)."""

    def find(key: str, patterns: tuple[str, ...]) -> tuple[str, list[int]] | None:
        names = (features.get(key) or {}).get("names")
        names = names if isinstance(names, list) else []
        for pattern in patterns:
            wanted = [pattern.format(camera=camera, name=n) for n in INTRINSICS_NAMES]
            if all(w in names for w in wanted):
                return key, [names.index(w) for w in wanted]
        return None

    found = find("observation.state", ("{camera}.{name}.pos", "{camera}.{name}"))
    key = f"observation.intrinsics.{camera}"
    found = found or find(key, ("{camera}.{name}", "{name}", "{camera}.{name}.pos"))
    if found is None and key in features and tuple(features[key]["shape"]) == (len(INTRINSICS_NAMES),):
        found = key, list(range(len(INTRINSICS_NAMES)))
    return found


class ReplayCamera(Camera):
    """Serves a recorded episode's frames (`ReplayCameraConfig`) through LeRobot's Camera interface."""

    def __init__(self, config: ReplayCameraConfig):
        super().__init__(config)
        self.config = config
        self.use_depth = config.use_depth
        self._color: np.ndarray | None = None  # N x H x W x 3 uint8
        self._depth: np.ndarray | None = None  # N x H x W x 1 uint16, mm
        self._intrinsics: tuple[float, float, float, float] | None = None
        self._index = -1  # the frame being served
        self._served: set[str] = set()  # the streams that have had it
        self._ended = False  # loop=False and the last frame was served
        self._lock = Lock()

    def __str__(self) -> str:
        return f"{self.__class__.__name__}({self.config.root}, episode {self.config.episode})"

    @property
    def is_connected(self) -> bool:
        return self._color is not None

    @staticmethod
    def find_cameras() -> list[dict]:
        return []

    @property
    def num_frames(self) -> int:
        """The episode's number of frames (after `connect`)."""
        return 0 if self._color is None else len(self._color)

    @check_if_already_connected
    def connect(self, warmup: bool = True) -> None:
        """Decode the episode (``warmup`` does nothing: a replay needs none)."""
        from lerobot_fold.utils.datasets import open_local_dataset

        cfg = self.config
        where = f"fold_replay camera {cfg.camera!r}: root"
        ds = open_local_dataset(cfg.repo_id, cfg.root, episodes=[cfg.episode], arg=where)
        if len(ds) == 0:
            raise ValueError(f"{where}={cfg.root}: episode {cfg.episode} has no frames; replay another one")
        color = _decode(ds, f"observation.images.{cfg.camera}", cfg.episode)
        depth = _decode(ds, cfg.depth_key(ds.meta.features), cfg.episode) if cfg.use_depth else None
        entries = intrinsics_entries(ds.meta.features, cfg.camera)
        if entries is not None:
            values = np.asarray(ds.hf_dataset[0][entries[0]], dtype=float)[entries[1]]
            self._intrinsics = tuple(float(v) for v in values)
        self._color, self._depth = color, depth
        self._index, self._served, self._ended = -1, set(), False
        logger.info("%s connected: %d frames", self, len(color))

    def disconnect(self) -> None:
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected")
        self._color = self._depth = self._intrinsics = None

    @property
    @check_if_not_connected
    def intrinsics(self) -> tuple[float, float, float, float]:
        """The recording's pinhole intrinsics of `camera`: fx, fy, cx, cy in pixels."""
        if self._intrinsics is None:
            cfg = self.config
            raise ValueError(
                f"{cfg.root} recorded no intrinsics for camera {cfg.camera!r} (episode {cfg.episode}; "
                f"looked for observation.state entries {cfg.camera}.fx.pos .. or {cfg.camera}.fx .., and "
                f"observation.intrinsics.{cfg.camera}); give them in the robot config: "
                f"--robot.camera_intrinsics='{{{cfg.camera}: [fx, fy, cx, cy]}}'"
            )
        return self._intrinsics

    def _next(self, stream: str) -> np.ndarray:
        """The next frame of ``stream`` ("color" or "depth"): the current frame if this stream has not
        had it yet, else the one after."""
        if stream == "depth" and not self.use_depth:
            raise RuntimeError(f"{self}: cannot read depth: it was configured with use_depth=False")
        with self._lock:
            if self._index < 0 or stream in self._served:
                self._served = set()
                if self._index < len(self._color) - 1:
                    self._index += 1
                elif self.config.loop:
                    self._index = 0
                elif not self._ended:
                    logger.warning("%s: the episode ended; holding its last frame (loop=False)", self)
                    self._ended = True
            frame = (self._color if stream == "color" else self._depth)[self._index]
            self._served.add(stream)
        return frame.copy()

    @check_if_not_connected
    def read(self) -> np.ndarray:
        """The next RGB frame, H x W x 3 uint8."""
        return self._next("color")

    @check_if_not_connected
    def async_read(self, timeout_ms: float = 200) -> np.ndarray:
        return self._next("color")

    @check_if_not_connected
    def read_latest(self, max_age_ms: int = 500) -> np.ndarray:
        return self._next("color")

    @check_if_not_connected
    def read_depth(self, timeout_ms: int = 200) -> np.ndarray:
        """The next depth frame, H x W x 1 uint16 millimetres."""
        return self._next("depth")

    @check_if_not_connected
    def async_read_depth(self, timeout_ms: float = 200) -> np.ndarray:
        return self._next("depth")

    @check_if_not_connected
    def read_latest_depth(self, max_age_ms: int = 500) -> np.ndarray:
        return self._next("depth")


def _decode(ds, key: str, episode: int) -> np.ndarray:
    """The frames of ``key`` of the one episode ``ds`` holds, in order: N x H x W x 3 uint8 (colour) or
    N x H x W x 1 uint16 millimetres (depth), decoded as LeRobotDataset's reader does."""
    import torch
    from lerobot.configs.video import DepthEncoderConfig
    from lerobot.datasets.depth_utils import MM_PER_METRE, dequantize_depth
    from lerobot.datasets.video_utils import decode_video_frames

    feature = ds.meta.features[key]
    info = feature.get("info") or {}
    is_depth = key in ds.meta.depth_keys
    order = np.argsort([int(i) for i in ds.hf_dataset["frame_index"]], kind="stable")
    enc = DepthEncoderConfig.from_video_info(info) if is_depth and feature["dtype"] == "video" else None
    if feature["dtype"] != "video":  # image files: colour in [0, 1], depth in its recorded unit
        frames = torch.stack(ds.hf_dataset[:][key]).numpy()[order].transpose(0, 2, 3, 1)
        if is_depth:
            scale = MM_PER_METRE if info.get("depth_unit") == "m" else 1.0
            return np.clip(np.rint(frames * scale), 0, 65535).astype(np.uint16)
        return np.clip(np.rint(frames * 255.0), 0, 255).astype(np.uint8)
    start = float(ds.meta.episodes[episode][f"videos/{key}/from_timestamp"])
    recorded = [float(t) for t in ds.hf_dataset["timestamp"]]
    timestamps = [start + recorded[i] for i in order]
    path = ds.root / ds.meta.get_video_file_path(episode, key)
    chunks = []
    for i in range(0, len(timestamps), DECODE_CHUNK):
        frames = decode_video_frames(
            path,
            timestamps[i : i + DECODE_CHUNK],
            ds.tolerance_s,
            "pyav",
            return_uint8=True,
            is_depth=is_depth,
        )
        if enc is not None:
            chunks.append(
                dequantize_depth(
                    frames,
                    depth_min=enc.depth_min,
                    depth_max=enc.depth_max,
                    shift=enc.shift,
                    use_log=enc.use_log,
                    output_unit="mm",
                    output_tensor=False,
                    output_channel_last=True,
                )
            )
        else:
            chunks.append(frames.permute(0, 2, 3, 1).numpy())
    return np.concatenate(chunks)
