"""MetaWorld v3's own tasks (``drawer-open-v3``, ...) and their scripted experts, as a ``Suite``."""

import functools

import numpy as np

from .suites import Suite

# MetaWorld's reach experts move the hand to the target, but success is the TCP (between the fingertips,
# 4.5 cm below the hand) within 5 cm of it: they settle 4.6 cm away, 4 mm inside the success radius, so
# demonstrations of them teach a pose that an imitation a few mm off fails. These tasks get ``TCPReach``.
TCP_REACH_TASKS = ("reach-v3", "reach-wall-v3")


def tcp_aim(env, target: np.ndarray) -> np.ndarray:
    """Where to send the hand so that the TCP ends at ``target``."""
    return target + (env.get_endeff_pos() - env.tcp_center)


class TCPReach:
    """MetaWorld's reach policy (move the hand at gain 5, gripper open) with the TCP brought to the target."""

    def __init__(self, env):
        from metaworld.policies.policy import move

        self.env, self._move = env, move

    def get_action(self, obs: np.ndarray) -> np.ndarray:
        delta = self._move(obs[:3], to_xyz=tcp_aim(self.env, obs[-3:]), p=5.0)
        return np.array([*delta, 0.0], np.float32)


class GradualPush:
    """MetaWorld's push policy with an approach height that falls with the distance to the puck.

    MetaWorld's holds the hand 20 cm above the puck until it is within 2 cm of it in xy, then drops: a 17 cm
    switch on a 2 cm distance, a pixel at 48 px. Here the height falls 2 cm per cm of xy distance to
    MetaWorld's 3 cm at 2 cm; within 2 cm the two are the same policy (same grip, same push to the goal).
    Its demonstrations succeed more often (89 vs 85 of 100), but a policy trained on them is no better at
    push-v3: it comes down beside the puck, 4 cm off (results/gradual_push).
    """

    def __init__(self):
        from metaworld.policies import SawyerPushV3Policy
        from metaworld.policies.policy import move

        self._mw, self._move = SawyerPushV3Policy(), move

    def get_action(self, obs: np.ndarray) -> np.ndarray:
        o = self._mw._parse_obs(obs)
        hand, puck = o["hand_pos"], o["puck_pos"] + np.array([-0.005, 0.0, 0.0])
        xy = np.linalg.norm(hand[:2] - puck[:2])
        if xy > 0.02 or abs(hand[2] - puck[2]) > 0.04:
            to = puck + np.array([0.0, 0.0, min(0.03 + 2.0 * max(xy - 0.02, 0.0), 0.2)])
        else:
            to = o["goal_pos"]
        return np.array([*self._move(hand, to_xyz=to, p=10.0), self._mw._grab_effort(o)], np.float32)


def metaworld_tasks() -> list[str]:
    from lerobot.envs.metaworld import TASK_POLICY_MAPPING

    return sorted(TASK_POLICY_MAPPING)


@functools.cache
def _mt1(task: str):
    """MT1's env class and first task for ``task``: building MT1 samples its 50 tasks (1.3 s here), so the
    envs of one process (a vector of them, the collector's per camera) share one."""
    import metaworld

    mt1 = metaworld.MT1(task, seed=0)
    return mt1.train_classes[task], mt1.train_tasks[0]


def make_metaworld_env(task: str, camera: str, image_size: int, layout=None):
    """MT1's env for ``task`` with a new object placement per seeded reset, and the task's scripted policy."""
    from lerobot.envs.metaworld import TASK_POLICY_MAPPING

    env_class, first_task = _mt1(task)
    env = env_class(render_mode="rgb_array", camera_name=camera, width=image_size, height=image_size)
    env.set_task(first_task)  # set_task unpickles the task's data: the envs share nothing mutable
    env._freeze_rand_vec = False  # a new object placement per reset ...
    env.seeded_rand_vec = True  # ... drawn from the seed given to reset
    env.max_path_length = 10**9  # the goal env ends episodes (MetaWorld would stop at 500)
    if task in TCP_REACH_TASKS:
        return env, TCPReach(env)
    return env, (GradualPush() if task == "push-v3" else TASK_POLICY_MAPPING[task]())


SUITE = Suite(name="MetaWorld v3", tasks=metaworld_tasks, make=make_metaworld_env)
