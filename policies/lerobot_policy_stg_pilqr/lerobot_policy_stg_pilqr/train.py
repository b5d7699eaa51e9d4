"""`lerobot-fold-train`: learn one fold with PILQR, in the simulated workspace or on a robot; write a
LeRobot policy folder.

The command lives in the policy plugin it writes, so the core library never imports a plugin.

    lerobot-fold-train --task=left_fold --demo.repo_id=local/fold_demo --demo.root=data/fold_demo \\
        --output_dir=outputs/train/left_fold_graph
    lerobot-eval --policy.path=outputs/train/left_fold_graph/pretrained_model --env.type=fold \\
        --env.task=left_fold --eval.n_episodes=8 --eval.batch_size=2 --policy.device=cpu

Costs (`lerobot_fold.learn.graph_cost`, the paper's Eq. (1)):

- ``graph`` (default): refined Eq. (1), the demonstration's graph from its video against the robot's
  from its own camera, with the demonstration's refined-flow edge flags;
- ``stg``: pure STG, the same with every edge kept;
- ``tcn``: the TCN baseline, the robot camera's frame against the video's in a time-contrastive
  embedding (`lerobot_fold.learn.tcn_task`; ``--tcn_model``, default the TCN shipped for the fold);
- ``oracle``: the ablation, plate-to-anchor relations from simulator state against the scripted
  demonstrator's (`lerobot_fold.learn.fold_task`; evaluate with ``--env.graph_state=oracle``).

The demonstration is a LeRobot dataset (``--demo.root``; without it the scripted demonstrator records
one into ``output_dir/demo``), STG-encoded once into ``output_dir/demo_stg`` unless it already is.
With ``--robot.type=ur5_sim`` (or ``ur5``) the rollouts run on that robot through the LeRobot Robot
API, one at a time, each kept as soon as it is done (`lerobot_fold.pilqr.bench_sampling`), the arm
sent home and the garment laid out again between two (`lerobot_fold.learn.bench_env`).
Resume an interrupted run with the same flags plus ``--resume=true`` (other values of the flags that
change what is learned are refused; ``--iterations`` may grow). One run per ``--output_dir`` at a time:
its ``run.lock`` names the run holding it. PILQR: Chebotar et al., arXiv 1703.03078 (the paper's
Sec. III-C).
"""

import json
import logging
import time
from dataclasses import asdict
from pathlib import Path

import draccus
import numpy as np
from lerobot.configs import FeatureType, PolicyFeature

from lerobot_fold.baselines.tcn import load_tcn, shipped_tcn
from lerobot_fold.learn.demo_graph import DemoGraph
from lerobot_fold.learn.fold_task import make_fold_task, record_expert_reference
from lerobot_fold.learn.graph_task import make_graph_task
from lerobot_fold.learn.imitation import chosen_action_frame
from lerobot_fold.learn.oracle_task import make_oracle_video_task, recorded_demonstration_truth
from lerobot_fold.learn.tcn_task import demonstration_embeddings, make_tcn_task
from lerobot_fold.pilqr.resume import check_resume_settings
from lerobot_fold.pilqr.trainer import PILQRTrainer, TrainerConfig, TrainingTask
from lerobot_fold.pilqr.tvlg import TVLG
from lerobot_fold.sim.env_options import FoldEnvOptions
from lerobot_fold.utils.cli import run_cli
from lerobot_fold.utils.files import run_lock, write_json
from lerobot_policy_stg_pilqr.configuration_stg_pilqr import StgPilqrConfig
from lerobot_policy_stg_pilqr.keys import camera_keys
from lerobot_policy_stg_pilqr.modeling_stg_pilqr import StgPilqrPolicy
from lerobot_policy_stg_pilqr.processor_stg_pilqr import make_stg_pilqr_pre_post_processors
from lerobot_policy_stg_pilqr.train_config import FoldTrainConfig

TRAIN_CONFIG = "train_config.json"  # the run's settings, which a resume is checked against


