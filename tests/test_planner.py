"""MPPI and the subgoal planner on problems with known answers; subgoal switching inside select_action."""

import math

import pytest
import torch

from lerobot_flap.errors import UsageError
from lerobot_flap.planner import PlannerConfig, SubgoalPlanner, mppi, nearest_rows
from tests.helpers import make_small_policy


class LinearAffordance:
    """z' = z + u: a 'reachable' latent is one code step away."""

    u_dim = 1

    def rollout(self, z0, u, project=None):
        if project is None:
            return z0[:, None, None] + u.cumsum(dim=2)
        z, steps = z0[:, None], []
        for k in range(u.shape[2]):
            z = project(z + u[:, :, k])
            steps.append(z)
        return torch.stack(steps, dim=2)


class DistanceValue:
    """V = -10 |z' - z|: one unit apart is 10 steps away."""

    def __call__(self, z, z_goal):
        return -10.0 * (z_goal - z).abs().sum(-1)

    def chain(self, z0, subgoals):
        prev = torch.cat([z0[:, None, None].expand(-1, subgoals.shape[1], 1, -1), subgoals[:, :, :-1]], dim=2)
        return -10.0 * (subgoals - prev).abs().sum(-1)


distance_value = DistanceValue()


def test_cost_against_hand_computed_values():
    cfg = PlannerConfig(num_subgoals=2, v_min=-15.0, v_max=-5.0)
    planner = SubgoalPlanner(LinearAffordance(), distance_value, cfg)
    z0, zg = torch.zeros(1, 1), torch.full((1, 1), 3.0)
    u = torch.ones(1, 1, 2, 1)  # subgoals 1, 2; both transitions V = -10, inside the range
    prior = 0.1 * 2 * (0.5 + 0.5 * math.log(2 * math.pi))
    assert planner.cost(z0, zg, u).item() == pytest.approx(1.0 + prior, rel=1e-6)
    planner.cfg = PlannerConfig(num_subgoals=2, v_min=-15.0, v_max=-12.0)  # each V is 2 above V_max
    assert planner.cost(z0, zg, u).item() == pytest.approx(1.0 + prior + 2 * 2.0, rel=1e-6)
    planner.cfg = PlannerConfig(num_subgoals=2, v_min=-8.0, v_max=-5.0)  # each V is 2 below V_min
    assert planner.cost(z0, zg, u).item() == pytest.approx(1.0 + prior + 2 * 2.0, rel=1e-6)


def test_released_cost_against_hand_computed_values():
    """The released code's cost adds -V(z_K, z_g), penalizes only the first and last transitions' values and
    weighs the codes by 0.1 ||u||^2."""
    cfg = PlannerConfig(num_subgoals=3, v_min=-15.0, v_max=-12.0, cost="released")
    planner = SubgoalPlanner(LinearAffordance(), distance_value, cfg)
    z0, zg = torch.zeros(1, 1), torch.full((1, 1), 4.0)
    u = torch.ones(1, 1, 3, 1)  # subgoals 1, 2, 3: each V = -10, 2 above V_max; V(z_3, z_g) = -10
    assert planner.cost(z0, zg, u).item() == pytest.approx(1.0 + 10.0 + 2 * 2.0 + 0.1 * 3, rel=1e-6)
    planner.cfg = PlannerConfig(num_subgoals=3, v_min=-15.0, v_max=-12.0)  # Eq. 5 penalizes all three
    prior = 0.1 * 3 * (0.5 + 0.5 * math.log(2 * math.pi))
    assert planner.cost(z0, zg, u).item() == pytest.approx(1.0 + 3 * 2.0 + prior, rel=1e-6)


def test_an_unknown_cost_is_refused():
    with pytest.raises(UsageError, match="policy.planner.cost"):
        PlannerConfig(cost="l2_vf")


@pytest.mark.parametrize("predict_delta", [True, False])
def test_fast_rollout_and_value_chain_equal_the_plain_forward_passes(predict_delta):
    from lerobot_flap.configuration_flap import AffordanceConfig, IQLConfig
    from lerobot_flap.nets.affordance import AffordanceCVAE
    from lerobot_flap.nets.iql import ValueNet

    torch.manual_seed(0)
    affordance = AffordanceCVAE(
        16, AffordanceConfig(hidden_dims=[32, 32], latent_dim=4, predict_delta=predict_delta)
    )
    value = ValueNet(16, IQLConfig(hidden_dims=[32, 32]))
    z0, u = torch.randn(2, 16), torch.randn(2, 5, 3, 4)  # 2 envs, 5 samples, K = 3
    z, expected = z0[:, None].expand(-1, 5, -1), []
    for k in range(3):
        z = affordance.decode(z, u[:, :, k])[0]
        expected.append(z)
    expected = torch.stack(expected, dim=2)
    subgoals = affordance.rollout(z0, u)
    torch.testing.assert_close(subgoals, expected, rtol=1e-5, atol=1e-5)
    prev = torch.cat([z0[:, None, None].expand(-1, 5, 1, -1), subgoals[:, :, :-1]], dim=2)
    torch.testing.assert_close(value.chain(z0, subgoals), value(prev, subgoals), rtol=1e-5, atol=1e-5)


