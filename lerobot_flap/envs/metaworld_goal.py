"""A goal-image MetaWorld env for FLAP: the camera image and the episode's own goal image.

Tasks are MetaWorld v3 tasks (``drawer-open-v3``, ...) or the tabletop scene's behaviours and composite
targets (``tabletop-*``, ``flap-task-a/b/c``, see :mod:`lerobot_flap.envs.tabletop`). The goal image of an
episode is rendered from that episode's goal state: the task's scripted expert (``metaworld.policies``'
own, ``TCPReach`` or ``GradualPush`` from :mod:`.metaworld_suite`, or the tabletop's multi-stage expert)
is run from the episode's initial state (same seed) until success, the state ``goal_settle_steps`` after
the first success is rendered (inside the success region, not on its edge: see
``FLAPMetaWorldEnvConfig``), and the episode restarts from the same initial state. If the expert
fails within ``max_expert_steps``, the episode is re-seeded (deterministically) and the number of re-seeds
is counted.
"""

from __future__ import annotations

import logging
import warnings

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..errors import check
from .scene import CAMERAS, apply_appearance, apply_viewpoint, camera_pose, configure_fast_rendering, upright
from .suites import suite_of, suites
from .tabletop import TabletopLayout

RESEED_STRIDE = 1_000_003  # the next seed tried after an expert failure

# MetaWorld's scripted policies warn on every high-gain move; the env clips actions to [-1, 1] anyway
warnings.filterwarnings(
    "ignore", message=r"Constant\(s\) may be too high", module="metaworld.policies.policy"
)


def check_task_and_camera(
    task: str, camera: str, task_flag: str = "env.task", camera_flag: str = "env.camera"
) -> None:
    """A UsageError naming the flag unless a suite runs ``task`` and ``camera`` is a camera."""
    known = "; ".join(f"a {s.name} task ({', '.join(s.tasks())})" for s in suites())
    check(suite_of(task) is not None, task_flag, task, f"unknown task; use {known}")
    check(camera in CAMERAS, camera_flag, camera, f"unknown camera; use one of {', '.join(CAMERAS)}")


