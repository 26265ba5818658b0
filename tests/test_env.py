"""The flap_metaworld env through LeRobot's make_env: keys, goal images, determinism, vectorization."""

import numpy as np
import pytest
import torch
from lerobot.envs.factory import make_env
from lerobot.envs.utils import preprocess_observation

from lerobot_flap.envs.configs import FLAPMetaWorldEnvConfig
from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.envs.tabletop import DRAWER_TRAVEL
from lerobot_flap.errors import UsageError


def _vec(n, use_async=False, **kw):
    cfg = FLAPMetaWorldEnvConfig(task="drawer-open-v3", camera="corner3", episode_length=20, **kw)
    envs = make_env(cfg, n_envs=n, use_async_envs=use_async)
    return envs["drawer-open-v3"][0]


def test_observation_keys_and_shapes_through_lerobot():
    vec = _vec(1)
    try:
        obs, _ = vec.reset(seed=[3])
        batch = preprocess_observation(obs)
        assert batch["observation.images.image"].shape == (1, 3, 48, 48)
        assert batch["observation.images.goal"].shape == (1, 3, 48, 48)
        assert batch["observation.state"].shape == (1, 4)
        obs, reward, terminated, truncated, info = vec.step(np.zeros((1, 4), np.float32))
        assert "is_success" in info
    finally:
        vec.close()


@pytest.mark.parametrize("setting, terminate", [(None, True), (True, True), (False, False)])
def test_terminate_on_success_false_runs_on_to_the_goal_images_state(setting, terminate):
    # unset (the default) ends at success, lerobot-eval's reading; lerobot-flap-finetune sets it false
    assert FLAPMetaWorldEnvConfig().terminate_on_success is None
    cfg = FLAPMetaWorldEnvConfig(
        task="reach-v3", camera="corner", episode_length=400, terminate_on_success=setting
    )
    env = cfg.make_env()
    try:
        obs, _ = env.reset(seed=3)
        goal = obs["pixels"]["goal"]
        for _ in range(400):
            obs, _, terminated, truncated, info = env.step(env.expert_action())
            if info["is_success"]:
                break
        assert info["is_success"] and not truncated
        assert terminated == terminate and ("final_info" in info) == terminate
        if not terminate:  # the episode goes on, and the expert's next steps reach the goal image's state
            for _ in range(cfg.goal_settle_steps):
                obs, _, terminated, _, info = env.step(env.expert_action())
                assert info["is_success"] and not terminated
            np.testing.assert_array_equal(obs["pixels"]["image"], goal)
    finally:
        env.close()


def _tcp_to_target(env: GoalMetaWorldEnv) -> float:
    sim = env._env
    target = sim.reach_target if env.task.startswith("tabletop") else sim._target_pos
    return float(np.linalg.norm(sim.tcp_center - target))


@pytest.mark.parametrize(
    "task, camera, seed, settle",
    [("drawer-open-v3", "corner3", 11, 20), ("flap-task-b", "corner2", 4, 20), ("reach-v3", "corner", 3, 0)],
)
def test_goal_image_is_the_experts_state_settle_steps_after_success_from_the_same_start(
    task, camera, seed, settle
):
    env = GoalMetaWorldEnv(task, camera, episode_length=400, goal_settle_steps=settle)
    try:
        obs, info = env.reset(seed=seed)
        first, goal = obs["pixels"]["image"], obs["pixels"]["goal"]
        assert np.abs(first.astype(int) - goal.astype(int)).mean() > 0.2  # the scene changed
        for _ in range(400):  # the expert from the same initial state reaches the goal state again
            obs, _, terminated, _, info = env.step(env.expert_action())
            if terminated:
                break
        for _ in range(settle):
            obs, _, _, _, info = env.step(env.expert_action())
        assert info["is_success"]
        np.testing.assert_array_equal(obs["pixels"]["image"], goal)
    finally:
        env.close()


@pytest.mark.parametrize("task", ["reach-v3", "tabletop-reach"])
def test_reach_goal_is_inside_the_success_radius_not_on_its_edge(task):
    """Success is the TCP within 5 cm of the target. MetaWorld's reach expert moved the hand (4.5 cm above the
    TCP) to the target and settled 4.6 cm away, and the first success state is 4.8 cm away: a goal image a
    policy must match to a few mm. The expert now aims the TCP, and the goal is 20 steps past success."""
    env = GoalMetaWorldEnv(task, "corner", episode_length=400)
    try:
        env.reset(seed=3)
        terminated = False
        while not terminated:
            _, _, terminated, _, _ = env.step(env.expert_action())
        at_first_success = _tcp_to_target(env)
        for _ in range(env.goal_settle_steps):
            env.step(env.expert_action())
        assert at_first_success > 0.04 and _tcp_to_target(env) < 0.025
        for _ in range(100):
            env.step(env.expert_action())
        assert _tcp_to_target(env) < 0.01
    finally:
        env.close()