def test_mppi_finds_the_minimum_of_a_quadratic():
    target = torch.tensor([0.5, -1.0, 2.0])
    gen = torch.Generator().manual_seed(0)
    init = torch.randn(1, 512, 3, 1, generator=gen)
    best, cost = mppi(
        lambda u: (u[..., 0] - target).pow(2).sum(-1), init, [1.0, 0.5, 0.2, 0.1, 0.1], 0.1, gen
    )
    assert torch.allclose(best[0, :, 0], target, atol=0.1)
    assert cost.item() < 0.02


def test_planner_recovers_the_known_optimal_plan():
    cfg = PlannerConfig(num_subgoals=4, v_min=-12.0, v_max=-8.0, temperature=1.0)
    planner = SubgoalPlanner(LinearAffordance(), distance_value, cfg)
    z0, zg = torch.zeros(2, 1), torch.tensor([[4.0], [-4.0]])  # two envs, two goals
    subgoals = planner.plan(z0, zg, torch.Generator().manual_seed(0))
    assert subgoals.shape == (2, 4, 1)
    assert torch.allclose(subgoals[0, :, 0], torch.tensor([1.0, 2.0, 3.0, 4.0]), atol=0.2)
    assert torch.allclose(subgoals[1, :, 0], torch.tensor([-1.0, -2.0, -3.0, -4.0]), atol=0.2)
    assert torch.equal(subgoals[:, -1], zg)  # the last subgoal is the final goal


def test_released_planner_keeps_its_first_and_last_transition_in_range():
    """The released cost constrains V on the first and the last transition only (here |step| in [0.8, 1.2]),
    and reaches the goal through -V(z_K, z_g); the steps between are left to the code prior."""
    cfg = PlannerConfig(num_subgoals=4, v_min=-12.0, v_max=-8.0, cost="released")
    planner = SubgoalPlanner(LinearAffordance(), distance_value, cfg)
    z0, zg = torch.zeros(2, 1), torch.tensor([[4.0], [-4.0]])
    subgoals = planner.plan(z0, zg, torch.Generator().manual_seed(0))[..., 0]
    first, last = (subgoals[:, 0] - z0[:, 0]).abs(), (zg[:, 0] - subgoals[:, 2]).abs()
    assert ((first > 0.75) & (first < 1.25)).all() and ((last > 0.75) & (last < 1.25)).all(), subgoals


def test_nearest_rows_against_brute_force():
    z, data = torch.randn(3, 7, 5, generator=torch.Generator().manual_seed(0)), torch.randn(40, 5)
    expected = data[torch.cdist(z.reshape(-1, 5), data).argmin(1)].reshape(z.shape)
    assert torch.equal(nearest_rows(z, data), expected)


@pytest.mark.parametrize("snap", ["plan", "steps"])
def test_snapped_plans_are_made_of_data_latents(snap):
    """With the data on a 0.7 grid, the unsnapped optimum (1, 2, 3, 4) lies off it: a snapped plan's subgoals
    are grid points (the last is the goal itself), still climbing toward the goal."""
    data = torch.arange(-10, 11, dtype=torch.float32)[:, None] * 0.7
    cfg = PlannerConfig(num_subgoals=4, v_min=-12.0, v_max=-8.0, temperature=1.0, snap=snap)
    planner = SubgoalPlanner(LinearAffordance(), distance_value, cfg)
    z0, zg = torch.zeros(2, 1), torch.tensor([[4.0], [-4.0]])
    subgoals = planner.plan(z0, zg, torch.Generator().manual_seed(0), data)
    on_grid = (subgoals[:, :-1] - data[:, 0]).abs().min(-1).values
    assert torch.all(on_grid < 1e-6), subgoals
    assert torch.equal(subgoals[:, -1], zg)
    toward = torch.tensor([[1.0], [-1.0]])  # each env's direction to its goal
    steps = torch.diff(torch.cat([z0[:, None], subgoals], dim=1)[..., 0], dim=1) * toward
    assert torch.all(steps[:, :-1] > 0), subgoals  # every subgoal a step nearer its goal


