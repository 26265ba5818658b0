"""FLAP's processors: LeRobot's default pipeline plus one step that resizes the encoder's images."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
from lerobot.configs.types import PipelineFeatureType, PolicyFeature
from lerobot.processor import (
    ObservationProcessorStep,
    PolicyAction,
    PolicyProcessorPipeline,
    ProcessorStepRegistry,
    TransitionKey,
)
from lerobot.processor.factory import make_default_policy_processor_steps, make_policy_processor_pipelines
from torch import Tensor

from .configuration_flap import GOAL_IMAGE_KEY, FLAPConfig
from .data.images import resize_images


@ProcessorStepRegistry.register(name="flap_resize_images")
@dataclass
class ResizeImagesProcessorStep(ObservationProcessorStep):
    """Resize the encoder's camera and the goal image to ``size`` x ``size`` (missing keys are left alone)."""

    keys: list[str]
    size: int

    def __call__(self, transition):
        # Once FLAP's feature cache exists the training batches carry no observation at all.
        if transition.get(TransitionKey.OBSERVATION) is None:
            return transition
        return super().__call__(transition)

    def observation(self, observation: dict[str, Tensor]) -> dict[str, Tensor]:
        for key in self.keys:
            if isinstance(observation.get(key), Tensor):
                observation[key] = resize_images(observation[key], self.size)
        return observation

    def get_config(self) -> dict[str, Any]:
        return {"keys": list(self.keys), "size": self.size}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        for key in self.keys:
            if key in features.get(PipelineFeatureType.OBSERVATION, {}):
                ft = features[PipelineFeatureType.OBSERVATION][key]
                features[PipelineFeatureType.OBSERVATION][key] = PolicyFeature(
                    type=ft.type, shape=(ft.shape[0], self.size, self.size)
                )
        return features


def make_flap_pre_post_processors(
    config: FLAPConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Rename -> batch -> device -> normalize -> resize images; unnormalize -> cpu.

    Actions are normalized to [-1, 1] with the dataset's min/max (``normalization_mapping``); the camera
    ``config.image_key`` and the goal image ``observation.images.goal`` are resized to ``config.image_size``.
    """
    if config.image_key is None:
        config.validate_features()
    s = make_default_policy_processor_steps(config, dataset_stats)
    resize = ResizeImagesProcessorStep(keys=[config.image_key, GOAL_IMAGE_KEY], size=config.image_size)
    return make_policy_processor_pipelines(
        input_steps=[s.rename_observations, s.add_batch_dim, s.to_device, s.normalize, resize],
        output_steps=[s.unnormalize, s.to_cpu],
    )