def train_fold_policy(cfg: FoldTrainConfig, progress: bool = True) -> dict:
    """Run PILQR for ``cfg`` and save the stg_pilqr policy; returns the training summary. The run holds
    ``--output_dir``'s lock throughout (`run_lock`: a second run there is refused), and a resume with
    other settings than its train_config.json records is refused before any work."""
    t0 = time.perf_counter()
    trainer_cfg = trainer_config(cfg)
    check_demonstration(cfg)
    out = Path(cfg.output_dir)
    with run_lock(out):
        if cfg.resume:
            check_resume_settings(out / TRAIN_CONFIG, asdict(cfg))
        write_json(out / TRAIN_CONFIG, asdict(cfg), default=str)
        task, demo_info = make_training_task(cfg)
        action_frame = demo_info.pop("action_frame")
        trainer = PILQRTrainer(task, trainer_cfg)
        tvlg = trainer.train(progress=progress)
        policy = save_policy(
            tvlg,
            out / "pretrained_model",
            cfg.task,
            cfg.cost,
            tuple(demo_info.get("quat_reference", (1.0, 0.0, 0.0, 0.0))),
            action_frame,
            cfg.garment,
            trained_image_size(cfg),
        )
        summary = {
            "task": cfg.task,
            "cost": cfg.cost,
            "init": cfg.init,
            "action_frame": action_frame,
            **({"variation": cfg.variation} if cfg.variation != "none" else {}),
            "horizon": tvlg.T,
            **demo_info,
            "rollouts_used": trainer.rollouts_used,
            "iterations": trainer.learner.iteration,
            "kept_iteration": trainer.kept_iteration,
            "rollouts_dataset": str(out / "rollouts") if cfg.rollouts.enabled else None,
            "wall_time_s": round(time.perf_counter() - t0, 1),
            "mean_cost_per_iteration": [round(h["mean_cost"], 3) for h in trainer.history],
            "rollout_success_per_iteration": [h.get("success_rate") for h in trainer.history],
            "policy_path": str(policy),
        }
        write_json(out / "train_summary.json", summary)
    return summary


def check_demonstration(cfg: FoldTrainConfig) -> None:
    """The dataset ``--demo.root`` names holds the demonstration episode: checked before the output folder
    is made, so that a wrong root leaves nothing behind."""
    from lerobot_fold.utils.datasets import check_local_dataset

    if cfg.cost != "oracle" and cfg.demo.root is not None:
        check_local_dataset(cfg.demo.root, [cfg.demo.episode], videos=False, arg="--demo.root")


def trainer_config(cfg: FoldTrainConfig) -> TrainerConfig:
    """The PILQR trainer's settings of ``cfg``."""
    return TrainerConfig(
        iterations=cfg.iterations,
        rollouts_per_iteration=cfg.rollouts_per_iteration,
        num_envs=cfg.num_envs,
        parallel=cfg.parallel,
        seed=cfg.seed,
        output_dir=cfg.output_dir,
        logger=cfg.logger,
        resume=cfg.resume,
        pilqr=cfg.pilqr,
        rollouts=cfg.rollouts,
        backend=cfg.backend,
        ray_address=cfg.ray_address,
        ray_workers=cfg.ray_workers,
        world_pool=cfg.world_pool,
        keep=cfg.keep,
        patience=cfg.patience,
    )