def test_snapping_without_data_is_refused():
    planner = SubgoalPlanner(LinearAffordance(), distance_value, PlannerConfig(snap="plan"))
    with pytest.raises(UsageError, match="policy.planner.snap"):
        planner.plan(torch.zeros(1, 1), torch.ones(1, 1))
    with pytest.raises(UsageError, match="policy.planner.snap"):
        PlannerConfig(snap="nearest")


@pytest.fixture()
def trained_policy(toy_dataset):
    policy, pre, _ = make_small_policy(toy_dataset)
    policy.num_updates.fill_(policy.config.backbone.steps + 1)  # past the backbone stage
    policy.config.planner.num_samples = 64
    policy.eval()
    return policy


def test_plans_are_deterministic_after_reset(trained_policy):
    z0, zg = torch.randn(3, 16), torch.randn(3, 16)
    trained_policy.reset()
    a = trained_policy.plan(z0, zg)
    trained_policy.reset()
    assert torch.equal(a, trained_policy.plan(z0, zg))


def test_switching_by_reach_and_by_timeout_per_env(trained_policy):
    policy = trained_policy
    policy.config.planner.reach_metric, policy.config.planner.reach_threshold = "l2", 0.5
    policy.config.affordance.dt = 3  # h = dt
    plan = torch.arange(2 * 4 * 16, dtype=torch.float32).reshape(2, 4, 16)
    far = torch.full((2, 16), -1e3)
    policy.reset()
    policy._plan, policy._subgoal_index = plan, torch.zeros(2, dtype=torch.long)
    policy._steps_on_subgoal = torch.zeros(2, dtype=torch.long)
    z = torch.stack([plan[0, 0], far[1]])  # env 0 sits on its first subgoal, env 1 is far from its own
    target = policy._current_subgoal(z, far)
    assert policy._subgoal_index.tolist() == [1, 0]  # env 0 switched by reach, env 1 did not
    assert torch.equal(target[0], plan[0, 1]) and torch.equal(target[1], plan[1, 0])
    for _ in range(3):
        policy._current_subgoal(far, far)
    assert policy._subgoal_index.tolist() == [2, 1]  # both timed out after h = 3 steps
    for _ in range(20):
        target = policy._current_subgoal(far, far)
    assert policy._subgoal_index.tolist() == [3, 3]  # the final goal is kept
    policy.reset()
    assert policy._plan is None
    policy.config.planner.reach_metric = "l2"


def test_default_switching_is_by_timeout_only(trained_policy):
    """The released code's rule (and the default): sitting on a subgoal does not switch it early."""
    policy = trained_policy
    policy.config.planner.reach_metric = "none"
    policy.config.affordance.dt = 3
    plan = torch.arange(4 * 16, dtype=torch.float32).reshape(1, 4, 16)
    policy.reset()
    policy._plan, policy._subgoal_index = plan, torch.zeros(1, dtype=torch.long)
    policy._steps_on_subgoal = torch.zeros(1, dtype=torch.long)
    for _ in range(3):
        policy._current_subgoal(plan[:, 0], plan[:, 0])
    assert policy._subgoal_index.tolist() == [0]
    policy._current_subgoal(plan[:, 0], plan[:, 0])
    assert policy._subgoal_index.tolist() == [1]
    policy.reset()


def test_handover_pursues_the_goal_once_its_value_is_high_enough(trained_policy):
    """``--policy.planner.handover_value``: an env whose V(z_s, z_g) reaches it skips its subgoals left for
    the final goal and keeps it; the others go on with their plan."""
    policy = trained_policy
    plan, z, goal = torch.randn(2, 4, 16), torch.randn(2, 16), torch.randn(2, 16)
    v = policy.planner.value(z, goal)
    near = int(v.argmax())
    policy.config.planner.handover_value = float(v.mean())  # between the two envs' values
    policy.reset()
    policy._plan, policy._subgoal_index = plan, torch.zeros(2, dtype=torch.long)
    policy._steps_on_subgoal = torch.zeros(2, dtype=torch.long)
    target = policy._current_subgoal(z, goal)
    assert policy._subgoal_index.tolist() == [3 if i == near else 0 for i in range(2)]
    assert torch.equal(target[near], plan[near, 3]) and torch.equal(target[1 - near], plan[1 - near, 0])
    policy.config.planner.handover_value = float(v.max()) + 1.0  # the goal no longer looks within reach
    policy._current_subgoal(z, goal)
    assert policy._subgoal_index.tolist() == [3 if i == near else 0 for i in range(2)]
    policy.config.planner.handover_value = None
    with pytest.raises(UsageError, match="handover_value"):
        PlannerConfig(handover_value=1.0)


