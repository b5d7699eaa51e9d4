"""The spatio-temporal graph from pixels against the oracle graph, and the encoder's speed.

For each held-out seed, three sessions as `perception_accuracy.py` runs them (the demonstrator's left
fold seen by the demonstrator camera, the UR5's right fold by the workspace camera, the
demonstrator's mid fold from the side folds' result), every control step at 10 Hz, 320 x 240:
- Ve: the plate vertex's error (mm), Vb: the 16 board vertices' error (mm), both in the board frame
  (the board's pose error cancels from Vb there, so Vb is also given in the world frame); Ve split
  into frames where the marker was seen and frames that hold its last estimate, and with the held
  frames interpolated between sightings (`SpatioTemporalGraph.interpolate_lost_ee`, offline);
- flags: agreement of the perception flags with the oracle's, per edge;
- speed: the perception source's time per frame (tool pose, board, garment, refined flow, graph,
  flags) on one core, against 30 fps and the 100 fps goal (the marker sessions).
A fourth session builds the UR5's left fold with the plate from its kinematics (the training
rollouts' and the stg_encoder step's rule).

    .venv/bin/python benchmarks/stg_accuracy.py [--seeds 61 62]
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from lerobot_fold.perception.board_vertices import PANELS  # noqa: E402
from lerobot_fold.sim.expert_steps import expert_fold_steps, run_expert_fold  # noqa: E402
from lerobot_fold.sim.mid_fold_start import mid_fold_start  # noqa: E402
from lerobot_fold.sim.world import FoldWorld, WorldConfig  # noqa: E402
from lerobot_fold.stg.graph import SpatioTemporalGraph  # noqa: E402
from lerobot_fold.stg.sources import GraphSourceConfig, OracleGraphSource, PerceptionGraphSource  # noqa: E402

# (embodiment, camera, task, where the plate comes from): the demonstrator's tool only has its marker;
# the robot's graph is built from the marker too, and, as training and the policy build it, from its
# kinematics.
SESSIONS = (
    ("human", "demonstrator", "left_fold", "marker"),
    ("robot", "workspace", "right_fold", "marker"),
    ("human", "demonstrator", "mid_fold", "marker"),
    ("robot", "workspace", "left_fold", "kinematics"),
)


def session(seed: int, embodiment: str, camera: str, task: str, ee_source: str = "marker") -> dict:
    world = FoldWorld(WorldConfig(seed=seed, embodiment=embodiment))
    try:
        world.step(100)
        if task == "mid_fold":  # the garment as the left and right folds left it, panels open again
            world.set_state(
                {"physics": mid_fold_start(world, run_expert_fold), "plate_target": world.home_pose}
            )
        config = GraphSourceConfig(task=task)
        oracle, source = (
            OracleGraphSource(config),
            PerceptionGraphSource(world.intrinsics(), world.extrinsics(camera), config),
        )
        truth, built, seconds, board_world_mm = [], [], [], []

        def observe():
            rgb, depth = world.render(camera)
            truth.extend(oracle.update(world))
            start = time.perf_counter()
            built.extend(
                source.update(
                    rgb, depth, plate_world=world.plate_pose() if ee_source == "kinematics" else None
                )
            )
            seconds.append(time.perf_counter() - start)
            corners = np.concatenate([world.panel_corners_world(p) for p in PANELS])
            board_world_mm.extend(np.linalg.norm(source.board.state.all_corners() - corners, axis=1) * 1e3)

        observe()
        for _ in expert_fold_steps(world, task):
            observe()
        source.close()
    finally:
        world.close()
    ee = [float(np.linalg.norm(b.ee - o.ee)) * 1e3 for b, o in zip(built, truth, strict=True)]
    vb = (
        np.concatenate([np.linalg.norm(b.board - o.board, axis=1) for b, o in zip(built, truth, strict=True)])
        * 1e3
    )
    flags_b = np.array([b.flags[0] for b in built])
    flags_o = np.array([o.flags[0] for o in truth])
    seen = [bool(b.ee_age[0] == 0) for b in built]
    filled = SpatioTemporalGraph(tuple(built)).interpolate_lost_ee().frames
    ee_filled = [float(np.linalg.norm(b.ee - o.ee)) * 1e3 for b, o in zip(filled, truth, strict=True)]
    return {
        "ee_mm": ee,
        "ee_interpolated_mm": ee_filled,
        "ee_seen": seen,
        "vb_mm": vb.tolist(),
        "vb_world_mm": [float(v) for v in board_world_mm],
        "flag_agreement": float((flags_b == flags_o).mean()),
        "flag_recall": float((flags_b & flags_o).sum() / max(flags_o.sum(), 1)),
        "flag_precision": float((flags_b & flags_o).sum() / max(flags_b.sum(), 1)),
        "seconds": seconds[1:],
        "frames": len(built),
    }  # the first frame initialises the board


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[61, 62])
    parser.add_argument("--output", default="outputs/benchmarks/stg_accuracy.json")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    results = {}
    for seed in args.seeds:
        for embodiment, camera, task, ee_source in SESSIONS:
            t0 = time.perf_counter()
            r = session(seed, embodiment, camera, task, ee_source)
            results[f"{seed}/{camera}/{task}/{ee_source}"] = r
            print(
                f"  seed {seed} {camera:12s} {task}: {time.perf_counter() - t0:.0f} s, {r['frames']} frames, "
                f"Ve median {np.median(r['ee_mm']):.1f} mm, Vb median {np.median(r['vb_mm']):.1f} mm, "
                f"flags agree {r['flag_agreement']:.1%}"
            )
    summary = {}
    names = [f"{camera}/{task}/{ee}" for _, camera, task, ee in SESSIONS]
    for name, part in (
        ("all", results),
        *((n, {k: v for k, v in results.items() if k.endswith(n)}) for n in names),
    ):
        ee = np.concatenate([v["ee_mm"] for v in part.values()])
        vb = np.concatenate([v["vb_mm"] for v in part.values()])
        seen = np.concatenate([v["ee_seen"] for v in part.values()])
        vb_world = np.concatenate([v["vb_world_mm"] for v in part.values()])
        ee_filled = np.concatenate([v["ee_interpolated_mm"] for v in part.values()])
        summary[name] = {
            "ee_median_mm": float(np.median(ee)),
            "ee_p90_mm": float(np.percentile(ee, 90)),
            "ee_interpolated_median_mm": float(np.median(ee_filled)),
            "ee_interpolated_p90_mm": float(np.percentile(ee_filled, 90)),
            "ee_seen_share": float(seen.mean()),
            "ee_seen_median_mm": float(np.median(ee[seen])),
            "ee_held_median_mm": float(np.median(ee[~seen])) if (~seen).any() else None,
            "vb_world_median_mm": float(np.median(vb_world)),
            "vb_median_mm": float(np.median(vb)),
            "vb_p90_mm": float(np.percentile(vb, 90)),
            "flag_agreement": float(np.mean([v["flag_agreement"] for v in part.values()])),
            "flag_recall": float(np.mean([v["flag_recall"] for v in part.values()])),
            "flag_precision": float(np.mean([v["flag_precision"] for v in part.values()])),
        }
    per_frame = float(
        np.median(np.concatenate([v["seconds"] for k, v in results.items() if k.endswith("marker")]))
    )
    summary["speed"] = {
        "per_frame_ms": per_frame * 1e3,
        "fps": 1 / per_frame,
        "vs_30_fps": 1 / per_frame / 30,
        "vs_100_fps": 1 / per_frame / 100,
    }
    print(json.dumps(summary, indent=2))
    os.makedirs(os.path.dirname(args.output), exist_ok=True)
    with open(args.output, "w") as f:
        json.dump({"summary": summary, "sessions": results, "seeds": args.seeds}, f)


if __name__ == "__main__":
    main()