def make_training_task(cfg: FoldTrainConfig) -> tuple[TrainingTask, dict]:
    """The fold's training task for ``cfg.cost`` and what the summary records of its demonstration and
    of the controller's action frame (``--action_frame=auto`` resolved from the demonstration)."""
    std = np.array([cfg.init_std_position] * 3 + [cfg.init_std_orientation] * 4)
    demo_info = {"action_frame": "base" if cfg.action_frame == "auto" else cfg.action_frame}
    if cfg.cost == "oracle":
        reference = record_expert_reference(cfg.task, garment=cfg.garment, seed=cfg.demo_seed)
        task = make_fold_task(cfg.task, reference, cfg.weights, std, garment=cfg.garment, init=cfg.init)
    else:
        repo_id, root = encoded_demonstration(cfg)
        demo = DemoGraph.from_dataset(repo_id, root, cfg.demo.episode, task=cfg.task, garment=cfg.garment)
        quat_reference = demo.quat_reference()
        if cfg.action_frame == "auto":
            demo_info["action_frame"] = chosen_action_frame(demo)
        demo_info |= {
            "demo_root": str(root),
            "demo_frames": len(demo),
            "demo_measured": int(demo.measured.sum()),
            "demo_last_sighting": int(np.flatnonzero(demo.measured)[-1]),
            "quat_reference": list(quat_reference),
        }
        imitation = dict(
            make_env=bench_env_factory(cfg),
            horizon=cfg.horizon,
            garment=cfg.garment,
            init=cfg.init,
            seed=cfg.seed,
            lead_out=cfg.lead_out,
            quat_reference=quat_reference,
            approach_anchors=cfg.approach_anchors and cfg.cost == "graph",
            action_frame=demo_info["action_frame"],
            variation=cfg.variation,
        )
        if cfg.cost == "oracle_video":
            truth = recorded_demonstration_truth(
                repo_id, root, cfg.demo.episode, cfg.task, cfg.garment, cfg.demo_seed
            )
            task = make_oracle_video_task(demo, truth, cfg.weights, std, **imitation)
        elif cfg.cost == "tcn":
            folder = cfg.tcn_model or shipped_tcn(cfg.task)
            model = load_tcn(folder)
            demo_info["tcn_model"] = str(folder)
            z_video = demonstration_embeddings(model, repo_id, root, cfg.demo.episode)
            task = make_tcn_task(demo, z_video, model, cfg.tcn_weights, std, **imitation)
        else:
            task = make_graph_task(demo, cfg.cost, cfg.graph_weights, std, **imitation)
    return task, demo_info


def bench_env_factory(cfg: FoldTrainConfig):
    """``--robot``'s training env (`RobotFoldEnv`) factory, or None: the simulated workspace."""
    if cfg.robot is None:
        return None
    from lerobot.robots import make_robot_from_config

    from lerobot_fold.learn.bench_env import RobotFoldEnv

    return lambda: RobotFoldEnv(lambda: make_robot_from_config(cfg.robot), reset_time_s=cfg.reset_time_s)


def encoded_demonstration(cfg: FoldTrainConfig) -> tuple[str, Path]:
    """The STG-encoded demonstration (repo_id, root): ``--demo.root`` if it is encoded, else its encoding
    in output_dir/demo_stg, made once (a resumed run finds it; ``demo_stg_source.json`` says what it
    encodes, and another demonstration there is refused). Without a root the scripted demonstrator
    records one first, into output_dir/demo."""
    from lerobot_fold.learn.demo_outcome import require_scripted_demonstration_folded
    from lerobot_fold.recording import RecordingSpec, record_expert_dataset
    from lerobot_fold.stg.dataset_transform import EncodeOptions, encode_dataset, is_stg_encoded
    from lerobot_fold.stg.sources import GraphSourceConfig
    from lerobot_fold.utils.datasets import check_local_dataset

    out = Path(cfg.output_dir)
    repo_id, root = cfg.demo.repo_id, cfg.demo.root
    if root is not None:
        info = check_local_dataset(root, [cfg.demo.episode], videos=False, arg="--demo.root")
        encoded_already = is_stg_encoded(info["features"])
        if not encoded_already:
            check_local_dataset(root, videos=True, arg="--demo.root")  # encoding reads the videos
        if cfg.demo.check:
            check_recorded_demonstration(cfg, videos_required=not encoded_already)
        if encoded_already:
            return repo_id, Path(root)
    else:
        root = out / "demo"
    source = {
        "root": str(Path(root).resolve()),
        "repo_id": repo_id,
        "task": cfg.task,
        "demo_seed": cfg.demo_seed if cfg.demo.root is None else None,
    }
    encoded, record = out / "demo_stg", out / "demo_stg_source.json"
    if encoded.exists():
        if not record.exists() or json.loads(record.read_text()) != source:
            raise ValueError(
                f"{encoded} encodes another demonstration "
                f"({record.read_text() if record.exists() else '?'}"
                f", not {source}): use another --output_dir"
            )
        return f"{repo_id}_stg", encoded
    if cfg.demo.root is None and not root.exists():
        record_expert_dataset(
            RecordingSpec(
                repo_id=repo_id,
                root=root,
                task=cfg.task,
                garment=cfg.garment,
                embodiment="human",
                episodes=1,
                seed0=cfg.demo_seed,
            )
        )
    if cfg.demo.root is None:  # the scripted demonstrator's: judged before anything learns from it
        require_scripted_demonstration_folded(cfg.task, cfg.garment, cfg.demo_seed, repo_id, root)
    encode_dataset(
        repo_id,
        root,
        encoded,
        f"{repo_id}_stg",
        EncodeOptions(task=cfg.task, graph=GraphSourceConfig(task=cfg.task)),
    )
    write_json(record, source, indent=None)
    return f"{repo_id}_stg", encoded