def test_tabletop_drawer_goal_stays_within_the_joint_range():
    """MetaWorld's drawer policy pulls on past success, and MuJoCo's soft joint limit let the drawer 4 cm past
    its 16 cm range while pulled (a state that springs back once let go): that was the goal image, and the
    policy failed to reach it (0%). The expert now eases the pull and lets go once the drawer is as far as it
    goes, and it rests inside its range and inside success."""
    env = GoalMetaWorldEnv("tabletop-drawer-open", "corner", episode_length=400)
    try:
        env.reset(seed=3)
        terminated = False
        while not terminated:
            _, _, terminated, _, _ = env.step(env.expert_action())
        for _ in range(env.goal_settle_steps + 30):
            *_, info = env.step(env.expert_action())
        assert info["is_success"] and -DRAWER_TRAVEL - 0.01 < env._env.drawer_q < -DRAWER_TRAVEL + 0.02
    finally:
        env.close()


def test_push_expert_comes_down_while_closing_in_on_the_puck():
    """MetaWorld's push expert holds the hand 20 cm above the puck until within 2 cm of it, then drops: a
    switch on a distance of a pixel at 48 px. GradualPush descends on the way in, and still pushes the puck
    to the goal."""
    env = GoalMetaWorldEnv("push-v3", "corner", episode_length=100)
    try:
        env.reset(seed=0, options={"render_goal": False})  # the puck starts 7 cm from the hand
        heights_near, terminated, truncated = [], False, False
        while not (terminated or truncated):
            obs = env._raw_obs
            if 0.02 < np.linalg.norm(obs[:2] - obs[4:6]) < 0.03:
                heights_near.append(obs[2] - obs[6])
            _, _, terminated, truncated, _ = env.step(env.expert_action())
        assert terminated and heights_near and max(heights_near) < 0.14  # MetaWorld's: 0.19
    finally:
        env.close()


@pytest.mark.parametrize("task, camera", [("push-v3", "corner"), ("flap-task-a", "corner3")])
def test_seeded_episodes_repeat_exactly(task, camera):
    a, b = GoalMetaWorldEnv(task, camera), GoalMetaWorldEnv(task, camera)
    try:
        oa, _ = a.reset(seed=5)
        ob, _ = b.reset(seed=5)
        np.testing.assert_array_equal(oa["pixels"]["goal"], ob["pixels"]["goal"])
        actions = np.random.default_rng(0).uniform(-1, 1, (10, 4)).astype(np.float32)
        for act in actions:
            oa, *_ = a.step(act)
            ob, *_ = b.step(act)
        np.testing.assert_array_equal(oa["pixels"]["image"], ob["pixels"]["image"])
        oc, _ = a.reset(seed=6)  # another seed, another object placement (and so another goal image)
        assert not np.array_equal(oc["pixels"]["goal"], ob["pixels"]["goal"])
    finally:
        a.close()
        b.close()


def test_a_viewpoint_variant_moves_the_camera_for_the_goal_too_and_minus_one_restores_it():
    """``viewpoint=k`` shows the same episode (same states) from a moved camera, its goal image included;
    ``viewpoint=-1`` is MetaWorld's camera again, bit for bit."""
    env = GoalMetaWorldEnv("reach-v3", "corner3")
    try:
        home, _ = env.reset(seed=5)
        moved, _ = env.reset(seed=5, options={"viewpoint": 0})
        other, _ = env.reset(seed=5, options={"viewpoint": 1})
        np.testing.assert_array_equal(moved["agent_pos"], home["agent_pos"])
        for key in ("image", "goal"):
            images = [obs["pixels"][key].astype(int) for obs in (home, moved, other)]
            assert np.abs(images[0] - images[1]).mean() > 5 and np.abs(images[1] - images[2]).mean() > 5
        again, _ = env.reset(seed=5, options={"viewpoint": -1})
        np.testing.assert_array_equal(again["pixels"]["image"], home["pixels"]["image"])
        np.testing.assert_array_equal(again["pixels"]["goal"], home["pixels"]["goal"])
    finally:
        env.close()
    with pytest.raises(UsageError, match="env.viewpoint"):
        FLAPMetaWorldEnvConfig(viewpoint=-2)


