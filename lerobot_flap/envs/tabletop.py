"""The paper's multi-stage targets (Tasks A, B, C) on a Sawyer tabletop built from MetaWorld's assets.

One scene: MetaWorld's Sawyer and fixed drawer, a free obstacle block that rests against a small fixed
stop beside the drawer handle, a free puck and a visual-only target region on the table. While the block
is in place the drawer is blocked by physics (drawer front -> block -> stop); pushed sideways off the stop,
the block no longer is in the drawer's way.

- single behaviours (the broad data): ``tabletop-drawer-open``, ``tabletop-drawer-close``,
  ``tabletop-push-puck``, ``tabletop-push-block``, ``tabletop-reach``;
- composite targets: ``flap-task-a`` (open the drawer, then slide the puck to the region), ``flap-task-b``
  (close the drawer, then slide the puck to the region), ``flap-task-c`` (push the block out of the
  drawer's way, then open the drawer).

The scene XML is generated at run time from the installed ``metaworld`` package's own include files
(MuJoCo resolves includes relative to the main XML's folder, so the generated file sits beside links to
MetaWorld's ``objects/``, ``scene/`` and ``textures/``). Success comes from object states only.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UsageError
from .metaworld_suite import GradualPush, tcp_aim
from .suites import Suite

# --- fixed geometry (world frame, metres; the drawer is MetaWorld's at (0, 0.9, 0)) ------------------------
DRAWER_POS = (0.0, 0.9, 0.0)
DRAWER_FRONT_Y = 0.80  # the closed drawer's front face
DRAWER_HALF_WIDTH = 0.11  # half the x extent of what slides out (walls, handle)
DRAWER_TRAVEL = 0.16  # slide joint range -0.16..0
BLOCK_HALF = (0.04, 0.06, 0.04)  # the obstacle block, 8 x 12 x 8 cm: it reaches in front of the handle bar
STOP_HALF = (0.035, 0.01, 0.03)  # the fixed stop, 7 x 2 x 6 cm, outside the drawer's sweep
BLOCK_IN_PLACE = (0.10, DRAWER_FRONT_Y - BLOCK_HALF[1] - 0.002)  # against the drawer front, beside the handle
STOP_POS = (0.145, BLOCK_IN_PLACE[1] - BLOCK_HALF[1] - STOP_HALF[1] - 0.002, STOP_HALF[2])
PUCK_RADIUS, PUCK_HALF_HEIGHT = 0.02, 0.02
# A blue the scene has nowhere else: MetaWorld's wood texture on the wooden table left the puck 2 x 2 px of
# brown on brown at 48 px (push-puck 18% -> 30% with this colour, results/tabletop_blue).
PUCK_RGBA = "0.1 0.3 0.95 1"
REGION_RADIUS = 0.05  # the target region's radius: the puck's centre inside it is success
HAND_INIT = (0.0, 0.6, 0.2)
HAND_START_MIN_Z = 0.15  # a hand start clears the drawer, the block and the puck on its way there
HAND_LOW, HAND_HIGH = (-0.5, 0.40, 0.05), (0.5, 1.0, 0.5)

# --- success tolerances -------------------------------------------------------------------------------
OPEN_TOL = CLOSED_TOL = 0.03  # drawer joint within this of fully open (-0.16) / closed (0)
REACH_TOL = 0.05
PUCK_SETTLED = 0.01  # the push goes on past success until the puck's centre is this close to the region's


# --- the behaviours and the tasks made of them ------------------------------------------------------------


def _any_state(rng) -> tuple[bool, bool]:
    """Any state the scene can be in: the drawer open or closed; when closed, the block in place or aside."""
    drawer_open = bool(rng.random() < 0.5)
    return drawer_open, (not drawer_open) and bool(rng.random() < 0.5)


def _metaworld(policy: str) -> Callable:
    """() -> MetaWorld's scripted ``policy`` (``metaworld.policies`` is imported then: MuJoCo is heavy)."""

    def make():
        import metaworld.policies

        return getattr(metaworld.policies, policy)()

    return make


