"""Let the scripted expert end a `lerobot-record` episode when its fold is over.

LeRobot 0.6.1's record loop ends an episode on a timer or on the keyboard's "next" key, whose flags
live in a dict that `lerobot.scripts.lerobot_record.record()` gets from `init_keyboard_listener()`
(lerobot/utils/keyboard_input.py). Wrapping that function when the plugin is imported by
`register_third_party_plugins()` gives the expert the same flag a person presses. Without it (any
other caller), episodes end on their timer and the expert holds the tool still once it is done.
"""

from __future__ import annotations

import sys

_EVENTS: dict | None = None


def install() -> None:
    """Wrap `init_keyboard_listener` in `lerobot.scripts.lerobot_record`, if that script is running."""
    module = sys.modules.get("lerobot.scripts.lerobot_record")
    if module is None or getattr(module.init_keyboard_listener, "_lerobot_fold_hook", False):
        return
    original = module.init_keyboard_listener

    def init_keyboard_listener(*args, **kwargs):
        global _EVENTS
        listener, events = original(*args, **kwargs)
        _EVENTS = events
        return listener, events

    init_keyboard_listener._lerobot_fold_hook = True
    module.init_keyboard_listener = init_keyboard_listener


def end_episode_early() -> bool:
    """Ask the running `lerobot-record` to end the current episode; False if none listens."""
    if _EVENTS is None:
        return False
    _EVENTS["exit_early"] = True
    return True