def test_render_returns_the_observation_frame_without_drawing_it_again(monkeypatch):
    """lerobot-eval calls render() after every step for its videos: that must be the frame the observation
    holds, drawn once (a draw is most of a step's cost under software GL), and a new one after each step."""
    env = GoalMetaWorldEnv("drawer-open-v3", "corner")
    try:
        draw, draws = env._draw, []
        monkeypatch.setattr(env, "_draw", lambda: draws.append(1) or draw())
        obs, _ = env.reset(seed=5, options={"render_goal": False})
        frames = [obs["pixels"]["image"]]
        for _ in range(3):
            np.testing.assert_array_equal(env.render(), frames[-1])
            obs = env.step(np.array([0.0, 1.0, 0.0, 0.0], np.float32))[0]
            frames.append(obs["pixels"]["image"])
        np.testing.assert_array_equal(env.render(), frames[-1])
        assert len(draws) == 4  # one per observation, none for the four render() calls
        assert not np.array_equal(frames[0], frames[-1])  # the arm moved: the frames are fresh ones
    finally:
        env.close()


@pytest.mark.parametrize("task, camera", [("drawer-open-v3", "corner"), ("flap-task-a", "corner3")])
def test_meshes_are_drawn_at_the_images_detail_with_the_same_physics(task, camera):
    """The scene cameras draw MuJoCo's meshes simplified to what 48 px can show: a fifth of the triangles,
    the same picture up to the edges of a few pixels, and bit-identical states (only drawing changes)."""
    runs = {}
    for full in (True, False):
        env = GoalMetaWorldEnv(task, camera, full_meshes=full)
        try:
            obs, _ = env.reset(seed=5)
            frames, states = [obs["pixels"]["goal"]], []
            for _ in range(40):
                obs, reward, *_ = env.step(env.expert_action())
                frames.append(obs["pixels"]["image"])
                states.append(np.concatenate([env._env.data.qpos, env._env.data.qvel, [reward]]))
            runs[full] = np.stack(frames).astype(float), np.stack(states), env._env.model.mesh_facenum.sum()
        finally:
            env.close()
    (full_frames, full_states, full_faces), (frames, states, faces) = runs[True], runs[False]
    np.testing.assert_array_equal(states, full_states)
    assert faces < full_faces / 4
    diff = np.abs(frames - full_frames).max(-1)
    assert diff.mean() < 2 and (diff > 16).mean() < 0.03


def test_envs_of_different_tasks_in_one_process_render_their_own_scene():
    """The collector keeps one env per task alive: each must draw with its own GL context (gymnasium only
    switches contexts within one env, so every drawer-open frame after the first episode showed a red arm
    filling the view)."""
    first = GoalMetaWorldEnv("drawer-open-v3", "corner")
    alone = first.reset(seed=5, options={"render_goal": False})[0]["pixels"]["image"]
    second = GoalMetaWorldEnv("reach-v3", "corner")  # created later: its context is the current one
    try:
        second.reset(seed=5, options={"render_goal": False})
        again = first.reset(seed=5, options={"render_goal": False})[0]["pixels"]["image"]
        np.testing.assert_array_equal(again, alone)
    finally:
        first.close()
        second.close()


@pytest.mark.parametrize("use_async", [False, True])
def test_vectorized_through_make_env(use_async):
    vec = _vec(2, use_async=use_async)
    try:
        obs, _ = vec.reset(seed=[1, 2])
        assert obs["pixels"]["image"].shape == (2, 48, 48, 3)
        assert not np.array_equal(obs["pixels"]["goal"][0], obs["pixels"]["goal"][1])
        obs, *_ = vec.step(np.zeros((2, 4), np.float32))
        assert torch.is_tensor(preprocess_observation(obs)["observation.images.goal"])
    finally:
        vec.close()


def test_bad_task_or_camera_names_the_valid_ones():
    with pytest.raises(UsageError, match="drawer-open-v3"):
        FLAPMetaWorldEnvConfig(task="drawer-opne-v3")
    with pytest.raises(UsageError, match="corner3"):
        FLAPMetaWorldEnvConfig(camera="side")
