"""Per-frame perception speed at 320x240 on one CPU core, per component, against real time.

Frames: the workspace camera during a simulated left fold (the UR5 lifting the panel), RGB-D. Every
component runs on the same frame pair ``--repeats`` times; the figure is the median time. The
pipeline is what runs on every frame: flow, saliency, refined flow (motion contours + painting),
ArUco tool pose (RGB-D), board tracking, garment mask (colour and depth against the tracked board)
and geometry. Reference figures in the same run: the L515's 30 frames per second (real time) and
the 100 fps goal (several cameras in real time).

    .venv/bin/python benchmarks/perception_speed.py [--preset fast] [--repeats 50]
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core: set before numpy and OpenCV load
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from lerobot_fold.classify.board_frame import BoardView, mask_in_board_frame, state_features  # noqa: E402
from lerobot_fold.perception import FlowConfig, RefinedFlowConfig, compute_flow, refined_flow  # noqa: E402
from lerobot_fold.perception.board_vertices import BoardVertexTracker  # noqa: E402
from lerobot_fold.perception.garment_geometry import garment_geometry  # noqa: E402
from lerobot_fold.perception.garment_mask import garment_mask  # noqa: E402
from lerobot_fold.perception.saliency import spectral_residual_saliency  # noqa: E402
from lerobot_fold.perception.tool_pose import ToolPoseTracker  # noqa: E402
from lerobot_fold.sim.expert_steps import expert_fold_steps  # noqa: E402
from lerobot_fold.sim.world import FoldWorld, WorldConfig  # noqa: E402

REAL_TIME_FPS, GOAL_FPS = 30.0, 100.0


def median_ms(fn, repeats: int) -> float:
    fn()  # warm-up (allocations, OpenCV's first-call set-up)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times) * 1e3)


def frames(camera: str = "workspace"):
    world = FoldWorld(WorldConfig(seed=0, embodiment="robot"))
    world.step(100)
    first = world.render(camera)
    for _, phase in expert_fold_steps(world, "left_fold"):
        if phase == "lifting":
            break
    prev = world.render(camera)
    next(expert_fold_steps(world, "left_fold"), None)
    curr = world.render(camera)
    return world, first, prev, curr


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="ultrafast", help="DIS preset of the pipeline's flow")
    ap.add_argument("--repeats", type=int, default=50)
    ap.add_argument("--output", default="outputs/benchmarks/perception_speed.json")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    import torch

    torch.set_num_threads(1)
    world, (rgb0, depth0), (prev, _), (rgb, depth) = frames()
    K, T = world.intrinsics(), world.extrinsics("workspace")
    board = BoardVertexTracker(K, T, world.board)
    board.initialize(rgb0, depth0)
    tool = ToolPoseTracker(K, T, world.tool)
    board.update(rgb, depth)  # the board as tracked on this frame, for the garment mask's depth test
    mask = garment_mask(rgb, depth=depth, board=board.board_space())
    flat_mask = garment_mask(rgb0)  # the garment as the classifier sees it: nothing over the board
    flow_cfg = FlowConfig(dis_preset=args.preset)
    flow = compute_flow(prev, rgb, flow_cfg)
    r = args.repeats

    alternatives = {
        f"flow: DIS {p}": median_ms(lambda p=p: compute_flow(prev, rgb, FlowConfig(dis_preset=p)), r)
        for p in ("ultrafast", "fast", "medium")
    }
    alternatives["flow: Farneback"] = median_ms(
        lambda: compute_flow(prev, rgb, FlowConfig(method="farneback")), r
    )
    alternatives["garment mask, colour only"] = median_ms(lambda: garment_mask(rgb), r)
    saliency_ms = median_ms(lambda: spectral_residual_saliency(rgb), r)
    refined_total = median_ms(lambda: refined_flow(prev, rgb, RefinedFlowConfig(), flow=flow), r)
    pipeline = {
        f"flow (DIS {args.preset})": alternatives[f"flow: DIS {args.preset}"],
        "saliency (spectral residual)": saliency_ms,
        "refined flow (contours + painting)": max(refined_total - saliency_ms, 0.0),
        "tool pose (ArUco, RGB-D)": median_ms(lambda: tool.update(rgb, depth), r),
        "board tracking": median_ms(lambda: board.update(rgb, depth), r),
        "garment mask (colour + depth)": median_ms(
            lambda: garment_mask(rgb, depth=depth, board=board.board_space()), r
        ),
        "garment contour + normal": median_ms(lambda: garment_geometry(mask, depth, K, T), r),
    }
    total = sum(pipeline.values())
    fps = 1e3 / total
    once = {
        "board initialisation (first frame)": median_ms(
            lambda: BoardVertexTracker(K, T, world.board).initialize(rgb0, depth0), 10
        ),
        "clothing state features (after each fold)": median_ms(
            lambda: state_features(
                mask_in_board_frame(flat_mask, BoardView.of_camera(K, T, board.state.board_pose))
            ),
            10,
        ),
    }
    print(f"per-frame perception at 320x240 on one core ({args.repeats} repeats, median ms):")
    for name, ms in pipeline.items():
        print(f"  {name:38s} {ms:7.2f} ms")
    print(f"  {'total':38s} {total:7.2f} ms  -> {fps:.0f} fps")
    print(
        f"  vs real time ({REAL_TIME_FPS:.0f} fps): {fps / REAL_TIME_FPS:.1f}x"
        f"   vs the {GOAL_FPS:.0f} fps goal: {fps / GOAL_FPS:.2f}x"
    )
    print("alternatives:")
    for name, ms in alternatives.items():
        print(f"  {name:38s} {ms:7.2f} ms")
    print("not per frame:")
    for name, ms in once.items():
        print(f"  {name:38s} {ms:7.2f} ms")
    from lerobot_fold.perception import DenseDescriptor

    descriptor = DenseDescriptor.from_pretrained()
    once["dense descriptor (shipped, D = 8)"] = median_ms(lambda: descriptor.compute(rgb), 10)
    print(f"  {'dense descriptor (shipped, D = 8)':38s} {once['dense descriptor (shipped, D = 8)']:7.2f} ms")
    result = {
        "resolution": [320, 240],
        "preset": args.preset,
        "pipeline_ms": pipeline,
        "total_ms": total,
        "fps": fps,
        "ratio_vs_real_time": fps / REAL_TIME_FPS,
        "ratio_vs_goal": fps / GOAL_FPS,
        "alternatives_ms": alternatives,
        "once_ms": once,
    }
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    Path(args.output).write_text(json.dumps(result, indent=2) + "\n")
    world.close()


if __name__ == "__main__":
    main()
