"""`lerobot-record` adapted to the fold robots: the expert ends its episodes, calibration is not state.

1. The scripted expert ends a `lerobot-record` episode when its fold is over. LeRobot 0.6.1's record
   loop ends an episode on a timer or on the keyboard's "next" key, whose flags live in a dict that
   `lerobot.scripts.lerobot_record.record()` gets from `init_keyboard_listener()`
   (lerobot/utils/keyboard_input.py). Wrapping that function when the plugin is imported by
   `register_third_party_plugins()` gives the expert the same flag a person presses. Without it (any
   other caller), episodes end on their timer and the expert holds the tool still once it is done.
2. A simulated camera's calibration (``<cam>.fx`` .. ``<cam>.qz``, floats of the robot's observation)
   gets its own features, ``observation.intrinsics.<cam>`` and ``observation.extrinsics.<cam>``, as the
   fold env and `lerobot-fold-record-expert` write them: LeRobot packs every float of a robot's
   observation into ``observation.state``, and a policy trained on that state could not run in the env,
   which sends proprioception alone (13 entries). Wrapping the record script's `combine_feature_dicts`
   moves them; its `build_dataset_frame` fills features by their names, so the frames follow.
3. Saving an episode encodes its video with SVT-AV1, which leaves a root process on SCHED_FIFO 99
   (`lerobot_fold.utils.scheduling`); the record loop's busy waits would then starve the machine, so
   the record script's dataset saves its episodes under `kept_scheduling`.
"""

from __future__ import annotations

import sys

from lerobot_fold.geometry.layout import CALIBRATION_NAMES, INTRINSICS_NAMES, POSE_NAMES
from lerobot_fold.utils.scheduling import kept_scheduling

_EVENTS: dict | None = None


def install() -> None:
    """Wrap `init_keyboard_listener`, `combine_feature_dicts` and its dataset's `save_episode` in
    `lerobot.scripts.lerobot_record`, if that script is running."""
    module = sys.modules.get("lerobot.scripts.lerobot_record")
    if module is None or getattr(module.init_keyboard_listener, "_lerobot_fold_hook", False):
        return
    original, combine = module.init_keyboard_listener, module.combine_feature_dicts
    dataset_class = module.LeRobotDataset
    save_episode = dataset_class.save_episode

    def save_episode_kept(self, *args, **kwargs):
        with kept_scheduling():
            return save_episode(self, *args, **kwargs)

    def combine_feature_dicts(*dicts: dict) -> dict:
        return split_calibration(combine(*dicts))

    def init_keyboard_listener(*args, **kwargs):
        global _EVENTS
        listener, events = original(*args, **kwargs)
        _EVENTS = events
        return listener, events

    init_keyboard_listener._lerobot_fold_hook = True
    module.init_keyboard_listener = init_keyboard_listener
    module.combine_feature_dicts = combine_feature_dicts
    dataset_class.save_episode = save_episode_kept


def split_calibration(features: dict) -> dict:
    """``features`` with every camera's calibration entries of ``observation.state`` (all 11 of
    ``<cam>.fx`` .. ``<cam>.qz``) moved into ``observation.intrinsics.<cam>`` (fx, fy, cx, cy) and
    ``observation.extrinsics.<cam>`` (T_base_cam: x, y, z, qw, qx, qy, qz); the rest unchanged."""
    state = features.get("observation.state")
    names = list(state["names"]) if state and state.get("names") else []
    cameras = [
        n.removesuffix(".fx")
        for n in names
        if n.endswith(".fx") and all(f"{n.removesuffix('.fx')}.{c}" in names for c in CALIBRATION_NAMES)
    ]
    if not cameras:
        return features
    out, moved = dict(features), set()
    for cam in cameras:
        for kind, entries in (("intrinsics", INTRINSICS_NAMES), ("extrinsics", POSE_NAMES)):
            keys = [f"{cam}.{e}" for e in entries]
            out[f"observation.{kind}.{cam}"] = {"dtype": "float32", "shape": (len(keys),), "names": keys}
            moved.update(keys)
    kept = [n for n in names if n not in moved]
    out["observation.state"] = {**state, "shape": (len(kept),), "names": kept}
    return out


def end_episode_early() -> bool:
    """Ask the running `lerobot-record` to end the current episode; False if none listens."""
    if _EVENTS is None:
        return False
    _EVENTS["exit_early"] = True
    return True