@dataclass(frozen=True)
class Behaviour:
    """One behaviour of the scene, everything about it in one row of ``BEHAVIOURS``.

    start: (rng) -> (drawer open, block in place), the scene a task whose first stage this is starts from.
    done: (env) -> whether the object state satisfies it (success of its stage).
    expert: () -> the scripted policy driving it, fed a MetaWorld observation (``None``: the sideways block
        push below).
    aim: (env) -> (the object the expert's policy reaches for, the position it brings it to).
    at_limit: (env) -> whether the object is as far as it goes (``None``: success is as far as it goes).
        Past success the expert's policy goes on until then (the state settles inside the success region,
        off its edge), then lets go and lifts the hand clear (:class:`TabletopExpert`): MetaWorld's drawer
        policy would pull on, and MuJoCo's soft joint limit lets the drawer 4 cm past its range while
        pulled, a state a goal image must not show (it springs back once let go).
    let_go: the xy move (metres) that lets go of the object before the hand rises: the drawer's pull eased
        (released past its range, it springs back 5 cm, out of success), the hand off the pushed block.
    retreat: whether the hand lifts clear once done. Not for reach, whose end is the hand at its target.
    """

    start: Callable
    done: Callable
    expert: Callable | None
    aim: Callable | None = None
    at_limit: Callable | None = None
    let_go: tuple[float, float] = (0.0, 0.0)
    retreat: bool = True


BEHAVIOURS: dict[str, Behaviour] = {
    "drawer-open": Behaviour(
        start=lambda rng: (False, False),
        done=lambda env: env.drawer_q <= -DRAWER_TRAVEL + OPEN_TOL,
        expert=_metaworld("SawyerDrawerOpenV3Policy"),
        aim=lambda env: (env.handle_pos, env.reach_target),
        at_limit=lambda env: env.drawer_q <= -DRAWER_TRAVEL,
        let_go=(0.0, 0.02),
    ),
    "drawer-close": Behaviour(
        start=lambda rng: (True, False),
        done=lambda env: env.drawer_q >= -CLOSED_TOL,
        expert=_metaworld("SawyerDrawerCloseV3Policy"),
        aim=lambda env: (env.handle_pos, env.reach_target),
        at_limit=lambda env: env.drawer_q >= 0.0,
    ),
    "push-puck": Behaviour(
        start=_any_state,
        done=lambda env: env.puck_in_region(),
        expert=GradualPush,
        aim=lambda env: (env.puck_pos, np.array([*env.region_pos[:2], PUCK_HALF_HEIGHT])),
        at_limit=lambda env: np.linalg.norm(env.puck_pos[:2] - env.region_pos[:2]) <= PUCK_SETTLED,
    ),
    "push-block": Behaviour(
        start=lambda rng: (False, True),
        done=lambda env: env.block_clear(),
        expert=None,
        at_limit=lambda env: env.block_pos[0] >= env.layout.block_aside_x[0],  # where the push ends
        let_go=(-0.02, 0.0),
    ),
    "reach": Behaviour(
        start=_any_state,
        done=lambda env: env.hand_at_target(),
        expert=_metaworld("SawyerReachV3Policy"),
        aim=lambda env: (env.reach_target, tcp_aim(env, env.reach_target)),  # see metaworld_suite.TCPReach
        retreat=False,
    ),
}
# Every task is a sequence of behaviours: each behaviour alone (the broad data), and the paper's targets.
TASK_STAGES: dict[str, tuple[str, ...]] = {
    **{f"tabletop-{b}": (b,) for b in BEHAVIOURS},
    "flap-task-a": ("drawer-open", "push-puck"),
    "flap-task-b": ("drawer-close", "push-puck"),
    "flap-task-c": ("push-block", "drawer-open"),
}
TABLETOP_TASKS = tuple(TASK_STAGES)
COMPOSITE_TASKS = tuple(task for task, stages in TASK_STAGES.items() if len(stages) > 1)


