"""A simulated bench shared by a `ur5_sim` robot and the `fold_expert` teleoperator in one process.

LeRobot's teleoperator never sees the robot's observation, so the expert reaches the simulated
world through this registry, keyed by the robot's id. The robot owns the session (it creates it
on connect and drops it on disconnect); the expert plans against it and asks for a new episode
when its fold is over.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot_fold.sim.env import FoldEnv

DEFAULT_ID = "fold_sim"
_SESSIONS: dict[str, "SimSession"] = {}


@dataclass
class SimSession:
    env: FoldEnv
    seed: int
    episode: int = 0
    # Set by the expert when its fold is over; the robot then starts the next episode on its next
    # observation (a new seed, the world reset).
    episode_over: bool = False
    observation: dict | None = field(default=None, repr=False)
    info: dict = field(default_factory=dict, repr=False)
    terminated: bool = False
    world_seed: int | None = None  # the current episode's world
    # The step's info where the episode's fold first succeeded, and that step (1-based): lerobot-eval's
    # fold env ends an episode there, a robot's episode runs on until its time is up.
    success_info: dict | None = field(default=None, repr=False)
    success_step: int | None = None

    def stepped(self, observation: dict, terminated: bool, info: dict) -> None:
        """Keep one action's outcome (``FoldEnv.step``'s), and the first step the fold succeeded."""
        self.observation, self.terminated, self.info = observation, terminated, info
        if info.get("is_success") and self.success_info is None:
            self.success_info, self.success_step = dict(info), self.env.steps

    def next_episode(self, seed: int | None = None) -> None:
        """Lay the next episode's world out: ``seed`` (default: the first episode's seed + its number)."""
        self.episode += 1
        self.world_seed = self.seed + self.episode if seed is None else int(seed)
        self.observation, self.info = self.env.reset(seed=self.world_seed)
        self.episode_over = False
        self.terminated = False
        self.success_info, self.success_step = None, None


def open_session(key: str, env: FoldEnv, seed: int) -> SimSession:
    if key in _SESSIONS:
        raise RuntimeError(f"a simulated bench with id {key!r} is already connected in this process")
    session = SimSession(env, seed, world_seed=seed)
    session.observation, session.info = env.reset(seed=seed)
    _SESSIONS[key] = session
    return session


def get_session(key: str) -> SimSession:
    try:
        return _SESSIONS[key]
    except KeyError:
        raise RuntimeError(
            f"no simulated bench with id {key!r} is connected: the fold_expert teleoperator drives a "
            "--robot.type=ur5_sim (or fold_demonstrator) robot with the same id "
            "(--robot.id / --teleop.robot_id)"
        ) from None


def close_session(key: str) -> None:
    session = _SESSIONS.pop(key, None)
    if session is not None:
        session.env.close()


class SimulatedDeviceMixin:
    """What a simulated LeRobot device (robot or teleoperator) answers: connected once `connect` ran,
    always calibrated, nothing to configure. Put it before ``Robot`` / ``Teleoperator`` in the bases."""

    _connected: bool = False

    @property
    def is_connected(self) -> bool:
        return self._connected

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        pass

    def configure(self) -> None:
        pass
