"""A two-stage tabletop task with an oracle subgoal, planner off: the policy's goal is the first stage's own goal
image (that behaviour's expert run from the same initial state, as lerobot-eval renders goals) until the stage
is done with the hand lifted (or SWITCH steps), then the task's goal image. Splits a task's failure between the
planner (its subgoals) and the policy (each stage from where the last one left it). Episodes of 400 steps,
seeds 900000000... (lerobot-eval's). Usage (repository root):
    .venv/bin/python results/tabletop_blue/oracle.py CKPT flap-task-a EPISODES SWITCH
"""
import sys
import numpy as np, torch
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import make_pre_post_processors
from lerobot_flap.envs.metaworld_goal import GoalMetaWorldEnv
from lerobot_flap.envs.tabletop import TASK_STAGES
from lerobot_flap.inspection.episodes import load_flap

ckpt, task, episodes, switch = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
policy, pre = load_flap(ckpt)
policy.config.use_planner = False
_, post = make_pre_post_processors(policy.config, pretrained_path=ckpt)
first = TASK_STAGES[task][0]
env, sub = GoalMetaWorldEnv(task, "corner", episode_length=400), GoalMetaWorldEnv(f"tabletop-{first}", "corner")
wins = 0
for seed in range(900000000, 900000000 + episodes):
    obs, _ = env.reset(seed=seed)
    sobs, _ = sub.reset(seed=env.episode_seed)
    same = np.abs(obs["pixels"]["image"].astype(int) - sobs["pixels"]["image"]).max()
    subgoal, goal = sobs["pixels"]["goal"], obs["pixels"]["goal"]
    policy.reset(); e = env._env; stage1_at = None
    for t in range(400):
        use_sub = stage1_at is None and t < switch
        if use_sub and e.done(first) and e.tcp_center[2] > 0.17:
            stage1_at = t; use_sub = False
        pixels = {"image": obs["pixels"]["image"][None], "goal": (subgoal if use_sub else goal)[None]}
        batch = preprocess_observation({"pixels": pixels, "agent_pos": obs["agent_pos"][None]})
        batch["task"] = [task]
        with torch.no_grad():
            action = post(policy.select_action(pre(batch)))[0].numpy()
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    d = np.linalg.norm(e.puck_pos[:2] - e.region_pos[:2])
    wins += terminated
    print(f"seed {seed} start-diff {same} stage1 done at {stage1_at} end t {t} drawer {e.drawer_q:.3f} puck-region {d:.3f} success {terminated}", flush=True)
print(f"{task} oracle subgoal: {wins}/{episodes}")