# --- the layout: what is randomized per episode ------------------------------------------------------------


@dataclass
class TabletopLayout:
    """Per-episode randomization ranges (uniform, world frame, metres)."""

    puck_x: tuple[float, float] = (-0.26, -0.14)  # the puck's initial x range
    puck_y: tuple[float, float] = (0.45, 0.56)  # the puck's initial y range
    # the target region's centre, x range (beyond the puck in y, away from the robot)
    region_x: tuple[float, float] = (-0.30, -0.14)
    region_y: tuple[float, float] = (0.62, 0.72)  # the target region's centre, y range
    min_puck_region_distance: float = 0.10  # the puck starts at least this far from the region's centre
    block_aside_x: tuple[float, float] = (0.20, 0.26)  # the block's x when it starts out of the drawer's way
    block_aside_y: tuple[float, float] = (0.69, 0.74)  # the block's y when it starts out of the drawer's way
    block_jitter: float = 0.005  # half-range of the block's x jitter when it starts in place against the stop
    reach_low: tuple[float, float, float] = (-0.2, 0.45, 0.10)  # low corner of the reach targets' box
    reach_high: tuple[float, float, float] = (0.2, 0.65, 0.30)  # high corner of the reach targets' box
    # the box the hand starts in, drawn per episode; low == high (the default: HAND_INIT, where evaluations
    # start) is a fixed start. Broad data whose episodes start the hand where other behaviours leave it is
    # what lets a policy chain behaviours: trained on a fixed start, it opens the drawer in 8 of 8 episodes
    # from there and in 0 of 8 from where the block push ends (results/hand_start)
    hand_low: tuple[float, float, float] = HAND_INIT
    hand_high: tuple[float, float, float] = HAND_INIT  # high corner of the hand starts' box (see hand_low)
    # with a box, the share of episodes that start the hand at HAND_INIT (0, 0.6, 0.2) instead, where
    # evaluations start (results/home_start)
    hand_home_fraction: float = 0.0

    def check(self) -> TabletopLayout:
        """Raise a UsageError naming the range that would make a task unsolvable."""

        def bad(what: str, why: str):
            raise UsageError(f"--env.layout.{what} {why}; change it.")

        for name in ("puck_x", "puck_y", "region_x", "region_y", "block_aside_x", "block_aside_y"):
            lo, hi = getattr(self, name)
            if lo > hi:
                bad(name, f"= {(lo, hi)} has its low above its high")
        reach_lo, reach_hi = np.array(HAND_LOW) + 0.02, np.array(HAND_HIGH) - 0.02
        for name in ("puck", "region"):
            (x0, x1), (y0, y1) = getattr(self, f"{name}_x"), getattr(self, f"{name}_y")
            if x0 < reach_lo[0] or x1 > reach_hi[0] or y0 < reach_lo[1] or y1 > reach_hi[1]:
                bad(
                    f"{name}_x/{name}_y",
                    f"reach outside the arm's workspace x {HAND_LOW[0]}..{HAND_HIGH[0]}, "
                    f"y {HAND_LOW[1]}..{HAND_HIGH[1]}",
                )
            # the open drawer sweeps |x| < DRAWER_HALF_WIDTH down to y = front - travel - handle; keep clear
            if x1 > -(DRAWER_HALF_WIDTH + 0.02) and y1 > DRAWER_FRONT_Y - DRAWER_TRAVEL - 0.12:
                bad(
                    f"{name}_x/{name}_y",
                    "overlap the drawer's sweep and the arm's path to the handle "
                    f"(keep x < {-(DRAWER_HALF_WIDTH + 0.02):.2f} or y below the open drawer)",
                )
        if self.region_y[0] < self.puck_y[1]:
            bad(
                "region_y",
                f"= {self.region_y} must lie beyond puck_y = {self.puck_y} (away from the robot): the "
                "scripted push (MetaWorld's) drags the puck reliably only that way",
            )
        px, py, rx, ry = self.puck_x, self.puck_y, self.region_x, self.region_y
        far = max(abs(a - b) for a in px for b in rx), max(abs(a - b) for a in py for b in ry)
        if np.hypot(*far) < self.min_puck_region_distance + 0.01:
            bad(
                "min_puck_region_distance",
                f"= {self.min_puck_region_distance} cannot be met by the puck and region ranges",
            )
        if self.min_puck_region_distance <= REGION_RADIUS:
            bad(
                "min_puck_region_distance",
                f"must exceed the region radius {REGION_RADIUS} (or the puck starts inside it)",
            )
        if self.block_aside_x[0] - BLOCK_HALF[0] < DRAWER_HALF_WIDTH + 0.02:
            bad(
                "block_aside_x",
                f"puts the block in the drawer's way (its low must be >= "
                f"{DRAWER_HALF_WIDTH + 0.02 + BLOCK_HALF[0]:.2f})",
            )
        if (
            self.block_aside_x[1] > reach_hi[0]
            or self.block_aside_y[1] + BLOCK_HALF[1] > DRAWER_FRONT_Y + 0.05
        ):
            bad("block_aside_x/block_aside_y", "put the block out of reach or behind the drawer")
        if not 0 <= self.block_jitter <= 0.015:
            bad(
                "block_jitter",
                "must be within 0..0.015 (the block must stay against the stop to block the drawer)",
            )
        if np.any(np.array(self.reach_low) < reach_lo) or np.any(np.array(self.reach_high) > reach_hi):
            bad("reach_low/reach_high", f"leave the arm's workspace {HAND_LOW}..{HAND_HIGH}")
        hand_lo, hand_hi = np.array(self.hand_low), np.array(self.hand_high)
        if np.any(hand_lo > hand_hi):
            bad("hand_low/hand_high", f"= {self.hand_low}, {self.hand_high}: a low corner above its high one")
        if np.any(hand_lo < reach_lo) or np.any(hand_hi > reach_hi) or hand_lo[2] < HAND_START_MIN_Z:
            bad(
                "hand_low/hand_high",
                f"leave the arm's workspace {HAND_LOW}..{HAND_HIGH} or start the hand below z = "
                f"{HAND_START_MIN_Z} (it travels there through the scene at reset)",
            )
        if not 0.0 <= self.hand_home_fraction <= 1.0:
            bad("hand_home_fraction", f"= {self.hand_home_fraction} is not a share in [0, 1]")
        return self

    @property
    def random_hand_start(self) -> bool:
        return tuple(self.hand_low) != tuple(self.hand_high)


