"""MetaWorld v3's own tasks (``drawer-open-v3``, ...) and their scripted experts, as a ``Suite``."""

from .suites import Suite


def metaworld_tasks() -> list[str]:
    from lerobot.envs.metaworld import TASK_POLICY_MAPPING

    return sorted(TASK_POLICY_MAPPING)


def make_metaworld_env(task: str, camera: str, image_size: int, layout=None):
    """MT1's env for ``task`` with a new object placement per seeded reset, and the task's scripted policy."""
    import metaworld
    from lerobot.envs.metaworld import TASK_POLICY_MAPPING

    mt1 = metaworld.MT1(task, seed=0)
    env = mt1.train_classes[task](
        render_mode="rgb_array", camera_name=camera, width=image_size, height=image_size
    )
    env.set_task(mt1.train_tasks[0])
    env._freeze_rand_vec = False  # a new object placement per reset ...
    env.seeded_rand_vec = True  # ... drawn from the seed given to reset
    env.max_path_length = 10**9  # the goal env ends episodes (MetaWorld would stop at 500)
    return env, TASK_POLICY_MAPPING[task]()


SUITE = Suite(name="MetaWorld v3", tasks=metaworld_tasks, make=make_metaworld_env)