def test_snapping_on_a_checkpoint_that_keeps_no_frames_is_refused(trained_policy):
    trained_policy.config.planner.snap = "plan"  # never trained: no feature cache, no frames kept
    with pytest.raises(UsageError, match="snap=none"):
        trained_policy.plan(torch.randn(1, 16), torch.randn(1, 16))


def test_use_planner_false_conditions_on_the_goal(trained_policy):
    from lerobot_flap.configuration_flap import GOAL_IMAGE_KEY

    batch = {"observation.images.image_0": torch.rand(2, 3, 48, 48), GOAL_IMAGE_KEY: torch.rand(2, 3, 48, 48)}
    policy = trained_policy
    policy.config.use_planner = False
    z = policy.encode_mean(torch.stack([batch["observation.images.image_0"], batch[GOAL_IMAGE_KEY]]))
    assert torch.allclose(policy.select_action(batch), policy.actor(z[0], z[1]).mean)
    assert policy._plan is None
    policy.config.use_planner = True
    policy.reset()
    assert policy.select_action(batch).shape == (2, 2)
    assert policy._plan.shape == (2, 4, 16)


def test_separate_planning_value_is_trained_and_used(toy_dataset):
    from lerobot_flap.planner import PlannerConfig as PC
    from tests.helpers import train

    policy, pre, _ = make_small_policy(toy_dataset, planner=PC(separate_value=True, num_samples=32))
    assert policy.planner.value is policy.planning_value
    before = {k: v.clone() for k, v in policy.planning_value.state_dict().items()}
    infos = train(policy, pre, toy_dataset, steps=40, batch_size=16, lr=1e-3)
    assert "planning_value/v_negative" in infos[-1]
    assert any(not torch.equal(v, policy.planning_value.state_dict()[k]) for k, v in before.items())
    assert infos[-1]["planning_value/v_negative"] < infos[21]["planning_value/v_negative"]  # pushed down


def test_on_a_trained_model_each_subgoal_is_closer_to_the_goal(tmp_path):
    """The planner spends its steps on subgoals on the way: trained on toy episodes where the dot moves toward
    a target, plans from each episode's first frame to its frame 3 dt later have subgoals whose latent
    distance
    to the goal shrinks from one to the next (mean over the 16 episodes; the last subgoal is the goal)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_flap.configuration_flap import AffordanceConfig, IQLConfig
    from lerobot_flap.data.toy import make_toy_dataset
    from tests.helpers import train

    dt = 5
    make_toy_dataset(tmp_path / "line", repo_id="local/line", episode_lengths=(30,) * 16)
    dataset = LeRobotDataset("local/line", root=tmp_path / "line")
    policy, pre, _ = make_small_policy(
        dataset,
        iql=IQLConfig(hidden_dims=[64, 64], discount=0.9),
        affordance=AffordanceConfig(hidden_dims=[64, 64], dt=dt),
        planner=PlannerConfig(num_samples=256, num_subgoals=3, v_min=-2.0 * dt, v_max=-0.5 * dt),
    )
    policy.config.backbone.steps = 150
    train(policy, pre, dataset, steps=750, batch_size=32, lr=1e-3)
    policy.eval()
    with torch.no_grad():
        z = policy.encoder(policy.backbone.features_from_codes(policy.feature_cache().codes))[0]
    distances = []
    for start in dataset.meta.episodes["dataset_from_index"]:
        z0, goal = z[start : start + 1], z[start + 3 * dt : start + 3 * dt + 1]
        policy.reset()
        subgoals = policy.plan(z0, goal)[0]
        distances.append(torch.cat([(z0 - goal).norm(dim=-1), (subgoals - goal).norm(dim=-1)]))
    mean = torch.stack(distances).mean(0)  # start, subgoal 1, 2, 3 (= the goal)
    assert (mean[1:] < mean[:-1]).all(), mean

    # the run kept all 480 frames (< planner.data_frames) for planner.snap; a snapped plan is made of them
    assert int(policy.num_planner_frames) == len(z)

    def data_distance(latents):  # to the nearest frame, computed exactly (not through a matmul)
        return torch.cdist(latents, z, compute_mode="donot_use_mm_for_euclid_dist").min(1).values.max()

    assert data_distance(policy.planner_latents()) < 1e-4  # each one a dataset frame
    policy.config.planner.snap = "steps"
    policy.reset()
    assert data_distance(policy.plan(z[:1], z[3 * dt : 3 * dt + 1])[0, :-1]) < 1e-4
