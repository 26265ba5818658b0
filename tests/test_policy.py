"""LeRobot-style contract tests of FLAPPolicy, its stop-gradients, and learning on a learnable dataset."""

import copy
import os

import pytest
import torch
from lerobot.policies.factory import get_policy_class, make_pre_post_processors

from lerobot_flap.configuration_flap import (
    GOAL_IMAGE_KEY,
    AffordanceConfig,
    BackboneConfig,
    EncoderConfig,
    FLAPConfig,
    IQLConfig,
)
from lerobot_flap.data.feature_cache import CACHE_DIR_ENV
from lerobot_flap.errors import UsageError
from lerobot_flap.latent_update import latent_stage_terms
from tests.helpers import make_small_policy, small_config, train


def _obs(size=64, goal_size=None, key="observation.images.image_0"):
    return {
        key: torch.rand(3, size, size),
        GOAL_IMAGE_KEY: torch.rand(3, goal_size or size, goal_size or size),
        "observation.state": torch.zeros(2),
    }


def test_defaults_follow_the_paper():
    cfg = FLAPConfig()
    assert cfg.image_size == 48 and cfg.encoder.latent_dim == 128 and cfg.encoder.vib_alpha == 0.01
    assert cfg.affordance.latent_dim == 8 and cfg.affordance.beta == 0.1 and cfg.affordance.dt == 30
    assert cfg.optimizer_lr == 3e-4 and cfg.backbone.num_embeddings == 512
    assert cfg.relabel.next_state_fraction == 0.1
    assert cfg.get_scheduler_preset() is None  # a constant learning rate


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(image_size=50), "image_size"),
        (dict(n_action_steps=2), "n_action_steps"),
        (dict(optimizer_lr_schedule="linear"), "optimizer_lr_schedule"),
    ],
)
def test_invalid_config_names_the_field(kwargs, field):
    with pytest.raises(UsageError, match=f"--policy.{field}="):
        FLAPConfig(**kwargs)


def test_cosine_lr_schedule_anneals_both_groups_to_zero(toy_dataset):
    policy, _, _ = make_small_policy(toy_dataset, optimizer_lr_schedule="cosine")
    optimizer = policy.config.get_optimizer_preset().build(policy.get_optim_params())
    first_lrs = [group["lr"] for group in optimizer.param_groups]
    scheduler = policy.config.get_scheduler_preset().build(optimizer, num_training_steps=10)
    lrs = []
    for _ in range(10):
        optimizer.step()
        scheduler.step()
        lrs.append([group["lr"] for group in optimizer.param_groups])
    assert len(first_lrs) == 2
    assert lrs[4] == pytest.approx([0.5 * lr for lr in first_lrs])
    assert lrs[-1] == pytest.approx([0.0, 0.0])


def test_image_key_defaults_to_first_camera(toy_dataset):
    policy, _, _ = make_small_policy(toy_dataset)
    assert policy.config.image_key == "observation.images.image_0"


def test_select_action_shape_and_batch_not_mutated(toy_dataset):
    policy, pre, post = make_small_policy(toy_dataset, use_planner=False)
    policy.eval()
    batch = pre(_obs())
    before = {k: v.clone() for k, v in batch.items() if isinstance(v, torch.Tensor)}
    action = policy.select_action(batch)
    assert action.shape == (1, 2)
    assert post(action).shape == (1, 2)
    for k, v in before.items():
        assert torch.equal(batch[k], v)
    assert policy.predict_action_chunk(batch).shape == (1, 1, 2)


def test_select_action_without_goal_names_the_key(toy_dataset):
    policy, pre, _ = make_small_policy(toy_dataset, use_planner=False)
    obs = _obs()
    del obs[GOAL_IMAGE_KEY]
    with pytest.raises(KeyError, match="observation.images.goal"):
        policy.select_action(pre(obs))


def test_select_action_rejects_a_goal_of_another_shape(toy_dataset):
    policy, _, _ = make_small_policy(toy_dataset, use_planner=False)
    batch = {"observation.images.image_0": torch.rand(1, 3, 48, 48), GOAL_IMAGE_KEY: torch.rand(1, 3, 40, 40)}
    with pytest.raises(ValueError, match="shape"):
        policy.select_action(batch)