def check_recorded_demonstration(cfg: FoldTrainConfig, videos_required: bool = True) -> None:
    """`require_completed_demonstration` of ``--demo.root``: a fold not completed is refused, a
    recording that cannot be judged is named in a warning and learned from (so is an encoded copy
    without its videos, unless ``videos_required``)."""
    from lerobot_fold.learn.demo_check import UnjudgedDemonstrationError, require_completed_demonstration
    from lerobot_fold.utils.datasets import check_local_dataset

    warn = logging.getLogger(__name__).warning
    if not videos_required:
        try:
            check_local_dataset(cfg.demo.root, [cfg.demo.episode], videos=True, arg="--demo.root")
        except (FileNotFoundError, ValueError) as exc:
            warn("not judged before learning (its videos cannot be read): %s", exc)
            return
    try:
        require_completed_demonstration(cfg.demo.repo_id, cfg.demo.root, cfg.demo.episode, task=cfg.task)
    except UnjudgedDemonstrationError as exc:
        warn("not judged before learning: %s", exc)


def save_policy(
    tvlg: TVLG,
    out: Path,
    task: str,
    cost: str,
    quat_reference: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0),
    action_frame: str = "base",
    garment: str | None = None,
    image_size: tuple[int, int] | None = None,
) -> Path:
    """Write ``tvlg`` as an stg_pilqr LeRobot pretrained folder (config, safetensors, processors); the
    graph, stg and tcn costs make a policy that reads pixels (graph source perception), its plate
    quaternion in ``quat_reference``'s hemisphere and its actions in ``action_frame``, as in training;
    ``garment``: the one it learned, ``image_size``: (H, W) of its camera's frames in training (both
    recorded: episodes of another garment or frame size are named)."""
    policy_cfg = StgPilqrConfig(
        horizon=tvlg.T,
        task=task,
        garment=garment,
        cost=cost,
        graph_source="oracle" if cost == "oracle" else "perception",
        quat_reference=list(quat_reference),
        action_frame=action_frame,
    )
    if image_size is not None and policy_cfg.graph_source == "perception":
        h, w = image_size
        keys = camera_keys(policy_cfg.camera)
        policy_cfg.input_features[keys["rgb"]] = PolicyFeature(type=FeatureType.VISUAL, shape=(3, h, w))
        policy_cfg.input_features[keys["depth"]] = PolicyFeature(type=FeatureType.ENV, shape=(h, w, 1))
    policy = StgPilqrPolicy.from_tvlg(policy_cfg, tvlg)
    policy.save_pretrained(out)
    pre, post = make_stg_pilqr_pre_post_processors(policy_cfg)
    pre.save_pretrained(out)
    post.save_pretrained(out)
    return out


def trained_image_size(cfg: FoldTrainConfig, camera: str = "workspace") -> tuple[int, int] | None:
    """(H, W) of the frames the training rollouts' camera sends: the simulated workspace's, a
    ``ur5_sim``'s ``image_height`` x ``image_width``, a ``ur5`` camera config's; None if not set."""
    if cfg.robot is None:
        options = FoldEnvOptions()
        return options.image_height, options.image_width
    if hasattr(cfg.robot, "image_height"):
        return cfg.robot.image_height, cfg.robot.image_width
    config = getattr(cfg.robot, "cameras", {}).get(camera)
    if config is not None and config.height and config.width:
        return config.height, config.width
    return None


@draccus.wrap()
def _main(cfg: FoldTrainConfig) -> None:
    summary = train_fold_policy(cfg)
    print(json.dumps(summary))


def main() -> None:
    from lerobot.utils.import_utils import register_third_party_plugins

    logging.basicConfig(level=logging.INFO, format="%(message)s")
    register_third_party_plugins()  # --robot.type=ur5_sim / ur5
    run_cli(_main)


if __name__ == "__main__":
    main()
