"""Processors of stg_pilqr: assemble the 21-D fold state from observation.state and environment_state.

The state s_t of the paper's Sec. III-C (`lerobot_fold.stg.state`).
"""

from dataclasses import dataclass

from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.processor import (
    ObservationProcessorStep,
    ProcessorStepRegistry,
    make_default_policy_processor_steps,
)
from lerobot.processor.factory import make_policy_processor_pipelines
from lerobot.utils.constants import OBS_ENV_STATE, OBS_STATE

from lerobot_fold.stg.state import FOLD_STATE_DIM, assemble_state

PILQR_STATE = "observation.pilqr_state"


@ProcessorStepRegistry.register("stg_pilqr_state")
@dataclass
class PilqrStateProcessorStep(ObservationProcessorStep):
    """Adds ``observation.pilqr_state`` [B, 21]: plate position, joints, anchors, distances, plate quaternion."""

    def observation(self, observation: dict) -> dict:
        missing = [k for k in (OBS_STATE, OBS_ENV_STATE) if k not in observation]
        if missing:
            raise KeyError(f"stg_pilqr needs {missing} in the observation (got {sorted(observation)}): run the fold "
                           "env with --env.graph_state=oracle so it sends environment_state")
        observation = dict(observation)
        observation[PILQR_STATE] = assemble_state(observation[OBS_STATE], observation[OBS_ENV_STATE])
        return observation

    def transform_features(self, features: dict) -> dict:
        features[PipelineFeatureType.OBSERVATION][PILQR_STATE] = PolicyFeature(type=FeatureType.STATE,
                                                                              shape=(FOLD_STATE_DIM,))
        return features


def make_stg_pilqr_pre_post_processors(config, dataset_stats=None):
    s = make_default_policy_processor_steps(config, dataset_stats, normalizer_device=config.device)
    return make_policy_processor_pipelines(
        input_steps=[s.rename_observations, s.add_batch_dim, s.to_device, s.normalize, PilqrStateProcessorStep()],
        output_steps=[s.unnormalize, s.to_cpu],
    )
