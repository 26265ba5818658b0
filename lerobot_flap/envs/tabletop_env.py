"""The tabletop scene as a MuJoCo env: MetaWorld's Sawyer base (``SawyerXYZEnv``) with the drawer, the block
and the puck. Imported on first use only (:func:`lerobot_flap.envs.tabletop.make_tabletop_env`): it pulls
in MuJoCo."""

import numpy as np
from gymnasium.spaces import Box
from metaworld.sawyer_xyz_env import SawyerXYZEnv

from .tabletop import (
    BEHAVIOURS,
    BLOCK_HALF,
    BLOCK_IN_PLACE,
    DRAWER_FRONT_Y,
    DRAWER_HALF_WIDTH,
    DRAWER_TRAVEL,
    HAND_HIGH,
    HAND_INIT,
    HAND_LOW,
    PUCK_HALF_HEIGHT,
    REACH_TOL,
    REGION_RADIUS,
    TASK_STAGES,
    TabletopLayout,
    check_tabletop_task,
    scene_xml_path,
)


class SawyerTabletopEnv(SawyerXYZEnv):
    """MetaWorld's Sawyer base with three objects; the 39-d observation's object slots hold the drawer
    handle and the puck (the block's state is read from ``block_pos``)."""

    def __init__(
        self,
        task: str,
        layout: TabletopLayout | None = None,
        render_mode=None,
        camera_name=None,
        width: int = 480,
        height: int = 480,
    ):
        check_tabletop_task(task)
        self.task, self.stages = task, TASK_STAGES[task]
        self.layout = (layout or TabletopLayout()).check()
        super().__init__(
            hand_low=HAND_LOW,
            hand_high=HAND_HIGH,
            render_mode=render_mode,
            camera_name=camera_name,
            width=width,
            height=height,
        )
        self._set_task_called = True  # no MetaWorld Task object: the layout is sampled in reset_model
        self.hand_init_pos = np.array(HAND_INIT)
        self.goal_space = Box(np.array(HAND_LOW), np.array(HAND_HIGH), dtype=np.float64)
        self._random_reset_space = self.goal_space
        self._target_pos = np.array([-0.2, 0.5, 0.0005])
        self.reach_target = np.array(HAND_INIT)
        self.max_path_length = 10**9

    @property
    def model_name(self) -> str:
        return scene_xml_path()

    # object states
    @property
    def drawer_q(self) -> float:
        return float(self.data.joint("goal_slidey").qpos[0])

    @property
    def handle_pos(self) -> np.ndarray:
        return self.get_body_com("drawer_link") + np.array([0.0, -0.16, 0.0])

    @property
    def puck_pos(self) -> np.ndarray:
        return self.data.body("puck").xpos.copy()

    @property
    def block_pos(self) -> np.ndarray:
        return self.data.body("block").xpos.copy()

    @property
    def region_pos(self) -> np.ndarray:
        return self._target_pos.copy()

    def done(self, behaviour: str) -> bool:
        """Whether the object state satisfies one behaviour."""
        return bool(BEHAVIOURS[behaviour].done(self))

    def puck_in_region(self) -> bool:
        return bool(np.linalg.norm(self.puck_pos[:2] - self._target_pos[:2]) <= REGION_RADIUS)

    def hand_at_target(self) -> bool:
        return bool(np.linalg.norm(self.tcp_center - self.reach_target) <= REACH_TOL)

    def block_clear(self) -> bool:
        """The block is out of the drawer's path: beside it in x, or in front of the open drawer."""
        x, y, _ = self.block_pos
        return (
            abs(x) - BLOCK_HALF[0] > DRAWER_HALF_WIDTH
            or y + BLOCK_HALF[1] < DRAWER_FRONT_Y - DRAWER_TRAVEL - 0.01
        )

    # MetaWorld hooks
    def _get_pos_objects(self):
        return np.hstack([self.handle_pos, self.puck_pos])

    def _get_quat_objects(self):
        return np.hstack([self.data.body("drawer_link").xquat, self.data.body("puck").xquat])

    def _get_id_main_object(self) -> int:
        return self.data.geom("puckGeom").id

    def reset_model(self):
        rng, lay = self.np_random, self.layout
        drawer_open, block_in_place = BEHAVIOURS[self.stages[0]].start(rng)
        self.data.joint("goal_slidey").qpos[0] = -DRAWER_TRAVEL if drawer_open else 0.0
        if block_in_place:
            block_xy = (
                BLOCK_IN_PLACE[0] + rng.uniform(-lay.block_jitter, lay.block_jitter),
                BLOCK_IN_PLACE[1],
            )
        else:
            block_xy = (rng.uniform(*lay.block_aside_x), rng.uniform(*lay.block_aside_y))
        self._set_free_body("block_joint", (*block_xy, BLOCK_HALF[2]))
        puck_xy, region_xy = self._puck_and_region(rng)
        self._set_free_body("puck_joint", (*puck_xy, PUCK_HALF_HEIGHT))
        self._target_pos = np.array([*region_xy, 0.0005])
        self.model.site("goal").pos = self._target_pos
        self.reach_target = rng.uniform(lay.reach_low, lay.reach_high)
        # drawn only when it varies: with a fixed start every draw is the same as before the box existed, and
        # with no episode starting home as before the home share existed
        if not lay.random_hand_start:
            self.hand_init_pos = np.array(lay.hand_low)
        elif lay.hand_home_fraction > 0 and rng.uniform() < lay.hand_home_fraction:
            self.hand_init_pos = np.array(HAND_INIT)
        else:
            self.hand_init_pos = rng.uniform(lay.hand_low, lay.hand_high)
        self._reset_hand()
        self.prev_obs = self._get_curr_obs_combined_no_goal()
        return self._get_obs()

    def _puck_and_region(self, rng):
        lay = self.layout
        puck = np.array([rng.uniform(*lay.puck_x), rng.uniform(*lay.puck_y)])
        for _ in range(1000):
            region = np.array([rng.uniform(*lay.region_x), rng.uniform(*lay.region_y)])
            if np.linalg.norm(region - puck) >= lay.min_puck_region_distance:
                return puck, region
        raise RuntimeError("no target region far enough from the puck; widen the layout's region ranges")

    def _set_free_body(self, joint: str, pos) -> None:
        j = self.data.joint(joint)
        j.qpos[:] = [*pos, 1.0, 0.0, 0.0, 0.0]
        j.qvel[:] = 0.0

    def evaluate_state(self, obs, action):
        success = all(self.done(b) for b in self.stages)
        return 0.0, {"success": float(success), "stage": self.current_stage()}

    def current_stage(self) -> int:
        """How many stages are satisfied in order (the first unsatisfied stage's index)."""
        for i, b in enumerate(self.stages):
            if not self.done(b):
                return i
        return len(self.stages)