def test_save_load_round_trip(toy_dataset, tmp_path):
    policy, pre, post = make_small_policy(toy_dataset, image_key="observation.images.image_1")
    train(policy, pre, toy_dataset, steps=22, batch_size=8)  # through both stages
    policy.save_pretrained(tmp_path)
    pre.save_pretrained(tmp_path)
    post.save_pretrained(tmp_path)
    loaded = get_policy_class("flap").from_pretrained(tmp_path)
    assert loaded.config.image_key == "observation.images.image_1"
    assert loaded.config.backbone.hidden_channels == 16
    assert int(loaded.num_updates) == 22
    for (name, a), (_, b) in zip(policy.state_dict().items(), loaded.state_dict().items(), strict=True):
        assert torch.equal(a, b), name
    assert int(loaded.num_planner_frames) == policy.feature_cache().num_frames  # planner.snap's frames
    other = copy.deepcopy(loaded.config)
    other.planner.data_frames = 8  # a checkpoint keeps the frames it was trained with, whatever is asked
    resized = get_policy_class("flap").from_pretrained(tmp_path, config=other)
    assert torch.equal(resized.planner_frames, policy.planner_frames)
    pre2, post2 = make_pre_post_processors(loaded.config, pretrained_path=str(tmp_path))
    obs = _obs(key="observation.images.image_1")
    policy.eval()
    assert torch.allclose(post(policy.select_action(pre(obs))), post2(loaded.select_action(pre2(obs))))


def test_vib_warmup_ramps_the_kl_weight_from_zero_over_the_latent_stage(toy_dataset):
    """``--policy.encoder.vib_warmup_steps``: the KL's weight grows linearly with the latent-stage steps
    lerobot-train has taken, then stays at ``vib_alpha``; without it, the full weight from the first step."""
    for warmup, expected in [(4, [0.0, 0.025, 0.05, 0.075, 0.1, 0.1]), (0, [0.1] * 6)]:
        policy, pre, _ = make_small_policy(
            toy_dataset,
            backbone=BackboneConfig(hidden_channels=16, residual_channels=16, num_residual_layers=1, steps=0),
            encoder=EncoderConfig(latent_dim=16, hidden_dims=[64], vib_alpha=0.1, vib_warmup_steps=warmup),
        )
        infos = train(policy, pre, toy_dataset, steps=6)
        assert [info["encoder/vib_alpha"] for info in infos] == pytest.approx(expected)
    with pytest.raises(UsageError, match="--policy.encoder.vib_warmup_steps=-1"):
        EncoderConfig(vib_warmup_steps=-1)


@pytest.mark.parametrize("init", [-3.0, 0.0])
def test_the_encoders_sigma_starts_at_init_log_std(toy_dataset, init):
    """``--policy.encoder.init_log_std``: sigma_z before any training is exp(init_log_std) on every input (the
    default keeps a sample's noise below a fresh mu's spread; 0 is PyTorch's default, sigma ~1); a value
    outside the clamp is refused."""
    encoder = EncoderConfig(latent_dim=16, hidden_dims=[64, 64], init_log_std=init)
    policy, _, _ = make_small_policy(toy_dataset, encoder=encoder)
    _, log_std = policy.encoder(torch.randn(256, policy.encoder.input_mean.shape[0]))
    assert log_std.mean().item() == pytest.approx(init, abs=0.2)
    assert log_std.std().item() < 0.3
    assert EncoderConfig().init_log_std == -3.0
    with pytest.raises(UsageError, match="--policy.encoder.init_log_std=3.0"):
        EncoderConfig(init_log_std=3.0)


