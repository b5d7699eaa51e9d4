"""Perception against simulator ground truth on held-out seeds: flow EPE per preset, refined-flow vs raw-flow
segmentation IoU, tool pose, board vertices. Prints the figures and writes them to JSON.

Each session folds one panel with the scripted demonstrator (demonstrator camera) or the UR5
(workspace camera) and measures every ``--every``-th control step (10 Hz, the datasets' rate):
- flow: end-point error against the projected motion field (`sim.ground_truth.MotionFieldProbe`)
  over all rendered pixels and over the moving ones, for DIS ultrafast/fast/medium and Farneback;
- segmentation: IoU against the true moving mask (true flow >= 0.5 px) of the paper's refined flow
  and of thresholding the raw flow magnitude; λ (refined) and the threshold (raw) are each chosen on
  the tuning seeds, then both are scored on the held-out seeds;
- tool pose at 640x480 and 320x240: median position / angle error and the detection rate over frames
  in which a marker face is visible;
- board vertices: all 16 panel corners, before the fold (initialisation) and during/after it (the
  mid fold starts from the garment as the left and right folds left it; the garment's normal is
  passed for the hidden upper middle corners);
- garment mask: IoU against the garment's pixels in the simulator's segmentation, from colour alone
  and from colour and depth against the tracked board (`BoardSpace`); the latter gives the normal.

    .venv/bin/python benchmarks/perception_accuracy.py [--seeds 61 62 63] [--tune_seeds 51 52]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from lerobot_fold.geometry.transforms import rotation_angle
from lerobot_fold.perception import FlowConfig, RefinedFlowConfig, compute_flow, refined_flow
from lerobot_fold.perception.board_vertices import PANELS, BoardVertexTracker
from lerobot_fold.perception.garment_geometry import garment_geometry
from lerobot_fold.perception.garment_mask import garment_mask
from lerobot_fold.perception.tool_pose import ToolPoseTracker
from lerobot_fold.sim.expert_steps import expert_fold_steps, run_expert_fold
from lerobot_fold.sim.ground_truth import (
    OBJ_FLEX,
    MotionFieldProbe,
    render_segmentation,
    visible_marker_faces,
)
from lerobot_fold.sim.mid_fold_start import mid_fold_start
from lerobot_fold.sim.world import FoldWorld, WorldConfig

FLOWS = {
    "dis_ultrafast": FlowConfig(dis_preset="ultrafast"),
    "dis_fast": FlowConfig(dis_preset="fast"),
    "dis_medium": FlowConfig(dis_preset="medium"),
    "farneback": FlowConfig(method="farneback"),
}
SESSIONS = (
    ("human", "demonstrator", "left_fold"),
    ("robot", "workspace", "right_fold"),
    ("human", "demonstrator", "mid_fold"),
)
LAMBDAS = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0)
RAW_THRESHOLDS = (0.25, 0.35, 0.5, 0.7, 1.0, 1.5, 2.0)
MOVING_PX = 0.5
SEGMENTATION_FLOWS = ("dis_ultrafast", "dis_medium")


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


def session(seed: int, embodiment: str, camera: str, task: str, every: int, flows: bool) -> dict:
    world = FoldWorld(WorldConfig(seed=seed, embodiment=embodiment))
    world.step(100)
    if task == "mid_fold":  # the garment as the left and right folds left it, panels open again
        world.set_state({"physics": mid_fold_start(world, run_expert_fold), "plate_target": world.home_pose})
    rgb, depth = world.render(camera)
    board = BoardVertexTracker(world.intrinsics(), world.extrinsics(camera), world.board)
    truth = np.concatenate([world.panel_corners_world(p) for p in PANELS])
    init = board.initialize(rgb, depth)
    out = {
        "board_before_mm": (np.linalg.norm(init.all_corners() - truth, axis=1) * 1e3).tolist(),
        "board_during_mm": [],
        "flow": [],
        "segmentation": [],
        "tool": {"640": [], "320": []},
        "garment_iou": {"colour": [], "colour_depth": []},
    }
    trackers = {
        str(w): ToolPoseTracker(world.intrinsics(w, h), world.extrinsics(camera), world.tool)
        for w, h in ((640, 480), (320, 240))
    }
    probe = MotionFieldProbe(world, camera, 320, 240)
    gen = expert_fold_steps(world, task)
    for k, _ in gen:
        if k % every:
            continue
        if flows:
            probe.before()
            next(gen, None)  # one more control step between the two frames
            frame = probe.after()
            moving = np.linalg.norm(frame.flow, axis=-1) >= MOVING_PX
            rec, computed = {}, {}
            for name, cfg in FLOWS.items():
                F = computed[name] = compute_flow(frame.rgb0, frame.rgb1, cfg)
                epe = np.linalg.norm(F - frame.flow, axis=-1)
                rec[name] = (
                    float(epe[frame.valid].mean()),
                    float(epe[moving].mean()) if moving.sum() >= 50 else float("nan"),
                )
            out["flow"].append(rec)
            if moving.sum() >= 100:
                seg = {}
                for name in SEGMENTATION_FLOWS:
                    F = computed[name]
                    mag = np.linalg.norm(F, axis=-1)
                    seg[name] = {
                        "raw": [iou(mag >= t, moving) for t in RAW_THRESHOLDS],
                        "refined": [
                            iou(
                                refined_flow(frame.rgb0, frame.rgb1, RefinedFlowConfig(lam=lam), flow=F).mask,
                                moving,
                            )
                            for lam in LAMBDAS
                        ],
                    }
                out["segmentation"].append(seg)
        rgb, depth = world.render(camera)
        seen = render_segmentation(world, camera, rgb.shape[1], rgb.shape[0])[1] == OBJ_FLEX
        try:
            colour_only = garment_mask(rgb)
        except ValueError:  # the board's colour region is lost (the arm over it)
            colour_only = np.zeros_like(seen)
        mask = garment_mask(
            rgb, depth=depth, board=board.board_space()
        )  # the board as the last frame left it
        out["garment_iou"]["colour"].append(iou(colour_only, seen))
        out["garment_iou"]["colour_depth"].append(iou(mask, seen))
        garment = garment_geometry(mask, depth, world.intrinsics(), world.extrinsics(camera))
        state = board.update(rgb, depth, garment_normal=garment.normal_world if garment.detected else None)
        out["hidden_upper_middle"] = out.get("hidden_upper_middle", 0) + int(state.hidden_upper_middle)
        truth = np.concatenate([world.panel_corners_world(p) for p in PANELS])
        out["board_during_mm"] += (np.linalg.norm(state.all_corners() - truth, axis=1) * 1e3).tolist()
        plate = world.plate_pose()
        for size, tracker in trackers.items():
            w, h = (640, 480) if size == "640" else (320, 240)
            img, d = world.render(camera, width=w, height=h)
            visible = visible_marker_faces(world, camera, w, h, depth=d)
            if not visible:
                continue
            est = tracker.update(img, d)
            if est.detected:
                out["tool"][size].append(
                    [
                        1,
                        float(np.linalg.norm(est.pose_world.position - plate.position) * 1e3),
                        float(np.rad2deg(rotation_angle(est.pose_world.rotation, plate.rotation))),
                    ]
                )
            else:
                out["tool"][size].append([0, float("nan"), float("nan")])
    world.close()
    return out


def summarise(sessions: list[dict], choice: dict[str, tuple[int, int]]) -> dict:
    flow = {
        name: [
            np.nanmean([r[name][0] for s in sessions for r in s["flow"]]),
            np.nanmean([r[name][1] for s in sessions for r in s["flow"]]),
        ]
        for name in FLOWS
    }
    seg = [x for s in sessions for x in s["segmentation"]]
    tool = {}
    for size in ("640", "320"):
        rows = np.array([r for s in sessions for r in s["tool"][size]]).reshape(-1, 3)
        det = rows[rows[:, 0] == 1]
        tool[size] = {
            "frames_with_a_visible_marker": int(len(rows)),
            "detection_rate": float(rows[:, 0].mean()) if len(rows) else float("nan"),
            "median_position_mm": float(np.median(det[:, 1])) if len(det) else float("nan"),
            "median_angle_deg": float(np.median(det[:, 2])) if len(det) else float("nan"),
            "p90_position_mm": float(np.percentile(det[:, 1], 90)) if len(det) else float("nan"),
        }
    before = np.concatenate([s["board_before_mm"] for s in sessions])
    during = np.concatenate([s["board_during_mm"] for s in sessions])
    hidden = int(sum(s.get("hidden_upper_middle", 0) for s in sessions))
    garment = {k: np.concatenate([s["garment_iou"][k] for s in sessions]) for k in ("colour", "colour_depth")}
    return {
        "flow_epe_px": {
            k: {"all_pixels": round(float(v[0]), 3), "moving_pixels": round(float(v[1]), 3)}
            for k, v in flow.items()
        },
        "segmentation_iou": {
            name: {
                "frames": len(seg),
                "refined": {
                    "lam": LAMBDAS[li],
                    "mean_iou": float(np.mean([x[name]["refined"][li] for x in seg])),
                },
                "raw_threshold": {
                    "threshold_px": RAW_THRESHOLDS[ri],
                    "mean_iou": float(np.mean([x[name]["raw"][ri] for x in seg])),
                },
                "refined_over_raw": float(
                    np.mean([x[name]["refined"][li] for x in seg])
                    / max(np.mean([x[name]["raw"][ri] for x in seg]), 1e-9)
                ),
            }
            for name, (li, ri) in choice.items()
        },
        "tool_pose": tool,
        "board_vertices_mm": {
            "before_median": float(np.median(before)),
            "before_max": float(before.max()),
            "during_median": float(np.median(during)),
            "during_p90": float(np.percentile(during, 90)),
            "during_max": float(during.max()),
            "frames_with_hidden_upper_middle": hidden,
        },
        "garment_mask_iou": {
            k: {
                "frames": len(v),
                "median": float(np.median(v)),
                "p10": float(np.percentile(v, 10)),
                "min": float(v.min()),
                "share_below_0.9": float(np.mean(v < 0.9)),
            }
            for k, v in garment.items()
        },
    }


def run(seeds: list[int], every: int, flows: bool = True) -> list[dict]:
    sessions = []
    for seed in seeds:
        for embodiment, camera, task in SESSIONS:
            t = time.perf_counter()
            sessions.append(session(seed, embodiment, camera, task, every, flows))
            g = {k: np.array(v) for k, v in sessions[-1]["garment_iou"].items()}
            print(
                f"  seed {seed} {camera:12s} {task}: {time.perf_counter() - t:.0f} s;"
                " garment mask IoU < 0.9 in"
                f" {(g['colour'] < 0.9).sum()} (colour) / {(g['colour_depth'] < 0.9).sum()} (colour + depth)"
                f" of {len(g['colour'])} frames",
                flush=True,
            )
    return sessions


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[61, 62, 63])
    ap.add_argument("--tune_seeds", type=int, nargs="+", default=[51, 52])
    ap.add_argument("--every", type=int, default=3)
    ap.add_argument("--output", default="outputs/benchmarks/perception_accuracy.json")
    args = ap.parse_args()
    print("tuning λ and the raw threshold on seeds", args.tune_seeds)
    tune = [x for s in run(args.tune_seeds, args.every) for x in s["segmentation"]]
    choice = {}
    for name in SEGMENTATION_FLOWS:
        li = int(np.argmax([np.mean([x[name]["refined"][i] for x in tune]) for i in range(len(LAMBDAS))]))
        ri = int(np.argmax([np.mean([x[name]["raw"][i] for x in tune]) for i in range(len(RAW_THRESHOLDS))]))
        choice[name] = (li, ri)
        print(f"{name}: chosen λ = {LAMBDAS[li]}, raw threshold = {RAW_THRESHOLDS[ri]} px")
    print("held-out seeds", args.seeds)
    result = summarise(run(args.seeds, args.every), choice)
    result["seeds"], result["tune_seeds"] = args.seeds, args.tune_seeds
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    Path(args.output).write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
