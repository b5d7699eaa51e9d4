"""`lerobot-record` adapted to the fold robots: the expert ends its episodes, saving keeps the scheduler.

1. The scripted expert ends a `lerobot-record` episode when its fold is over. LeRobot 0.6.1's record
   loop ends an episode on a timer or on the keyboard's "next" key, whose flags live in a dict that
   `lerobot.scripts.lerobot_record.record()` gets from `init_keyboard_listener()`
   (lerobot/utils/keyboard_input.py). Wrapping that function when the plugin is imported by
   `register_third_party_plugins()` gives the expert the same flag a person presses. Without it (any
   other caller), episodes end on their timer and the expert holds the tool still once it is done.
2. Saving an episode encodes its video with SVT-AV1, which leaves a root process on SCHED_FIFO 99
   (`lerobot_fold.utils.scheduling`); the record loop's busy waits would then starve the machine, so
   the record script's dataset saves its episodes under `kept_scheduling`.
"""

from __future__ import annotations

import sys

from lerobot_fold.utils.scheduling import kept_scheduling

_EVENTS: dict | None = None


def install() -> None:
    """Wrap `init_keyboard_listener` and its dataset's `save_episode` in `lerobot.scripts.lerobot_record`,
    if that script is running."""
    module = sys.modules.get("lerobot.scripts.lerobot_record")
    if module is None or getattr(module.init_keyboard_listener, "_lerobot_fold_hook", False):
        return
    original = module.init_keyboard_listener
    dataset_class = module.LeRobotDataset
    save_episode = dataset_class.save_episode

    def save_episode_kept(self, *args, **kwargs):
        with kept_scheduling():
            return save_episode(self, *args, **kwargs)

    def init_keyboard_listener(*args, **kwargs):
        global _EVENTS
        listener, events = original(*args, **kwargs)
        _EVENTS = events
        return listener, events

    init_keyboard_listener._lerobot_fold_hook = True
    module.init_keyboard_listener = init_keyboard_listener
    dataset_class.save_episode = save_episode_kept


def end_episode_early() -> bool:
    """Ask the running `lerobot-record` to end the current episode; False if none listens."""
    if _EVENTS is None:
        return False
    _EVENTS["exit_early"] = True
    return True