def test_feature_distance_threshold_is_set_from_the_data_and_kept_in_the_checkpoint(toy_dataset, tmp_path):
    """``--policy.iql.reward_rule=feature_distance`` without a threshold: the latent stage sets it to the
    median distance between consecutive frames' VQ-VAE features (where they differ), the reward fires for
    some relabeled goals and not all, and the saved checkpoint keeps the value; a threshold given by the
    user is kept as given."""
    torch.manual_seed(0)
    policy, pre, _ = make_small_policy(  # 20 backbone steps (small_config): frames get distinct codes
        toy_dataset, iql=IQLConfig(hidden_dims=[64, 64], reward_rule="feature_distance")
    )
    assert policy.config.iql.feature_distance_threshold is None
    infos = train(policy, pre, toy_dataset, steps=23)[20:]
    cache = policy.feature_cache()
    frames = torch.tensor([i for i in range(cache.num_frames) if i + 1 < cache.episode_end[i]])
    feats = policy.backbone.features_from_codes(cache.codes[torch.stack([frames, frames + 1])])
    step = (feats[0] - feats[1]).norm(dim=-1)
    median = step[step > 0].median().item()
    assert policy.config.iql.feature_distance_threshold == pytest.approx(median, rel=1e-4)
    reached = [info["reward/reached"] for info in infos]
    assert max(reached) < 1.0 and sum(reached) > 0.0
    policy.save_pretrained(tmp_path / "ckpt")
    loaded = get_policy_class("flap").from_pretrained(tmp_path / "ckpt")
    assert loaded.config.iql.feature_distance_threshold == policy.config.iql.feature_distance_threshold

    given, pre, _ = make_small_policy(
        toy_dataset,
        backbone=BackboneConfig(hidden_channels=16, residual_channels=16, num_residual_layers=1, steps=0),
        iql=IQLConfig(hidden_dims=[64, 64], reward_rule="feature_distance", feature_distance_threshold=3.0),
    )
    train(given, pre, toy_dataset, steps=1)
    assert given.config.iql.feature_distance_threshold == 3.0
    with pytest.raises(UsageError, match="--policy.iql.feature_distance_threshold=0"):
        IQLConfig(feature_distance_threshold=0)


def test_stop_gradients(toy_dataset):
    """The backbone gets no gradient in the latent stage; the affordance CVAE gives the encoder none."""
    policy, pre, _ = make_small_policy(
        toy_dataset,
        backbone=small_config().backbone.__class__(
            hidden_channels=16, residual_channels=16, num_residual_layers=1, steps=0
        ),
    )
    batch = pre(next(iter(torch.utils.data.DataLoader(toy_dataset, batch_size=16, shuffle=True))))
    terms, _ = latent_stage_terms(policy, policy._latent_batch(batch))
    encoder_params = list(policy.encoder.parameters())
    grads = torch.autograd.grad(terms["affordance"], encoder_params, allow_unused=True, retain_graph=True)
    assert all(g is None for g in grads)
    total = sum(terms.values())
    total.backward()
    assert all(p.grad is None for p in policy.backbone.parameters())
    assert all(p.grad is None for p in policy.critic_target.parameters())
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in encoder_params)  # RL trains the encoder


def test_target_network_follows_by_polyak(toy_dataset):
    policy, pre, _ = make_small_policy(toy_dataset)
    policy.num_updates.fill_(policy.config.backbone.steps)
    before = copy.deepcopy(policy.critic_target.state_dict())
    with torch.no_grad():
        for p in policy.critic.parameters():
            p.add_(1.0)
    policy.update()
    rate = policy.config.iql.target_update_rate
    for name, p in policy.critic_target.state_dict().items():
        expected = (1 - rate) * before[name] + rate * policy.critic.state_dict()[name]
        assert torch.allclose(p, expected), name


