"""Config of the real UR5 (`--robot.type=ur5`)."""

from dataclasses import dataclass, field

from lerobot.cameras import CameraConfig
from lerobot.robots import RobotConfig


@RobotConfig.register_subclass("ur5")
@dataclass(kw_only=True)
class UR5Config(RobotConfig):
    """Args:
    robot_ip: the controller's address (CB3 >= 3.3 or e-Series; RTDE on port 30004).
    frequency: action rate in Hz; each action is sent with servoL over 1/frequency s.
    cameras: LeRobot camera configs, e.g. ``{workspace: {type: intelrealsense, use_depth: true, ...}}``
        (``type: fold_replay`` replays a recording's RGB-D frames: a dry run without a camera).
    hand_eye_files: per camera, the JSON `lerobot-fold-hand-eye` wrote (T_base_cam); a camera listed
        here sends its calibration (intrinsics and T_base_cam) with every frame, as a policy needs it.
    camera_intrinsics: per camera, [fx, fy, cx, cy] in pixels at the configured size; by default read
        from the camera (a RealSense's colour stream, a replayed recording's).
    workspace_low, workspace_high: box for the plate centre in the robot base frame, metres.
    max_linear_step, max_angular_step: per action, metres and radians.
    speed, acceleration: servoL limits, m/s and m/s^2.
    servo_lookahead_s, servo_gain: servoL smoothing and proportional gain.
    max_joint_step: radians per joint-position command (LeRobot's return to the initial position).
    dry_run: log what would be sent, never move the arm.
    dry_run_log: also append each command a dry run would send to this JSON-lines file (its name,
        target, speed, acceleration, time), to check a new policy's motion before it moves the arm.
    rtde_factory: ``module:function`` returning ``(control, receive)`` RTDE interfaces for ``robot_ip``
        (tests inject a fake; by default ur_rtde's RTDEControlInterface / RTDEReceiveInterface).
    """

    robot_ip: str = "192.168.1.10"
    frequency: float = 10.0
    cameras: dict[str, CameraConfig] = field(default_factory=dict)
    hand_eye_files: dict[str, str] = field(default_factory=dict)
    camera_intrinsics: dict[str, list[float]] = field(default_factory=dict)
    workspace_low: tuple[float, float, float] = (-0.60, -0.80, 0.0)
    workspace_high: tuple[float, float, float] = (0.60, -0.15, 0.75)
    max_linear_step: float = 0.03
    max_angular_step: float = 0.15
    speed: float = 0.25
    acceleration: float = 0.5
    servo_lookahead_s: float = 0.1
    servo_gain: float = 300.0
    max_joint_step: float = 0.05
    dry_run: bool = False
    dry_run_log: str | None = None
    rtde_factory: str | None = None

    def __post_init__(self):
        super().__post_init__()
        if not 1.0 <= self.frequency <= 125.0:
            raise ValueError(
                f"--robot.frequency={self.frequency} Hz is outside 1..125 (RTDE runs at 125 Hz on CB3)"
            )
        for name in ("max_linear_step", "max_angular_step", "max_joint_step", "speed", "acceleration"):
            if getattr(self, name) <= 0:
                raise ValueError(f"--robot.{name}={getattr(self, name)} must be > 0")
        if self.speed > 1.0 or self.acceleration > 2.0:
            raise ValueError(
                f"--robot.speed={self.speed} m/s or --robot.acceleration={self.acceleration} m/s^2 "
                "exceeds this project's safety ceiling (1 m/s, 2 m/s^2)"
            )
        if any(lo >= hi for lo, hi in zip(self.workspace_low, self.workspace_high, strict=True)):
            raise ValueError(
                f"--robot.workspace_low={self.workspace_low} must be below "
                f"workspace_high={self.workspace_high}"
            )
        for kind, given in (
            ("hand_eye_files", self.hand_eye_files),
            ("camera_intrinsics", self.camera_intrinsics),
        ):
            unknown = sorted(set(given) - set(self.cameras))
            if unknown:
                raise ValueError(
                    f"--robot.{kind} names cameras {unknown} that --robot.cameras does not have "
                    f"({sorted(self.cameras)})"
                )
        for cam, k in self.camera_intrinsics.items():
            if len(k) != 4 or not all(v > 0 for v in k):
                raise ValueError(
                    f"--robot.camera_intrinsics.{cam}={k}: give [fx, fy, cx, cy] in pixels, all > 0"
                )
        if not (0.03 <= self.servo_lookahead_s <= 0.2 and 100 <= self.servo_gain <= 2000):
            raise ValueError("servoL needs 0.03 <= servo_lookahead_s <= 0.2 and 100 <= servo_gain <= 2000")
