"""The tabletop scene (Tasks A, B, C): real blocking physics, solvable experts, LeRobot's make_env,
the collector mixing it with MetaWorld, and bad input (goal images, determinism: tests/test_env.py)."""

import json

import mujoco
import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.envs.factory import make_env
from lerobot.envs.utils import preprocess_observation

from lerobot_flap.envs.configs import FLAPMetaWorldEnvConfig
from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.envs.tabletop import (
    COMPOSITE_TASKS,
    HAND_INIT,
    TabletopExpert,
    TabletopLayout,
    make_tabletop_env,
)
from lerobot_flap.errors import UsageError
from tests.helpers import run_cli


def _rollout(env, expert, steps: int) -> bool:
    for _ in range(steps):
        _, _, _, _, info = env.step(expert.get_action())
        if info["success"]:
            return True
    return False


def test_the_block_really_blocks_the_drawer_until_pushed_away():
    env = make_tabletop_env("flap-task-c")
    env.seed(0)
    env.reset()
    assert not env.block_clear() and env.drawer_q > -0.005
    opened = _rollout(env, TabletopExpert(env, stages=("drawer-open",)), 250)  # pull the handle first
    assert not opened and env.drawer_q > -0.03, f"the drawer opened to {env.drawer_q:.3f} past the block"
    assert not env.block_clear()
    assert _rollout(env, TabletopExpert(env, stages=("push-block", "drawer-open")), 300)
    assert env.block_clear() and env.drawer_q < -0.13


@pytest.mark.parametrize("task", COMPOSITE_TASKS)
def test_two_stage_experts_solve_nine_of_ten_seeded_episodes(task):
    env = make_tabletop_env(task)
    expert = TabletopExpert(env)
    solved = 0
    for seed in range(10):
        env.seed(seed)
        env.reset()
        expert.reset()
        ok = _rollout(env, expert, 400)
        assert not ok or env.current_stage() == 2  # success is both stages done
        solved += ok
    assert solved >= 9, f"{task}: the expert solved {solved}/10"


def test_success_needs_both_stages_in_the_final_state():
    env = make_tabletop_env("flap-task-a")
    env.seed(1)
    env.reset()
    expert = TabletopExpert(env, stages=("drawer-open",))
    for _ in range(200):
        _, _, _, _, info = env.step(expert.get_action())
    assert env.done("drawer-open") and not info["success"] and info["stage"] == 1  # the puck is not there yet


def test_the_puck_stands_out_from_the_table_in_the_48_px_camera():
    """The policy must find the puck in the image: taking it off the table changes some pixels strongly (its
    old wood texture, brown on the brown table, changed them by 37-96 of 255, in some views none by 60)."""
    env = GoalMetaWorldEnv("tabletop-push-puck", "corner", image_size=48)
    for seed in range(5):
        env.reset(seed=seed, options={"render_goal": False})
        with_puck = env.render().astype(int)
        env._env._set_free_body("puck_joint", (0.0, 0.0, -1.0))  # under the table
        mujoco.mj_forward(env._env.model, env._env.data)
        change = np.abs(with_puck - env._draw().astype(int)).max(-1)  # render() would return the cached frame
        assert (change > 120).sum() >= 2, f"seed {seed}: the puck shows in {(change > 120).sum()} pixels"


def test_vectorized_through_lerobot_make_env():
    cfg = FLAPMetaWorldEnvConfig(task="flap-task-c", camera="corner3")
    assert cfg.episode_length == 400  # the paper's
    vec = make_env(cfg, n_envs=2)["flap-task-c"][0]
    try:
        obs, _ = vec.reset(seed=[0, 1])
        batch = preprocess_observation(obs)
        assert batch["observation.images.goal"].shape == (2, 3, 48, 48)
        _, _, _, _, info = vec.step(np.zeros((2, 4), np.float32))
        assert not info["is_success"].any()
    finally:
        vec.close()


def test_unknown_task_and_unsolvable_layout_are_refused_at_construction():
    with pytest.raises(UsageError, match="flap-task-c"):
        FLAPMetaWorldEnvConfig(task="flap-task-d")
    with pytest.raises(
        UsageError, match="block_aside_x"
    ):  # 'aside' would leave the block in the drawer's way
        FLAPMetaWorldEnvConfig(task="flap-task-c", layout=TabletopLayout(block_aside_x=(0.10, 0.20)))
    with pytest.raises(UsageError, match="puck_x"):  # the puck would start in the open drawer's sweep
        GoalMetaWorldEnv("flap-task-a", layout=TabletopLayout(puck_x=(-0.1, 0.1)))
    with pytest.raises(UsageError, match="region_y"):  # toward the robot: the scripted push loses the puck
        TabletopLayout(region_y=(0.45, 0.55)).check()
    with pytest.raises(UsageError, match="min_puck_region_distance"):
        TabletopLayout(min_puck_region_distance=0.5).check()