def test_actor_ema_averages_pi_acts_in_its_place_and_is_saved(toy_dataset, tmp_path):
    """``--policy.iql.actor_ema=d``: after each latent-stage update pi's moving average moves (1 - d) of the
    way to pi, outside the optimizer; it is what acts, and the checkpoint keeps it. ``actor_ema=0`` on such a
    checkpoint lets pi act; turned on for a checkpoint without an average, the average starts at its pi."""
    decay = 0.9
    policy, pre, _ = make_small_policy(
        toy_dataset, use_planner=False, iql=IQLConfig(hidden_dims=[64, 64], actor_ema=decay)
    )
    optimized = {id(p) for group in policy.get_optim_params() for p in group["params"]}
    assert not any(id(p) in optimized for p in policy.actor_ema.parameters())
    train(policy, pre, toy_dataset, steps=22, batch_size=8)  # both stages: pi trained, its average lags
    policy.eval()
    obs = pre(_obs())
    ema_action = policy.select_action(obs)
    assert not torch.allclose(ema_action, _acting_with(policy, policy.actor, obs))
    assert torch.allclose(ema_action, _acting_with(policy, policy.actor_ema, obs))

    before = copy.deepcopy(policy.actor_ema.state_dict())
    policy.update()
    for name, p in policy.actor_ema.state_dict().items():
        assert torch.allclose(p, decay * before[name] + (1 - decay) * policy.actor.state_dict()[name]), name

    policy.save_pretrained(tmp_path)
    loaded = get_policy_class("flap").from_pretrained(tmp_path)
    for name, p in policy.actor_ema.state_dict().items():
        assert torch.equal(p, loaded.actor_ema.state_dict()[name]), name
    loaded.config.iql.actor_ema = 0.0  # --policy.iql.actor_ema=0 on it: pi itself acts
    raw = get_policy_class("flap").from_pretrained(tmp_path, config=loaded.config)
    assert raw.actor_ema is None
    assert torch.allclose(raw.select_action(obs), _acting_with(policy, policy.actor, obs))
    policy.actor_ema = None  # trained without it, evaluated with it: the average starts at pi
    policy.save_pretrained(tmp_path / "no_ema")
    raw.config.iql.actor_ema = decay
    started = get_policy_class("flap").from_pretrained(tmp_path / "no_ema", config=raw.config)
    for name, p in started.actor_ema.state_dict().items():
        assert torch.equal(p, policy.actor.state_dict()[name]), name
    with pytest.raises(UsageError, match="--policy.iql.actor_ema="):
        IQLConfig(actor_ema=1.0)


def _acting_with(policy, actor, obs):
    """The action ``policy`` takes with ``actor`` (a copy of pi's or its average's weights) as its pi."""
    other = copy.deepcopy(policy)
    other.actor.load_state_dict(actor.state_dict())
    other.actor_ema = None
    return other.select_action(obs)


def test_a_run_can_reuse_another_checkpoints_backbone(toy_dataset, tmp_path):
    """``--policy.backbone.init_from=CKPT --policy.backbone.steps=0``: the latent stage starts at once, on the
    checkpoint's VQ-VAE (latent-stage variants share one backbone); a misfit is refused by name."""
    trained, pre, _ = make_small_policy(toy_dataset)
    train(trained, pre, toy_dataset, steps=21, batch_size=8)  # 20 backbone steps, then one latent step
    trained.save_pretrained(tmp_path / "ckpt")
    backbone = copy.deepcopy(small_config().backbone)
    backbone.steps, backbone.init_from = 0, str(tmp_path / "ckpt")
    policy, pre, _ = make_small_policy(toy_dataset, backbone=backbone)
    for (name, a), (_, b) in zip(
        trained.backbone.state_dict().items(), policy.backbone.state_dict().items(), strict=True
    ):
        assert torch.equal(a, b), name
    assert not policy.in_backbone_stage
    info = train(policy, pre, toy_dataset, steps=2, batch_size=8)
    assert all(i["flap/stage"] == 1.0 for i in info)  # no backbone step: the latent stage from step 0
    assert torch.equal(policy.backbone.codebook.weight, trained.backbone.codebook.weight)  # frozen

    wider = copy.deepcopy(backbone)
    wider.hidden_channels = 32
    with pytest.raises(UsageError, match=r"--policy.backbone.init_from=.*does not fit this one"):
        make_small_policy(toy_dataset, backbone=wider)
    with pytest.raises(UsageError, match=r"--policy.backbone.init_from=.*pass --policy.backbone.steps=0"):
        type(backbone)(init_from=str(tmp_path / "ckpt"), steps=100)


def test_cache_is_rebuilt_when_the_backbone_changes(toy_dataset):
    policy, pre, _ = make_small_policy(toy_dataset)
    policy.num_updates.fill_(policy.config.backbone.steps)
    first = policy.feature_cache()
    assert first.codes.shape == (toy_dataset.meta.total_frames, 12, 12)
    assert policy.feature_cache() is first
    state = policy.state_dict()
    state["backbone.codebook.weight"] = torch.randn_like(state["backbone.codebook.weight"])
    policy.load_state_dict(state)
    assert policy.feature_cache().fingerprint != first.fingerprint


