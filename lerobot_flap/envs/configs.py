"""``--env.type=flap_metaworld``: registered with LeRobot when ``lerobot_flap`` is imported."""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig

from ..configuration_flap import GOAL_IMAGE_KEY
from ..errors import check
from .suites import suite_of
from .tabletop import TabletopLayout

IMAGE_KEY = "observation.images.image"  # where the camera image lands (and what the collector stores)


@EnvConfig.register_subclass("flap_metaworld")
@dataclass
class FLAPMetaWorldEnvConfig(EnvConfig):
    """A MetaWorld v3 task, or a tabletop-scene task, seen by one camera, with the episode's goal image as a
    second image (each field's comment is its ``--help`` line)."""

    # a MetaWorld v3 task name, e.g. drawer-open-v3; a tabletop behaviour (tabletop-drawer-open,
    # tabletop-drawer-close, tabletop-push-puck, tabletop-push-block, tabletop-reach); or a composite target,
    # flap-task-a / flap-task-b / flap-task-c (the paper's Tasks A, B, C)
    task: str = "drawer-open-v3"
    camera: str = "corner3"  # one of topview, corner, corner2, corner3, behindGripper, gripperPOV
    image_size: int = 48  # side of the rendered images (rendered at this size, shadows and multisampling off)
    # steps before truncation (400, the paper's and the released code's sim episodes). The scripted experts
    # need 30-90 steps for a single MetaWorld task and 160-190 for a composite one; a learned policy moves
    # more cautiously, and an episode as short as the expert's leaves it no slack.
    episode_length: int = 400
    appearance: int = -1  # -1 for MetaWorld's default look, k >= 0 for the k-th recoloured variant
    # -1 for the camera where MetaWorld mounts it, k >= 0 for the k-th moved variant (shifted up to 10 cm and
    # turned up to 10 degrees; what lerobot-flap-collect --randomize_viewpoint=true draws)
    viewpoint: int = -1
    max_expert_steps: int = 300  # budget of the scripted expert that renders each episode's goal image
    # the goal image shows the expert's state this many steps after its first success (as long as success
    # holds). The first success state lies on the edge of the success region (reach: the TCP 4.8 cm from the
    # target, success within 5 cm; push: the puck 4.8 cm from its 5 cm region; drawer-open: 2.6 cm short of
    # 3 cm), so a policy that matches that image a few mm off fails; 20 steps on they are 1.6 cm, 2.0 cm and
    # 1.1 cm (results/goal_settle). 0: the first success state.
    goal_settle_steps: int = 20
    # end an episode at the env's first success; false: it runs on to episode_length, success still reported
    # in info. Unset (the default), lerobot-eval ends it at success (its reading of a success) and
    # lerobot-flap-finetune runs it on: the fine-tuning reward fires where mu_z nears the goal image's, which
    # shows the state goal_settle_steps after the first success, so an episode cut at that success never
    # reaches it (why: lerobot-flap-finetune --help, reward_threshold).
    terminate_on_success: bool | None = None
    # the tabletop's per-episode randomization ranges (checked for solvability here)
    layout: TabletopLayout = field(default_factory=TabletopLayout)
    fps: int = 80  # the env's control rate (MetaWorld's: 80 Hz)
    features: dict[str, PolicyFeature] = field(default_factory=dict)  # LeRobot's: filled in from the task
    # LeRobot's: the env's observation keys to the policy's feature names
    features_map: dict[str, str] = field(
        default_factory=lambda: {
            "action": "action",
            "agent_pos": "observation.state",
            "pixels/image": IMAGE_KEY,
            "pixels/goal": GOAL_IMAGE_KEY,
        }
    )

    def __post_init__(self):
        from .metaworld_goal import check_task_and_camera

        check_task_and_camera(self.task, self.camera)
        check(
            self.image_size >= 8,
            "env.image_size",
            self.image_size,
            "must be >= 8 pixels (the policy's image_size, e.g. 48)",
        )
        check(
            self.episode_length >= 1,
            "env.episode_length",
            self.episode_length,
            "must be >= 1 step (default 400)",
        )
        check(
            self.appearance >= -1,
            "env.appearance",
            self.appearance,
            "use -1 for MetaWorld's default look or k >= 0 for the k-th recoloured variant",
        )
        check(
            self.viewpoint >= -1,
            "env.viewpoint",
            self.viewpoint,
            "use -1 for MetaWorld's camera pose or k >= 0 for the k-th moved variant",
        )
        check(self.max_expert_steps >= 1, "env.max_expert_steps", self.max_expert_steps, "must be >= 1 step")
        check(
            self.goal_settle_steps >= 0,
            "env.goal_settle_steps",
            self.goal_settle_steps,
            "must be >= 0 steps (0: the goal is the expert's first success state)",
        )
        check(self.fps >= 1, "env.fps", self.fps, "must be >= 1")
        if suite_of(self.task).takes_layout:
            self.layout.check()
        s = self.image_size
        self.features = {
            "action": PolicyFeature(type=FeatureType.ACTION, shape=(4,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(4,)),
            "pixels/image": PolicyFeature(type=FeatureType.VISUAL, shape=(s, s, 3)),
            "pixels/goal": PolicyFeature(type=FeatureType.VISUAL, shape=(s, s, 3)),
        }

    @property
    def gym_kwargs(self) -> dict:
        return dict(
            task=self.task,
            camera=self.camera,
            image_size=self.image_size,
            episode_length=self.episode_length,
            appearance=self.appearance,
            viewpoint=self.viewpoint,
            max_expert_steps=self.max_expert_steps,
            goal_settle_steps=self.goal_settle_steps,
            terminate_on_success=self.terminate_on_success is not False,  # unset: end at success
            layout=self.layout,
        )

    def make_env(self):
        from .metaworld_goal import GoalMetaWorldEnv

        return GoalMetaWorldEnv(**self.gym_kwargs)

    def create_envs(
        self, n_envs: int, use_async_envs: bool = False
    ) -> dict[str, dict[int, gym.vector.VectorEnv]]:
        """LeRobot's shape: ``{suite: {task_id: VectorEnv}}``, one vector of ``n_envs`` copies of the task."""
        env_cls = gym.vector.AsyncVectorEnv if (use_async_envs and n_envs > 1) else gym.vector.SyncVectorEnv
        kwargs = {"context": "spawn"} if env_cls is gym.vector.AsyncVectorEnv else {}
        return {self.task: {0: env_cls([self.make_env for _ in range(n_envs)], **kwargs)}}