# --- the scene XML -----------------------------------------------------------------------------------------


def _scene_xml() -> str:
    bx, by, bz = BLOCK_HALF
    sx, sy, sz = STOP_HALF
    return f"""<mujoco>
    <include file="../scene/basic_scene.xml"/>
    <include file="../objects/assets/drawer_dependencies.xml"/>
    <include file="../objects/assets/block_dependencies.xml"/>
    <include file="../objects/assets/xyz_base_dependencies.xml"/>
    <asset>
        <material name="puck_blue" rgba="{PUCK_RGBA}" shininess=".2" reflectance=".2" specular=".5"/>
    </asset>
    <worldbody>
        <include file="../objects/assets/xyz_base.xml"/>
        <body name="drawer" pos="{DRAWER_POS[0]} {DRAWER_POS[1]} {DRAWER_POS[2]}">
            <include file="../objects/assets/drawer.xml"/>
        </body>
        <geom name="stop" type="box" pos="{STOP_POS[0]} {STOP_POS[1]} {STOP_POS[2]}" size="{sx} {sy} {sz}"
              material="wall_metal" contype="1" conaffinity="1" condim="3"/>
        <body name="block" pos="{BLOCK_IN_PLACE[0]} {BLOCK_IN_PLACE[1]} {bz}">
            <joint name="block_joint" type="free" limited="false" damping="0" armature="0"/>
            <inertial pos="0 0 0" mass="0.75" diaginertia="5e-4 8e-4 5e-4"/>
            <geom name="blockGeom" type="box" size="{bx} {by} {bz}" material="block_red"
                  friction="1 0.1 0.002" condim="4" contype="1" conaffinity="1"
                  solimp="0.99 0.99 0.01" solref="0.01 1"/>
        </body>
        <body name="puck" pos="-0.2 0.56 {PUCK_HALF_HEIGHT}">
            <joint name="puck_joint" type="free" limited="false" damping="0" armature="0"/>
            <inertial pos="0 0 0" mass=".75" diaginertia="8.80012e-04 8.80012e-04 8.80012e-04"/>
            <geom name="puckGeom" type="cylinder" size="{PUCK_RADIUS} {PUCK_HALF_HEIGHT}"
                  material="puck_blue"
                  friction="1 0.1 0.002" condim="4" contype="1" conaffinity="1"
                  solimp="0.99 0.99 0.01" solref="0.01 1"/>
        </body>
        <site name="goal" type="cylinder" pos="-0.2 0.5 0.0005" size="{REGION_RADIUS} 0.0005"
              rgba="0 0.8 0 1"/>
    </worldbody>
    <actuator>
        <position ctrllimited="true" ctrlrange="-1 1" joint="r_close" kp="400" user="1"/>
        <position ctrllimited="true" ctrlrange="-1 1" joint="l_close" kp="400" user="1"/>
    </actuator>
    <equality>
        <weld body1="mocap" body2="hand" solref="0.02 1"></weld>
    </equality>
</mujoco>
"""