class GoalMetaWorldEnv(gym.Env):
    """Observation ``{"pixels": {"image", "goal"}, "agent_pos"}``: upright ``(S, S, 3)`` uint8 images at
    ``image_size`` and the 4-d hand position + gripper state; 4-d actions in [-1, 1]; ``is_success`` from
    MetaWorld (or the tabletop's object states). The MuJoCo env is created on first use, inside the worker
    process of an async vector env. ``layout`` sets the tabletop's randomization ranges. ``full_meshes``
    draws every triangle of MuJoCo's meshes, not only the detail ``image_size`` pixels show (slower; the
    states are the same either way).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 80}

    def __init__(
        self,
        task: str,
        camera: str = "corner3",
        image_size: int = 48,
        episode_length: int = 400,
        appearance: int = -1,
        viewpoint: int = -1,
        max_expert_steps: int = 300,
        goal_settle_steps: int = 20,
        terminate_on_success: bool = True,
        max_reseeds: int = 20,
        layout: TabletopLayout | None = None,
        full_meshes: bool = False,
    ):
        super().__init__()
        check_task_and_camera(task, camera)
        self.suite = suite_of(task)
        self.layout = (layout or TabletopLayout()).check() if self.suite.takes_layout else None
        self.task, self.camera, self.image_size = task, camera, image_size
        self.episode_length, self.appearance, self.viewpoint = episode_length, appearance, viewpoint
        self.max_expert_steps, self.max_reseeds = max_expert_steps, max_reseeds
        self.goal_settle_steps, self.terminate_on_success = goal_settle_steps, terminate_on_success
        self.full_meshes = full_meshes
        self.reseeds = 0  # expert failures that forced a re-seed, over this env's lifetime
        self._env = None
        self._t = 0
        self._goal: np.ndarray | None = None
        self._raw_obs: np.ndarray | None = None
        self._frame: np.ndarray | None = None  # the current observation's image, until the next step or reset
        self.episode_seed: int | None = None
        self.task_description = task
        img = spaces.Box(0, 255, (image_size, image_size, 3), np.uint8)
        self.observation_space = spaces.Dict(
            {
                "pixels": spaces.Dict({"image": img, "goal": img}),
                "agent_pos": spaces.Box(-1000.0, 1000.0, (4,), np.float64),
            }
        )
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self._max_episode_steps = episode_length

    # --- MetaWorld -----------------------------------------------------------------------------------

    def _ensure_env(self):
        if self._env is None:
            env, self._expert = self.suite.make(self.task, self.camera, self.image_size, self.layout)
            configure_fast_rendering(env.model, self.camera, self.image_size, self.full_meshes)
            self._base_rgba = env.model.mat_rgba.copy()
            self._base_camera_pose = camera_pose(env.model, self.camera)
            self._env = env
        return self._env

    def _reset_to(self, seed: int) -> np.ndarray:
        env = self._ensure_env()
        self._frame = None
        env.seed(seed)
        obs, _ = env.reset(seed=seed)
        if hasattr(self._expert, "reset"):  # the tabletop's multi-stage expert keeps its stage
            self._expert.reset()
        return obs

    def render(self) -> np.ndarray:
        """The current frame. ``lerobot-eval`` asks for it after every step to write its videos: the frame
        the step already rendered for the observation is returned, not drawn twice (each draw is most of a
        step's cost under software GL)."""
        return self._draw() if self._frame is None else self._frame

    def _draw(self) -> np.ndarray:
        env = self._ensure_env()
        # gymnasium makes a renderer's GL context current only when one env holds two viewers: with several
        # envs in one process (the collector keeps one per task) a render would draw this scene with the
        # last-created env's context, i.e. another model's meshes (a frame filled by a red arm).
        env.mujoco_renderer._get_viewer(env.render_mode).make_context_current()
        return upright(env.render(), self.camera)

    def expert_action(self, raw_obs: np.ndarray | None = None) -> np.ndarray:
        """The scripted expert's action for the current (or given) 39-d MetaWorld observation."""
        return np.asarray(self._expert.get_action(self._raw_obs if raw_obs is None else raw_obs), np.float32)

    def _render_goal(self, seed: int) -> np.ndarray | None:
        """Run the expert from the initial state of ``seed`` until success and ``goal_settle_steps`` on; the
        rendered last success state (``None`` if the expert never succeeds)."""
        obs = self._reset_to(seed)
        for _ in range(self.max_expert_steps):
            obs, _, _, _, info = self._env.step(self.expert_action(obs))
            if info.get("success"):
                break
        else:
            return None
        goal = self._draw()
        for _ in range(self.goal_settle_steps):
            obs, _, _, _, info = self._env.step(self.expert_action(obs))
            if not info.get("success"):
                break  # the expert left the success region: keep its last success state
            goal = self._draw()
        return goal

    # --- gym API -------------------------------------------------------------------------------------

    def reset(self, seed: int | None = None, options: dict | None = None):
        """``options={"render_goal": False}`` skips the expert's goal rendering (the collector's use);
        ``options={"appearance": k}`` recolours the scene and ``options={"viewpoint": k}`` moves the camera,
        for this and later episodes."""
        super().reset(seed=seed)
        options = options or {}
        self._ensure_env()
        self.appearance = int(options.get("appearance", self.appearance))
        apply_appearance(self._env.model, self._base_rgba, self.appearance)
        self.viewpoint = int(options.get("viewpoint", self.viewpoint))
        apply_viewpoint(self._env.model, self.camera, self._base_camera_pose, self.viewpoint)
        episode_seed = int(self.np_random.integers(2**31 - 1)) if seed is None else int(seed)
        if not options.get("render_goal", True):
            self._goal = np.zeros((self.image_size, self.image_size, 3), np.uint8)
            self.episode_seed = episode_seed
            self._raw_obs = self._reset_to(episode_seed)
            self._t = 0
            return self._observation(), {"is_success": False, "episode_seed": episode_seed}
        for _ in range(self.max_reseeds + 1):
            goal = self._render_goal(episode_seed)
            if goal is not None:
                break
            self.reseeds += 1
            logging.info(
                f"{self.task}: the expert failed from seed {episode_seed}; re-seeding ({self.reseeds} so far)"
            )
            episode_seed += RESEED_STRIDE
        else:
            raise RuntimeError(
                f"{self.task}: the scripted expert failed {self.max_reseeds + 1} times in a row."
            )
        self._goal, self.episode_seed = goal, episode_seed
        self._raw_obs = self._reset_to(episode_seed)
        self._t = 0
        return self._observation(), {
            "is_success": False,
            "episode_seed": episode_seed,
            "reseeds": self.reseeds,
        }

    def step(self, action):
        action = np.asarray(action, dtype=np.float32)
        if action.shape != (4,):
            raise ValueError(f"Expected a 4-d action, got shape {action.shape}.")
        self._raw_obs, reward, _, _, info = self._env.step(np.clip(action, -1.0, 1.0))
        self._frame = None
        self._t += 1
        success = bool(info.get("success", 0))
        terminated = success and self.terminate_on_success
        truncated = self._t >= self.episode_length
        out = {"is_success": success, "task": self.task}
        if terminated or truncated:
            out["final_info"] = {"is_success": success, "task": self.task}
        return self._observation(), float(reward), terminated, truncated, out

    def _observation(self) -> dict:
        self._frame = self._draw()
        return {
            "pixels": {"image": self._frame, "goal": self._goal},
            "agent_pos": self._raw_obs[:4].astype(np.float64),
        }

    @property
    def goal_image(self) -> np.ndarray:
        return self._goal

    def close(self):
        if self._env is not None:
            self._env.close()
            self._env = None
