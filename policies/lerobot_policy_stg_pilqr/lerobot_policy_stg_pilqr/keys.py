"""The observation keys an stg_pilqr policy reads and adds."""

from lerobot.utils.constants import OBS_IMAGES, OBS_STR

PILQR_STATE = f"{OBS_STR}.pilqr_state"
FRAME_INDEX = f"{OBS_STR}.frame_index"
# T_base_board as the stg_encoder perceived it at the episode's first frame (position, quaternion w x y z).
BOARD_POSE = f"{OBS_STR}.stg.board_pose"


def camera_keys(camera: str) -> dict[str, str]:
    """The observation keys of ``camera``'s stream (the fold env's and our datasets' names)."""
    return {
        "rgb": f"{OBS_IMAGES}.{camera}",
        "depth": f"{OBS_STR}.depth.{camera}",
        "intrinsics": f"{OBS_STR}.intrinsics.{camera}",
        "extrinsics": f"{OBS_STR}.extrinsics.{camera}",
    }