def scene_xml_path() -> str:
    """Write (once per content and MetaWorld install) the scene XML beside links to MetaWorld's assets."""
    import metaworld

    assets = Path(metaworld.__file__).parent / "assets"
    xml = _scene_xml()
    key = hashlib.sha1((str(assets) + xml).encode()).hexdigest()[:12]
    root = Path(tempfile.gettempdir()) / f"lerobot_flap_tabletop_{key}"
    path = root / "sawyer_xyz" / "flap_tabletop.xml"
    if path.exists():
        return str(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for sub in ("objects", "scene", "textures"):
        try:
            (root / sub).symlink_to(assets / sub, target_is_directory=True)
        except FileExistsError:
            pass
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(xml)
    os.replace(tmp, path)  # atomic: concurrent vector-env workers never read a half-written file
    return str(path)


# --- the MuJoCo env ----------------------------------------------------------------------------------------


def check_tabletop_task(task: str) -> None:
    if task not in TASK_STAGES:
        raise UsageError(f"--env.task={task}: unknown tabletop task; use one of {', '.join(TABLETOP_TASKS)}")


def make_tabletop_env(task: str, layout: TabletopLayout | None = None, **kwargs):
    """The MuJoCo env of ``task`` (``kwargs``: MetaWorld's render_mode, camera_name, width, height)."""
    from .tabletop_env import SawyerTabletopEnv  # MuJoCo and MetaWorld's base env, on first use

    return SawyerTabletopEnv(task, layout, **kwargs)


def _make_tabletop(task: str, camera: str, image_size: int, layout: TabletopLayout | None = None):
    env = make_tabletop_env(
        task, layout, render_mode="rgb_array", camera_name=camera, width=image_size, height=image_size
    )
    return env, TabletopExpert(env)


SUITE = Suite(name="tabletop", tasks=lambda: list(TABLETOP_TASKS), make=_make_tabletop, takes_layout=True)


# --- scripted experts -------------------------------------------------------------------------------------


class TabletopExpert:
    """Scripted expert for a tabletop task: MetaWorld's own drawer and reach policies and ``GradualPush`` per
    stage (fed a synthesized 39-d observation) and a sideways push for the block; between stages the hand
    first rises clear of the objects, and after the last one, once its object is as far as it goes
    (``Behaviour.at_limit``), it lets go, rises clear and stays there. That retreat is what joins the broad
    data's behaviours into tasks: every behaviour's demonstrations start with the hand up, and without it no
    demonstration leaves the state a behaviour ends in (the hand down at the opened drawer's handle, the
    puck), so neither the policy nor the affordance model has seen the way from one behaviour's end to the
    next one's start. Stateful: call :meth:`reset` at each episode start."""

    LIFT_Z = 0.22
    LET_GO_STEPS = 15

    def __init__(self, env, stages: tuple[str, ...] | None = None):
        self.env, self.stages = env, stages or env.stages
        self.policies = {name: b.expert() for name, b in BEHAVIOURS.items() if b.expert}
        self.reset()

    def reset(self) -> None:
        self._stage = 0
        self._lifting = False
        self._release: np.ndarray | None = None  # where the hand lets go after the last stage
        self._let_go_steps = 0
        self._released = False

    def get_action(self, obs: np.ndarray | None = None) -> np.ndarray:
        env, stages = self.env, self.stages
        while self._stage < len(stages) and env.done(stages[self._stage]):
            self._stage += 1
            self._lifting = self._stage < len(stages)
        hand = env.tcp_center
        name = stages[min(self._stage, len(stages) - 1)]
        behaviour = BEHAVIOURS[name]
        if (
            self._release is None
            and self._stage == len(stages)
            and behaviour.retreat
            and (behaviour.at_limit is None or behaviour.at_limit(env))
        ):
            self._release = hand + np.array([*behaviour.let_go, 0.0])
        if self._release is not None and not self._released:
            self._let_go_steps += 1  # at most a few steps: at the block the hand rests against the stop
            away = np.linalg.norm(hand[:2] - self._release[:2]) > 0.005
            if away and self._let_go_steps <= self.LET_GO_STEPS:
                return self._move(hand, self._release, grip=-1.0, p=25.0)
            self._released = True
        if self._lifting or self._released:
            if hand[2] < self.LIFT_Z - 0.02:
                return self._move(hand, np.array([hand[0], hand[1], self.LIFT_Z]), grip=-1.0)
            if self._released:
                return np.array([0.0, 0.0, 0.0, -1.0], np.float32)  # stay, up and open
            self._lifting = False
        if behaviour.expert is None:
            return self._push_block(hand)
        target, goal = behaviour.aim(env)
        synth = np.zeros(39)
        synth[:3], synth[3], synth[4:7], synth[-3:] = (
            env.get_endeff_pos(),
            1.0,
            target,
            goal,
        )  # MetaWorld's obs
        return np.asarray(self.policies[name].get_action(synth), np.float32)

    def _push_block(self, hand: np.ndarray) -> np.ndarray:
        """Come down beside the block on the handle's side, then push it sideways (+x) off the stop."""
        block = self.env.block_pos
        row = block[1] - BLOCK_HALF[1] + 0.012  # in front of the handle bar, so the fingers come down freely
        beside = np.array([block[0] - BLOCK_HALF[0] - 0.02, row, 0.03])
        if (
            abs(hand[1] - row) < 0.02 and hand[2] < 0.06 and hand[0] < block[0]
        ):  # push through to the aside range
            done_x = self.env.layout.block_aside_x[0] + 0.01 - BLOCK_HALF[0] - 0.02
            return self._move(hand, np.array([done_x, row, 0.03]), grip=1.0)
        if np.linalg.norm(hand[:2] - beside[:2]) > 0.015:  # up clear of the handle, then above the spot
            if hand[2] < 0.13:
                return self._move(hand, np.array([hand[0], hand[1], 0.16]), grip=1.0)
            return self._move(hand, np.array([*beside[:2], hand[2]]), grip=1.0)
        return self._move(hand, beside, grip=1.0)  # down beside it

    @staticmethod
    def _move(hand, to, grip: float, p: float = 10.0) -> np.ndarray:
        return np.array([*np.clip((to - hand) * p, -1, 1), grip], np.float32)