def test_feature_cache_is_kept_on_disk_for_the_same_backbone_and_data(toy_dataset, tmp_path, monkeypatch):
    """Fine-tuning, or a second latent stage on one VQ-VAE, reads the codes a run stored; another backbone,
    a rewritten dataset or ``LEROBOT_FLAP_CACHE=off`` means encoding the frames again."""
    monkeypatch.setenv(CACHE_DIR_ENV, str(tmp_path))
    policy, _, _ = make_small_policy(toy_dataset)
    policy.num_updates.fill_(policy.config.backbone.steps)
    built = policy.feature_cache().codes.clone()
    (stored,) = tmp_path.glob("*.pt")
    torch.save({"codes": built + 1, "fingerprint": policy.feature_cache().fingerprint}, stored)  # marked

    def same_backbone():
        again, _, _ = make_small_policy(toy_dataset)
        again.load_state_dict(policy.state_dict())
        again.num_updates.fill_(policy.config.backbone.steps)
        return again

    assert torch.equal(same_backbone().feature_cache().codes, built + 1)  # read back, not rebuilt
    other, _, _ = make_small_policy(toy_dataset)  # fresh weights: its own entry
    other.num_updates.fill_(policy.config.backbone.steps)
    assert not torch.equal(other.feature_cache().codes, built + 1) and len(list(tmp_path.glob("*.pt"))) == 2
    data_file = next((toy_dataset.root / "data").rglob("*.parquet"))
    times = data_file.stat()
    os.utime(data_file, ns=(times.st_atime_ns, times.st_mtime_ns + 10**9))  # the dataset was rewritten
    try:
        assert torch.equal(same_backbone().feature_cache().codes, built)
    finally:
        os.utime(data_file, ns=(times.st_atime_ns, times.st_mtime_ns))
    stored.write_bytes(b"truncated")  # a damaged entry is encoded afresh, not a crash
    assert torch.equal(same_backbone().feature_cache().codes, built)
    monkeypatch.setenv(CACHE_DIR_ENV, "off")
    assert torch.equal(same_backbone().feature_cache().codes, built) and len(list(tmp_path.glob("*.pt"))) == 3


def test_losses_go_down_on_a_learnable_dataset(toy_dataset):
    policy, pre, _ = make_small_policy(toy_dataset, iql=IQLConfig(hidden_dims=[64, 64], discount=0.9))
    policy.config.backbone.steps = 150
    infos = train(policy, pre, toy_dataset, steps=750, batch_size=32, lr=1e-3)
    recon = [i["backbone/recon"] for i in infos[:150]]
    assert sum(recon[-20:]) / 20 < 0.5 * sum(recon[:20]) / 20
    latent = infos[150:]

    def early_late(key):
        return sum(i[key] for i in latent[:30]) / 30, sum(i[key] for i in latent[-30:]) / 30

    lp0, lp1 = early_late("actor/log_prob")
    assert lp1 > lp0 + 0.3  # the policy explains the dataset's actions better
    # V has learned temporal distance: near goals are valued above far ones (what the planner relies on).
    codes = policy.feature_cache().codes
    t = torch.arange(0, 15)  # episode 0 has 40 frames
    with torch.no_grad():
        z = policy.encoder(policy.backbone.features_from_codes(codes[:40]))[0]
        v_near, v_far = policy.value(z[t], z[t + 1]).mean(), policy.value(z[t], z[t + 24]).mean()
    assert v_near > v_far + 0.5

    # The encoder moves while the affordance learns, so compare the trained CVAE with an untrained one
    # under the final encoder, on the same batch and noise.
    batch = pre(next(iter(torch.utils.data.DataLoader(toy_dataset, batch_size=64, shuffle=True))))
    latent_batch = policy._latent_batch(batch)
    trained = _affordance_recon(policy, latent_batch)
    policy.affordance = type(policy.affordance)(policy.config.encoder.latent_dim, policy.config.affordance)
    assert trained < 0.5 * _affordance_recon(policy, latent_batch)


def _affordance_recon(policy, latent_batch):
    torch.manual_seed(0)
    with torch.no_grad():
        _, info = latent_stage_terms(policy, latent_batch)
    return info["affordance/recon"]