def test_collector_mixes_tabletop_behaviours_with_metaworld_tasks(tmp_path):
    root = tmp_path / "broad"
    result = run_cli(
        [
            "lerobot-flap-collect",
            "--repo_id=local/mixed",
            f"--root={root}",
            "--tasks=[reach-v3,tabletop-push-block,tabletop-drawer-open]",
            "--cameras=[corner2,corner3]",
            "--holdout=[tabletop-drawer-open@corner3]",
            "--episodes_per_pair=1",
            "--episode_length=20",
        ]
    )
    assert result.returncode == 0, result.stderr[-3000:]
    ds = LeRobotDataset("local/mixed", root=root)
    records = [json.loads(line) for line in (root / "meta" / "flap_episodes.jsonl").read_text().splitlines()]
    assert {(r["task"], r["camera"]) for r in records} == {
        ("reach-v3", "corner2"),
        ("reach-v3", "corner3"),
        ("tabletop-push-block", "corner2"),
        ("tabletop-push-block", "corner3"),
        ("tabletop-drawer-open", "corner2"),
    }
    assert ds.num_frames == 100 and ds[ds.num_frames - 1]["observation.images.image"].shape == (3, 48, 48)

    composite = run_cli(
        ["lerobot-flap-collect", "--repo_id=local/x", f"--root={tmp_path / 'x'}", "--tasks=[flap-task-a]"]
    )
    assert composite.returncode != 0 and "single behaviours" in composite.stderr
    unsolvable = run_cli(
        [
            "lerobot-flap-collect",
            "--repo_id=local/x",
            f"--root={tmp_path / 'x'}",
            "--tasks=[tabletop-push-puck]",
            "--layout.region_x=[0.0,0.1]",
        ]
    )
    assert unsolvable.returncode != 0 and "region_x" in unsolvable.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("behaviour", ["drawer-open", "drawer-close", "push-puck", "push-block"])
def test_each_object_behaviour_ends_with_the_hand_lifted_clear_and_its_object_left_done(behaviour):
    """The broad data's demonstrations each start with the hand up; the expert's retreat after its behaviour
    (let go, rise, stay) is the one way the data shows out of a behaviour's end, so the planner and the
    policy can chain behaviours into Tasks A-C. Before it the hand stayed down at the object."""
    env = make_tabletop_env(f"tabletop-{behaviour}")
    expert = TabletopExpert(env)
    env.seed(0)
    env.reset()
    expert.reset()
    assert _rollout(env, expert, 200)
    for _ in range(100):
        env.step(expert.get_action())
    assert env.done(behaviour) and env.tcp_center[2] >= TabletopExpert.LIFT_Z - 0.03


def test_a_hand_start_box_varies_only_the_hand_and_every_expert_still_solves_its_behaviour():
    """``layout.hand_low/hand_high``: the broad data's episodes start the hand anywhere in the box (where
    other behaviours leave it), and every expert still solves its behaviour; a fixed start stays HAND_INIT."""
    box = TabletopLayout(hand_low=(-0.3, 0.45, 0.15), hand_high=(0.3, 0.75, 0.28))
    fixed, varied = make_tabletop_env("tabletop-drawer-open"), make_tabletop_env("tabletop-drawer-open", box)
    starts = []
    for seed in range(4):
        fixed.reset(seed=seed)
        varied.reset(seed=seed)
        assert np.allclose(fixed.hand_init_pos, HAND_INIT)
        assert np.all(varied.hand_init_pos >= box.hand_low) and np.all(varied.hand_init_pos <= box.hand_high)
        assert np.linalg.norm(varied.tcp_center[:2] - varied.hand_init_pos[:2]) < 0.01  # the hand got there
        starts.append(varied.hand_init_pos)
    assert np.ptp(np.array(starts), axis=0).min() > 0.02
    for behaviour in ("drawer-open", "push-block"):
        env = make_tabletop_env(f"tabletop-{behaviour}", box)
        expert = TabletopExpert(env)
        env.reset(seed=1)
        expert.reset()
        assert _rollout(env, expert, 200), behaviour
    with pytest.raises(UsageError, match="hand_low/hand_high"):
        TabletopLayout(hand_low=(0.0, 0.6, 0.05), hand_high=(0.1, 0.7, 0.2)).check()  # through the objects
    with pytest.raises(UsageError, match="hand_low/hand_high"):
        TabletopLayout(hand_low=(0.1, 0.6, 0.2), hand_high=(0.0, 0.7, 0.2)).check()


def test_a_home_share_starts_that_share_of_episodes_where_evaluations_start_and_the_rest_in_the_box():
    """``layout.hand_home_fraction``: with a box, about that share of episodes starts the hand at HAND_INIT
    (where evaluations start), the others in the box; at 0, none, and the collection plan omits the field."""
    box = dict(hand_low=(-0.3, 0.45, 0.15), hand_high=(0.3, 0.75, 0.28))
    half = make_tabletop_env("tabletop-reach", TabletopLayout(**box, hand_home_fraction=0.5))
    none = make_tabletop_env("tabletop-reach", TabletopLayout(**box))
    home = []
    for seed in range(40):
        half.reset(seed=seed)
        home.append(np.allclose(half.hand_init_pos, HAND_INIT))
        start = half.hand_init_pos
        assert home[-1] or (np.all(start >= box["hand_low"]) and np.all(start <= box["hand_high"]))
    assert 10 <= sum(home) <= 30
    for seed in range(10):
        none.reset(seed=seed)
        assert not np.allclose(none.hand_init_pos, HAND_INIT)
    # at 0 a collection's plan does not name the field: collections made before it resume unchanged
    from lerobot_flap.collect import CollectConfig

    def plan_layout(**share):
        cfg = CollectConfig(root="unused", tasks=["tabletop-reach"], layout=TabletopLayout(**box, **share))
        return cfg.plan_fields()["layout"]

    assert "hand_home_fraction" not in plan_layout()
    assert plan_layout(hand_home_fraction=0.5)["hand_home_fraction"] == 0.5
    with pytest.raises(UsageError, match="hand_home_fraction"):
        TabletopLayout(**box, hand_home_fraction=1.5).check()