@pytest.mark.parametrize("recon", ["kl", "smooth_l1"])
def test_affordance_recon_option_reaches_the_latent_update_and_trains(toy_dataset, recon):
    """``--policy.affordance.recon``: the paper's KL also fits the decoder's std; the released code's
    smooth-L1 fits its mean alone. Either way the CVAE learns the batch's future latents."""
    policy, pre, _ = make_small_policy(
        toy_dataset, affordance=AffordanceConfig(hidden_dims=[32, 32], dt=15, recon=recon)
    )
    policy.num_updates.fill_(policy.config.backbone.steps)  # the latent stage, on the initial backbone
    batch = pre(next(iter(torch.utils.data.DataLoader(toy_dataset, batch_size=64, shuffle=True))))
    latent_batch = policy._latent_batch(batch)
    optimizer = torch.optim.Adam(policy.affordance.parameters(), lr=1e-3)
    torch.manual_seed(0)
    infos = []
    for _ in range(150):
        terms, info = latent_stage_terms(policy, latent_batch)
        optimizer.zero_grad()
        terms["affordance"].backward()
        std_rows_grad = (
            policy.affordance.decoder[-1].weight.grad[policy.config.encoder.latent_dim :].abs().sum()
        )
        optimizer.step()
        infos.append(info)
    assert (std_rows_grad > 0) == (recon == "kl")
    assert infos[-1]["affordance/recon"] < 0.5 * infos[0]["affordance/recon"]
    assert infos[-1]["affordance/u_std"] > 0


def test_unknown_affordance_recon_is_refused():
    with pytest.raises(UsageError, match="--policy.affordance.recon=mse: use kl"):
        AffordanceConfig(recon="mse")


def test_planner_refuses_a_checkpoint_without_a_trained_affordance_model(toy_dataset):
    policy, pre, _ = make_small_policy(toy_dataset)  # never trained past the backbone stage
    with pytest.raises(ValueError, match="use_planner=false"):
        policy.select_action(pre(_obs()))


def test_unclamped_value_targets_train(toy_dataset):
    """``--policy.iql.clamp_value_targets=false`` (the IQL reference's choice) runs the latent stage."""
    policy, pre, _ = make_small_policy(
        toy_dataset, iql=IQLConfig(hidden_dims=[32, 32], clamp_value_targets=False)
    )
    policy.config.backbone.steps = 0
    infos = train(policy, pre, toy_dataset, steps=3, batch_size=8)
    assert all(torch.isfinite(torch.tensor(i["loss"])) for i in infos)


def test_encoder_standardization_cannot_blow_up_unseen_inputs():
    """A feature constant in the fitted frames (a grid cell that never changed) is scaled like a typical
    feature, at most 1/input_std_floor times more, where it differs later (another look or scene)."""
    from lerobot_flap.configuration_flap import EncoderConfig
    from lerobot_flap.nets import VIBEncoder

    cfg = EncoderConfig(latent_dim=4, hidden_dims=[8])
    encoder = VIBEncoder(6, cfg)
    fitted = torch.randn(500, 6)
    fitted[:, 0] = 0.3  # never changes in the offline data
    encoder.set_input_statistics(fitted)
    unseen = fitted[:1].clone()
    unseen[0, 0] += fitted.std(0).mean()  # one typical feature std away
    scaled = (unseen - encoder.input_mean) / encoder.input_std
    assert scaled[0, 0].abs() <= 1.0 / cfg.input_std_floor + 1e-3  # was 1000x with a 1e-3 floor
    assert torch.allclose(encoder.input_std[1:], fitted[:, 1:].std(0))  # varying features keep their own std


@pytest.fixture(scope="module")
def fan_policy(tmp_path_factory):
    """FLAP trained on a toy fan of episodes: every episode starts at the same state and heads for its own
    target, so only the goal image says which way to go."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_flap.data.toy import make_toy_dataset

    root = tmp_path_factory.mktemp("fan") / "fan"
    make_toy_dataset(root, repo_id="local/fan", episode_lengths=(16,) * 12, common_start=True)
    dataset = LeRobotDataset("local/fan", root=root)
    policy, pre, _ = make_small_policy(dataset, iql=IQLConfig(hidden_dims=[64, 64], discount=0.9))
    policy.config.backbone.steps = 150
    infos = train(policy, pre, dataset, steps=650, batch_size=32, lr=1e-3)
    policy.eval()
    with torch.no_grad():
        z = policy.encoder(policy.backbone.features_from_codes(policy.feature_cache().codes))[0]
    starts = torch.tensor(dataset.meta.episodes["dataset_from_index"])
    goals = torch.tensor(dataset.meta.episodes["dataset_to_index"]) - 1
    return {"policy": policy, "infos": infos, "dataset": dataset, "z": z, "starts": starts, "goals": goals}


def test_the_actor_uses_the_goal(fan_policy):
    """pi's mean agrees with the dataset's first actions under the episode's own last frame, not under
    another episode's, and the logged goal sensitivity is far from zero."""
    policy, z, starts, goals = (fan_policy[k] for k in ("policy", "z", "starts", "goals"))
    assert fan_policy["infos"][-1]["actor/goal_sensitivity"] > 0.2
    with torch.no_grad():
        right = policy.actor(z[starts], z[goals]).mean
        wrong = policy.actor(z[starts], z[goals.roll(1)]).mean
    actions = torch.stack([fan_policy["dataset"][int(i)]["action"] for i in starts])
    cos = torch.nn.functional.cosine_similarity
    assert cos(right, actions, dim=-1).mean() > cos(wrong, actions, dim=-1).mean() + 0.3


def test_with_use_state_the_actor_reads_the_standardized_state(toy_dataset, tmp_path):
    """``policy.use_state``: pi reads observation.state (standardized by the preprocessor) beside the latents;
    Q and V do not (the planner scores subgoals, which have no state). It survives a checkpoint round trip."""
    policy, pre, _ = make_small_policy(toy_dataset, use_state=True)
    assert policy.actor.net[0].in_features == 2 * 16 + 2 and policy.value.net[0].in_features == 2 * 16
    infos = train(policy, pre, toy_dataset, steps=policy.config.backbone.steps + 10, batch_size=16)
    assert infos[-1]["flap/stage"] == 1.0
    batch = pre(next(iter(torch.utils.data.DataLoader(toy_dataset, batch_size=8))))
    latent = policy._latent_batch(batch)
    assert latent.state.shape == (8, 2) and abs(latent.state.mean()) < 3  # standardized, not raw
    policy.eval()
    obs = {k: v for k, v in batch.items() if k.startswith("observation.")}
    obs["observation.images.goal"] = obs[policy.config.image_key].flip(0)
    moved = dict(obs, **{"observation.state": obs["observation.state"] + 2.0})
    assert not torch.allclose(policy.select_action(obs), policy.select_action(moved))
    with pytest.raises(KeyError, match="policy.use_state"):
        policy.select_action({k: v for k, v in obs.items() if k != "observation.state"})
    policy.save_pretrained(tmp_path / "ckpt")
    loaded = type(policy).from_pretrained(tmp_path / "ckpt")
    assert loaded.config.use_state and torch.allclose(loaded.select_action(obs), policy.select_action(obs))


def test_use_state_without_a_state_feature_is_refused():
    from lerobot.configs.types import FeatureType, PolicyFeature

    cfg = FLAPConfig(
        use_state=True,
        input_features={
            "observation.images.image": PolicyFeature(type=FeatureType.VISUAL, shape=(3, 48, 48))
        },
        output_features={"action": PolicyFeature(type=FeatureType.ACTION, shape=(4,))},
    )
    with pytest.raises(UsageError, match="--policy.use_state=true: needs a flat 'observation.state' feature"):
        cfg.validate_features()


@pytest.mark.parametrize("reads_mean", [False, True])
def test_actor_reads_a_sample_or_the_mean(toy_dataset, reads_mean):
    """``iql.actor_reads_mean``: pi's loss sees mu_z (the same under any VIB noise) instead of a sample."""
    policy, pre, _ = make_small_policy(
        toy_dataset, iql=IQLConfig(hidden_dims=[32, 32], awr_beta=1e6, actor_reads_mean=reads_mean)
    )
    policy.num_updates.fill_(policy.config.backbone.steps)
    batch = policy._latent_batch(pre(next(iter(torch.utils.data.DataLoader(toy_dataset, batch_size=16)))))
    losses = []
    for seed in (0, 1):
        torch.manual_seed(seed)
        losses.append(latent_stage_terms(policy, batch)[0]["actor"].item())
    assert (losses[0] == pytest.approx(losses[1])) == reads_mean
