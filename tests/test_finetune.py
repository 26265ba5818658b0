"""Online fine-tuning: the buffer's goals, batch mixing, the reward rule, what is frozen, exact resume,
bad input, and the result in lerobot-eval."""

import json
import shutil

import pytest
import torch
from safetensors.torch import load_file, save_file

from lerobot_flap.data.relabel import sample_goals
from lerobot_flap.online.buffer import TrajectoryBuffer
from lerobot_flap.online.plots import read_episodes, reward_check, reward_warning
from lerobot_flap.online.selection import pick, score
from lerobot_flap.online.tuner import FineTuner, Mixing, OfflineTransitions, freeze_representation
from lerobot_flap.rewards import cosine_reached
from tests.helpers import run_cli


def _buffer(lengths=(5, 9, 3)):
    buf = TrajectoryBuffer(grid=2, action_dim=2, latent_dim=3)
    for i, n in enumerate(lengths):
        buf.add(torch.full((n + 1, 2, 2), i), torch.zeros(n, 2), torch.full((n, 3), float(i)))
    return buf


def test_the_reward_check_compares_solved_and_failed_episodes():
    episodes = [
        {"success": True, "reward_fired": True},
        {"success": True, "reward_fired": False},
        {"success": False, "reward_fired": False},
        {"success": False, "reward_fired": False},
        {"success": False, "reward_fired": True},
        {"success": False, "reward_fired": False},
    ]
    assert reward_check(episodes) == {"reward/fired_solved": 0.5, "reward/fired_failed": 0.25}
    assert reward_check(episodes[2:]) == {"reward/fired_failed": 0.25}  # no solved episode yet
    assert reward_check([]) == {}
    assert reward_warning(episodes) is None  # fires in half the solved episodes, a quarter of the failed
    assert reward_warning(episodes[2:]) is None  # nothing to compare yet


def test_the_reward_check_warns_when_the_reward_cannot_tell_success_from_failure():
    solved, failed = {"success": True, "max_goal_cosine": 0.95}, {"success": False, "max_goal_cosine": 0.93}
    never = [solved | {"reward_fired": False}, failed | {"reward_fired": False}]
    assert "never fired" in reward_warning(never)
    # the solved episode came closer to its goal than the failed one: a threshold between them is named
    assert "--reward_threshold=0.940 would tell them apart" in reward_warning(never)
    alike = [solved | {"reward_fired": True}, failed | {"reward_fired": True, "max_goal_cosine": 0.97}]
    assert "as often as in solved ones" in reward_warning(alike)
    assert "would tell them apart" not in reward_warning(alike)  # the failed one came closer
    assert reward_warning([alike[0], never[1]]) is None  # fires in the solved episode only


def test_online_goal_split_and_trajectory_boundaries():
    buf = _buffer()
    gen = torch.Generator().manual_seed(0)
    index = buf.sample_transitions(200_000, gen)
    goal, commanded = sample_goals(
        index, buf.episode_end, next_fraction=0.1, future_fraction=0.6, generator=gen
    )
    assert abs(commanded.float().mean().item() - 0.3) < 0.005
    relabeled = ~commanded
    nxt = (goal == index + 1) & relabeled
    n_future = (buf.episode_end[index] - index - 1).float()
    expected_next = (0.1 + 0.6 / n_future).mean()  # the next frame, or a future draw that hit t + 1
    assert abs(nxt.float().mean().item() - expected_next.item()) < 0.005
    assert (goal > index).all() and (goal < buf.episode_end[index]).all()  # never across a trajectory
    assert (index + 1 < buf.episode_end[index]).all()  # the final frame is never s_t


def test_buffer_drops_the_oldest_trajectories_beyond_capacity():
    buf = TrajectoryBuffer(grid=1, action_dim=1, latent_dim=1, capacity=10)
    for i in range(3):
        buf.add(torch.full((5, 1, 1), i), torch.zeros(4, 1), torch.zeros(4, 1))
    assert (
        len(buf) == 10 and buf.codes[0, 0, 0].item() == 1 and buf.episode_end.tolist() == [5] * 5 + [10] * 5
    )


def test_reward_rule_on_constructed_latents():
    goal = torch.tensor([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    mu_next = torch.tensor([[2.0, 0.1], [1.0, 1.0], [-1.0, 0.0]])  # cos 0.999, 0.707, -1
    assert cosine_reached(mu_next, goal, 0.95).tolist() == [True, False, False]


def _tuner(metaworld_checkpoint, **kwargs):
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.policies.factory import make_policy

    cfg = PreTrainedConfig.from_pretrained(metaworld_checkpoint["ckpt"])
    cfg.pretrained_path = metaworld_checkpoint["ckpt"]
    ds = LeRobotDataset(metaworld_checkpoint["repo_id"], root=metaworld_checkpoint["root"])
    policy = make_policy(cfg, ds_meta=ds.meta)
    n = ds.meta.total_frames
    mask = torch.ones(n, dtype=torch.bool)
    mask[torch.as_tensor(ds.meta.episodes["dataset_to_index"]) - 1] = False
    offline = OfflineTransitions(actions=torch.zeros(n, 4), valid=mask)
    mixing = Mixing(batch_size=100, offline_fraction=0.6, next_fraction=0.1, future_fraction=0.6)
    tuner = FineTuner(policy, offline, mixing=mixing, reward_threshold=0.95, lr=1e-3, seed=0, **kwargs)
    tuner.buffer = TrajectoryBuffer(cfg.grid_size, 4, cfg.encoder.latent_dim)
    for _ in range(2):
        tuner.buffer.add(
            tuner.cache.codes[:11], torch.rand(10, 4) * 2 - 1, torch.randn(10, cfg.encoder.latent_dim)
        )
    return tuner


@pytest.fixture()
def tuner(metaworld_checkpoint):
    return _tuner(metaworld_checkpoint)


def test_batches_mix_offline_and_online_by_the_configured_fraction(tuner):
    off, _, on, _, commanded = tuner.sample_batch()
    assert len(off) == 60 and len(on) == 40
    assert (on < len(tuner.buffer)).all()


def test_only_q_v_and_pi_change(tuner):
    names = [n for n, p in tuner.policy.named_parameters() if p.requires_grad]
    assert names and all(n.startswith(("critic.", "value.", "actor.")) for n in names)
    before = {k: v.clone() for k, v in tuner.policy.state_dict().items()}
    for _ in range(5):
        tuner.gradient_step()
    after = tuner.policy.state_dict()
    for key, value in before.items():
        changed = not torch.equal(value, after[key])
        if key.startswith(("backbone.", "encoder.", "affordance.")):
            assert not changed, key
    for prefix in ("critic.", "critic_target.", "value.", "actor."):
        assert any(not torch.equal(v, after[k]) for k, v in before.items() if k.startswith(prefix)), prefix
    assert len(freeze_representation(tuner.policy)) == len(names)


def test_a_critic_warm_up_step_trains_q_and_v_and_leaves_pi(tuner):
    """A warm-up update (``--actor_warmup_episodes``): Q and V take a step, pi and its Adam state do not."""
    policy = tuner.policy
    before = {k: v.clone() for k, v in policy.state_dict().items()}
    for _ in range(3):
        tuner.gradient_step(train_actor=False)
    after = {k: v.clone() for k, v in policy.state_dict().items()}
    for prefix in ("critic.", "value."):
        assert any(not torch.equal(v, after[k]) for k, v in before.items() if k.startswith(prefix)), prefix
    assert all(torch.equal(v, after[k]) for k, v in before.items() if k.startswith("actor."))
    assert not any(tuner.optimizer.state.get(p) for p in policy.actor.parameters())
    tuner.gradient_step()
    assert any(
        not torch.equal(v, before[k]) for k, v in policy.state_dict().items() if k.startswith("actor.")
    )


def test_a_trust_region_keeps_pi_near_the_pre_trained_pi(metaworld_checkpoint):
    """``--trust_region``: the same updates move pi's actions less the heavier the KL to the pre-trained pi
    weighs, and the term is logged; the pre-trained pi itself stays as it was."""
    latent = None
    moved, kl = {}, {}
    for weight in (0.0, 1000.0):
        tuner = _tuner(metaworld_checkpoint, trust_region=weight)
        actor = tuner.policy.actor
        if latent is None:
            latent = torch.randn(
                2, 64, tuner.policy.config.encoder.latent_dim, generator=torch.Generator().manual_seed(0)
            )
        with torch.no_grad():
            start = actor(*latent).mean
        for _ in range(20):
            info = tuner.gradient_step()
        with torch.no_grad():
            moved[weight] = (actor(*latent).mean - start).norm().item()
        kl[weight] = info.get("actor/kl_to_pretrained")
        if weight:
            assert torch.equal(tuner.anchor(*latent).mean, start)  # the anchor is not trained
    assert kl[0.0] is None and kl[1000.0] > 0
    assert 0 < moved[1000.0] < 0.5 * moved[0.0], moved


def test_the_planner_scores_with_the_pre_trained_value_while_v_fine_tunes(tuner):
    """``--freeze_planning_value`` (default): a frozen copy of the pre-trained V scores the planner's subgoals
    while fine-tuning trains V."""
    policy = tuner.policy
    pre_trained = {k: v.clone() for k, v in policy.value.state_dict().items()}
    z = torch.randn(8, policy.config.encoder.latent_dim)
    scores = policy.planner.value.chain(z[:2], z[2:].reshape(2, 3, 1, -1))
    policy.freeze_planning_value()
    for _ in range(5):
        tuner.gradient_step()
    assert policy.planner.value is policy.planning_value and policy.config.planner.separate_value
    assert torch.equal(policy.planner.value.chain(z[:2], z[2:].reshape(2, 3, 1, -1)), scores)
    for key, value in policy.planning_value.state_dict().items():
        assert torch.equal(value, pre_trained[key]), key
    assert any(not torch.equal(v, pre_trained[k]) for k, v in policy.value.state_dict().items())


def test_explore_std_scale_scales_the_exploring_noise(tuner):
    """``--explore_std_scale``: an exploring action is pi's mean plus the scale times pi's std times the same
    noise (clamped to the action range); at 0 it is the mean, what an evaluation takes."""
    from lerobot_flap.configuration_flap import GOAL_IMAGE_KEY

    policy, size = tuner.policy, tuner.policy.config.image_size
    policy.config.use_planner = False
    images = torch.rand(2, 3, 3, size, size)
    batch = {policy.config.image_key: images[0], GOAL_IMAGE_KEY: images[1]}
    mean = policy.act(batch)[0]
    actions = {}
    for scale in (0.0, 0.5, 1.0):
        noise = torch.Generator().manual_seed(0)
        actions[scale] = policy.act(batch, explore=True, std_scale=scale, generator=noise)[0]
    assert torch.equal(actions[0.0], mean)
    # Not clamped at full scale, so not at half scale either (read off the action itself: mean + (a - mean)
    # may round a clamped -1 to -0.99999994).
    inside = actions[1.0].abs() < 1
    half, full = actions[0.5] - mean, actions[1.0] - mean
    assert inside.any() and torch.allclose(half[inside], 0.5 * full[inside], atol=1e-6)
    assert (actions[1.0][~inside].abs() == 1).all()  # the rest clamped to the action range


def _finetune(ckpt, data, out, episodes, *extra, eval_every=2):
    return run_cli(
        [
            "lerobot-flap-finetune",
            f"--policy.path={ckpt}",
            f"--dataset.repo_id={data['repo_id']}",
            f"--dataset.root={data['root']}",
            "--env.type=flap_metaworld",
            "--env.task=drawer-open-v3",
            "--env.camera=corner3",
            "--env.episode_length=10",
            f"--online_episodes={episodes}",
            "--n_envs=2",
            f"--eval_every={eval_every}",
            "--eval_episodes=1",
            "--batch_size=16",
            "--save_every=2",
            f"--output_dir={out}",
            "--policy.planner.num_samples=32",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            *extra,
        ]
    )  # one evaluation episode on two envs: fewer evaluation seeds than envs


def test_resumed_run_matches_an_uninterrupted_one_and_loads_in_lerobot_eval(metaworld_checkpoint, tmp_path):
    ckpt = metaworld_checkpoint["ckpt"]
    # evaluations at 0 and 4 episodes, the interruption at 2: the resumed run's first row averages update
    # statistics from before and after it; a critic warm-up over the first 2 episodes, so the interruption
    # falls between updates that leave pi and updates that train it, and a trust region, whose pre-trained pi
    # must be the checkpoint's after the resume too
    warmup = "--actor_warmup_episodes=2"
    trust = "--trust_region=10"
    full = _finetune(ckpt, metaworld_checkpoint, tmp_path / "full", 4, warmup, trust, eval_every=4)
    assert full.returncode == 0, full.stderr[-3000:]
    assert "FLAP feature cache: read from" in full.stderr  # pre-training's codes, not encoded again
    part = _finetune(ckpt, metaworld_checkpoint, tmp_path / "part", 2, warmup, trust, eval_every=4)
    assert part.returncode == 0, part.stderr[-3000:]
    refused = _finetune(ckpt, metaworld_checkpoint, tmp_path / "part", 4, warmup, trust)
    assert refused.returncode == 2 and "--resume=true" in refused.stderr

    def resume(*flags):  # continue the interrupted run with these flags
        return _finetune(
            ckpt, metaworld_checkpoint, tmp_path / "part", 4, *flags, "--resume=true", eval_every=4
        )

    other = resume(warmup, trust, "--seed=7")
    assert other.returncode == 2 and other.stderr.strip().splitlines()[-1].startswith(
        "error: --seed=7: the run in"
    ), other.stderr[-2000:]
    beta = resume(warmup, trust, "--policy.iql.awr_beta=0.3")
    assert beta.returncode == 2 and "--policy.iql.awr_beta=0.3: the run in" in beta.stderr, beta.stderr[
        -2000:
    ]
    nothing = _finetune(ckpt, metaworld_checkpoint, tmp_path / "none", 4, "--resume=true")
    assert nothing.returncode == 2 and "no earlier run" in nothing.stderr and not (tmp_path / "none").exists()
    no_warmup = resume(trust)
    assert no_warmup.returncode == 2 and "--actor_warmup_episodes=0: the run in" in no_warmup.stderr
    resumed = resume(warmup, trust)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    # pi fine-tunes with the checkpoint's own AWR beta unless told
    assert json.loads((ckpt / "config.json").read_text())["iql"]["awr_beta"] == 0.01
    tuned_cfg = json.loads((tmp_path / "full/checkpoints/last/pretrained_model/config.json").read_text())
    assert tuned_cfg["iql"]["awr_beta"] == 0.01
    # its episodes ran on past the env's first success (--env.terminate_on_success unset)
    run_cfg = json.loads(
        (tmp_path / "full/checkpoints/last/pretrained_model/finetune_config.json").read_text()
    )
    assert run_cfg["env"]["terminate_on_success"] is False and run_cfg["reward_threshold"] == 0.99
    # its in-run evaluations followed planned subgoals, as its exploring did (--eval_use_planner unset)
    assert all(row["eval_planner"] for row in json.loads((tmp_path / "full/finetune_log.json").read_text()))
    assert all(episode["subgoals"] for episode in read_episodes(tmp_path / "full"))
    # the planner scored with the pre-trained V throughout: the fine-tuned checkpoint keeps it as its planning
    # value, and lerobot-eval below plans with it
    assert run_cfg["freeze_planning_value"] is True and tuned_cfg["planner"]["separate_value"] is True
    pre_trained = load_file(str(ckpt / "model.safetensors"))
    a = load_file(str(tmp_path / "full/checkpoints/last/pretrained_model/model.safetensors"))
    assert all(torch.equal(a[f"planning_{k}"], v) for k, v in pre_trained.items() if k.startswith("value."))
    b = load_file(str(tmp_path / "part/checkpoints/last/pretrained_model/model.safetensors"))
    for key in a:
        assert torch.equal(a[key], b[key]), key
    # the warm-up's updates trained Q and V and left pi as pre-trained; the updates after it trained pi
    warm = load_file(str(tmp_path / "full/checkpoints/000002/pretrained_model/model.safetensors"))
    pi = [k for k in pre_trained if k.startswith("actor.")]
    assert pi and all(torch.equal(warm[k], pre_trained[k]) for k in pi)
    assert any(not torch.equal(warm[k], pre_trained[k]) for k in pre_trained if k.startswith("critic."))
    assert any(not torch.equal(a[k], pre_trained[k]) for k in pi)
    log = json.loads((tmp_path / "part" / "finetune_log.json").read_text())
    assert [r["online_episodes"] for r in log] == [0, 4]
    assert log == json.loads((tmp_path / "full" / "finetune_log.json").read_text())
    # the update statistics since the row before: none before any update, then the online reward's rate too
    assert "reward/reached" not in log[0]
    assert 0 <= log[1]["reward/reached_online"] <= 1 and 0 <= log[1]["actor/weight_clipped"] <= 1
    assert log[1]["actor/kl_to_pretrained"] > 0  # the trust region's KL, once pi trains
    header = (tmp_path / "part" / "finetune_log.csv").read_text().splitlines()[0].split(",")
    assert {"success_rate", "reward/reached_online", "actor/goal_sensitivity", "value/v_mean"} <= set(header)
    assert all(0 <= r["online_successes"] <= r["online_episodes"] for r in log)
    assert "of the online episodes solved the task" in resumed.stdout
    # a record per exploring episode, the same after the resume; the reward check reads them
    records = [json.loads(line) for line in (tmp_path / "part" / "online_episodes.jsonl").open()]
    assert records == [json.loads(line) for line in (tmp_path / "full" / "online_episodes.jsonl").open()]
    assert [r["episode"] for r in records] == [0, 1, 2, 3] and len({r["seed"] for r in records}) == 4
    assert sum(r["success"] for r in records) == log[-1]["online_successes"]
    for r in records:
        assert 0 < r["steps"] <= 10 and -1 <= r["max_goal_cosine"] <= 1
        assert r["reward_fired"] == (r["max_goal_cosine"] >= 0.99)  # --reward_threshold's default
    assert set(log[1]) & {"reward/fired_solved", "reward/fired_failed"}
    assert (tmp_path / "part" / "success_curve.png").stat().st_size > 5_000
    plotted = run_cli(
        [
            "lerobot-flap-plot-finetune",
            f"--runs=[{tmp_path / 'full'},{tmp_path / 'part'}]",
            f"--output={tmp_path / 'curve.png'}",
        ]
    )
    assert plotted.returncode == 0 and "2 runs" in plotted.stdout
    assert (tmp_path / "curve.png").stat().st_size > 5_000

    result = run_cli(
        [
            "lerobot-eval",
            f"--policy.path={tmp_path / 'part/checkpoints/last/pretrained_model'}",
            "--policy.device=cpu",
            "--policy.planner.num_samples=32",
            "--env.type=flap_metaworld",
            "--env.task=drawer-open-v3",
            "--env.camera=corner3",
            "--env.episode_length=8",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ]
    )
    assert result.returncode == 0, result.stderr[-3000:]


def test_candidates_are_scored_by_the_reward_toward_the_goal():
    def episodes(*cosines):
        return [{"reward_fired": c >= 0.99, "max_goal_cosine": c} for c in cosines]

    scores = [score(episodes(0.5, 0.995)), score(episodes(0.999, 0.991)), score(episodes(0.2, 0.999))]
    assert scores[1] == (2, pytest.approx(0.995)) and pick(scores) == 1  # fired most
    assert pick([score(episodes(0.5, 0.995)), score(episodes(0.6, 0.992))]) == 1  # then nearer the goal
    assert pick([score(episodes(0.5)), score(episodes(0.5))]) == 0  # then the earlier


def _reward_always_fires(ckpt, folder):
    """A copy of ``ckpt`` whose encoder maps every frame to the same mean latent: cos(mu_z, goal) is 1 in
    every frame, so the reward toward the goal fires in every exploring episode."""
    shutil.copytree(ckpt, folder)
    weights = load_file(str(folder / "model.safetensors"))
    last = max((k for k in weights if k.startswith("encoder.net.")), key=lambda k: int(k.split(".")[2]))
    layer = last.rsplit(".", 1)[0]
    weights[f"{layer}.weight"].zero_()
    weights[f"{layer}.bias"][: weights[f"{layer}.bias"].numel() // 2] = 1.0  # mu's half; log std's kept
    save_file(weights, str(folder / "model.safetensors"))
    return folder


def test_candidates_the_winner_fine_tunes_on_as_its_own_run_would_and_resumes(metaworld_checkpoint, tmp_path):
    ckpt = metaworld_checkpoint["ckpt"]
    firing = _reward_always_fires(ckpt, tmp_path / "firing")
    pick_run = _finetune(
        ckpt, metaworld_checkpoint, tmp_path / "pick", 6, f"--candidates=[{firing}]", "--select_episodes=2"
    )
    assert pick_run.returncode == 0, pick_run.stderr[-3000:]
    selection = json.loads((tmp_path / "pick" / "selection.json").read_text())
    fired = [c["reward_fired"] for c in selection["candidates"]]
    assert fired[1] == 2 and fired[0] < 2, selection  # the firing copy wins
    assert selection["winner"] == 1 and selection["winner_episodes"] == 4  # 6 in all, 2 of them the loser's
    assert selection["candidates"][1]["path"] == str(firing)
    assert "candidate 1: the reward fired in 2 of 2 exploring episodes" in pick_run.stdout
    # its run goes on from its first 2 episodes: the same as its own run of 4 episodes
    alone = _finetune(firing, metaworld_checkpoint, tmp_path / "alone", 4)
    assert alone.returncode == 0, alone.stderr[-3000:]
    tuned = "checkpoints/last/pretrained_model/model.safetensors"
    a, b = load_file(str(tmp_path / "pick" / tuned)), load_file(str(tmp_path / "alone" / tuned))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert read_episodes(tmp_path / "pick") == read_episodes(tmp_path / "alone")
    assert read_episodes(tmp_path / "pick")[:2] == read_episodes(tmp_path / "pick" / "candidates" / "1")
    config = json.loads((tmp_path / "pick/checkpoints/last/pretrained_model/config.json").read_text())
    assert config["pretrained_path"] == str(firing)

    # killed while the second candidate ran: --resume=true runs it again and the rest, to the same end
    shutil.rmtree(tmp_path / "pick" / "candidates" / "1" / "checkpoints")
    shutil.rmtree(tmp_path / "pick" / "checkpoints")
    again = _finetune(
        ckpt, metaworld_checkpoint, tmp_path / "pick", 6, f"--candidates=[{firing}]", "--select_episodes=2"
    )
    assert again.returncode == 2 and "--resume=true" in again.stderr, again.stderr[-2000:]
    for candidates, message in (
        ("[]", "--candidates=[]: the run in"),
        (f"[{firing},{ckpt}]", "--candidates=["),
    ):
        other = _finetune(
            ckpt,
            metaworld_checkpoint,
            tmp_path / "pick",
            6,
            f"--candidates={candidates}",
            "--resume=true",
            "--select_episodes=2",
        )
        assert other.returncode == 2 and message in other.stderr.splitlines()[-1], other.stderr[-2000:]
    resumed = _finetune(
        ckpt,
        metaworld_checkpoint,
        tmp_path / "pick",
        6,
        f"--candidates=[{firing}]",
        "--select_episodes=2",
        "--resume=true",
    )
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "candidate 0 of 2" not in resumed.stdout and "candidate 1 of 2" in resumed.stdout
    c = load_file(str(tmp_path / "pick" / tuned))
    assert all(torch.equal(a[k], c[k]) for k in a)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--env.image_size=64"], "--env.image_size=48"),
        (["--dataset.repo_id=local/flap_toy"], "lacks the checkpoint's camera"),
    ],
)
def test_mismatched_env_or_dataset_is_refused_before_any_episode(
    metaworld_checkpoint, toy_root, tmp_path, extra, message
):
    data = dict(metaworld_checkpoint)
    if any("flap_toy" in e for e in extra):
        data = {"repo_id": "local/flap_toy", "root": toy_root}
    result = _finetune(metaworld_checkpoint["ckpt"], data, tmp_path / "out", 2, *extra)
    assert result.returncode != 0 and message in result.stderr, result.stderr[-2000:]
    assert not (tmp_path / "out" / "finetune_log.csv").exists()


@pytest.mark.parametrize(
    "path, extra, message",
    [
        (
            "/no/such/checkpoint",
            [],
            "error: --policy.path=/no/such/checkpoint: no such folder, and not a hub id",
        ),
        (None, ["--eval_every=3"], "error: --eval_every=3: must be a positive multiple of --n_envs=2"),
        (None, ["--reward_threshold=2"], "error: --reward_threshold=2.0: is a cosine similarity"),
        (None, ["--offline_reward=l2"], "error: --offline_reward=l2: use pretraining"),
        (
            None,
            ["--actor_warmup_episodes=4"],
            "error: --actor_warmup_episodes=4: must be in [0, --online_episodes=2]",
        ),
        (None, ["--trust_region=-1"], "error: --trust_region=-1.0: must be >= 0"),
        (None, ["--fraction_planning=1.5"], "error: --fraction_planning=1.5: must be in [0, 1]"),
        (
            None,
            ["--fraction_planning=0.5", "--policy.use_planner=false"],
            "error: --fraction_planning=0.5: but the policy explores without the planner",
        ),
        (
            None,
            ["--candidates=[/no/such/checkpoint]", "--select_episodes=2", "--online_episodes=4"],
            "error: --candidates=/no/such/checkpoint: no such folder, and not a hub id",
        ),
        (
            None,
            ["--candidates=[{ckpt}]", "--select_episodes=3"],
            "error: --select_episodes=3: must be a positive multiple of --n_envs=2",
        ),
        (
            None,
            ["--candidates=[{ckpt}]", "--select_episodes=2"],
            "error: --online_episodes=2: is the whole run's budget: it must hold the first "
            "--select_episodes=2 exploring episodes of each of the 2 candidates (4)",
        ),
        (None, ["--policy.iql.discount=1.5"], "--policy.iql.discount=1.5: must be in (0, 1)"),
        (
            None,
            ["--freeze_planning_value=false", "--policy.planner.separate_value=true"],
            "error: --freeze_planning_value=false: but the checkpoint plans with a separate planning value",
        ),
    ],
)
def test_a_bad_flag_is_one_line_and_exit_status_2(metaworld_checkpoint, tmp_path, path, extra, message):
    ckpt = metaworld_checkpoint["ckpt"]
    extra = [e.replace("{ckpt}", str(ckpt)) for e in extra]
    result = _finetune(path or ckpt, metaworld_checkpoint, tmp_path / "out", 2, *extra)
    assert result.returncode == 2, result.stderr[-2000:]
    assert message in result.stderr.strip().splitlines()[-1] and "Traceback" not in result.stderr, (
        result.stderr[-2000:]
    )
    assert not (tmp_path / "out").exists()


def test_a_checkpoint_that_is_not_flap_is_refused(metaworld_checkpoint, tmp_path):
    ckpt = tmp_path / "act"
    ckpt.mkdir()
    config = json.loads((metaworld_checkpoint["ckpt"] / "config.json").read_text())
    (ckpt / "config.json").write_text(
        json.dumps(
            {"type": "act", **{k: v for k, v in config.items() if k in ("input_features", "output_features")}}
        )
    )
    result = _finetune(ckpt, metaworld_checkpoint, tmp_path / "out", 2)
    assert result.returncode != 0 and "needs FLAP" in result.stderr, result.stderr[-2000:]


def test_push_and_wandb_through_lerobots_own_code(metaworld_checkpoint, tmp_path, monkeypatch):
    """``--policy.repo_id`` pushes weights, config and processors (only the hub's HTTP side is replaced);
    ``--wandb.enable=true`` logs through LeRobot's WandBLogger (offline-disabled mode here)."""
    import sys

    import huggingface_hub

    from lerobot_flap.scripts.finetune import main

    uploads = []
    monkeypatch.setattr(
        huggingface_hub.HfApi,
        "create_repo",
        lambda self, repo_id, **kw: type("R", (), {"repo_id": repo_id})(),
    )
    monkeypatch.setattr(
        huggingface_hub.HfApi,
        "upload_folder",
        lambda self, *, repo_id, folder_path, **kw: uploads.append(
            (repo_id, {p.name for p in __import__("pathlib").Path(folder_path).rglob("*")})
        ),
    )
    args = [
        f"--policy.path={metaworld_checkpoint['ckpt']}",
        f"--dataset.repo_id={metaworld_checkpoint['repo_id']}",
        f"--dataset.root={metaworld_checkpoint['root']}",
        "--env.type=flap_metaworld",
        "--env.task=flap-task-a",
        "--env.camera=corner3",
        "--env.episode_length=6",
        "--online_episodes=2",
        "--n_envs=2",
        "--eval_every=2",
        "--eval_episodes=2",
        "--batch_size=8",
        f"--output_dir={tmp_path / 'ft'}",
        "--policy.planner.num_samples=16",
        "--policy.device=cpu",
        "--policy.repo_id=user/flap_ft",
        "--wandb.enable=true",
        "--wandb.mode=disabled",
    ]
    monkeypatch.setattr(sys, "argv", ["lerobot-flap-finetune", *args])
    main()  # the console script's entry point, parsing sys.argv as LeRobot's parser does
    assert {r for r, _ in uploads} == {"user/flap_ft"}
    files = set().union(*(names for _, names in uploads))
    assert {
        "config.json",
        "model.safetensors",
        "policy_preprocessor.json",
        "policy_postprocessor.json",
    } <= files


def test_in_run_evaluations_can_drop_the_planner_that_exploring_keeps(metaworld_checkpoint, tmp_path):
    """``--eval_use_planner=false``: the in-run evaluations aim pi at the goal image alone (how the released
    code evaluates FLAP's fine-tuning) while the exploring episodes still follow planned subgoals, and the
    fine-tuned checkpoint keeps the planner on."""
    ckpt = metaworld_checkpoint["ckpt"]
    assert json.loads((ckpt / "config.json").read_text())["use_planner"] is True
    out = tmp_path / "ft"
    # a subgoal every 3 steps: each 10-step exploring episode pursues several targets
    tuned = _finetune(
        ckpt, metaworld_checkpoint, out, 2, "--policy.planner.timeout=3", "--eval_use_planner=false"
    )
    assert tuned.returncode == 0, tuned.stderr[-3000:]
    # the evaluations (before any update and after 2 episodes) pursued the goal image only
    assert [row["eval_planner"] for row in json.loads((out / "finetune_log.json").read_text())] == [False] * 2
    assert all(episode["subgoals"] for episode in read_episodes(out))  # the exploring ones followed subgoals
    state = torch.load(out / "checkpoints/last/training_state/flap_finetune.pt", weights_only=False)
    goals, ends = state["tuner"]["buffer"]["goals"], state["tuner"]["buffer"]["episode_end"]
    first = goals[: int(ends[0])]  # the first exploring episode's commanded targets
    assert len(torch.unique(first, dim=0)) > 1  # planned subgoals, then the goal
    assert json.loads((out / "checkpoints/last/pretrained_model/config.json").read_text())["use_planner"]


def test_fraction_planning_draws_which_exploring_episodes_follow_the_plan(tuner):
    """``--fraction_planning``: each exploring episode follows planned subgoals with that chance, the others
    pursue the goal image at every step (an episode's ``subgoals``: whether any target was another; the
    released code's ``fraction_planning``); evaluation episodes are not drawn."""
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_flap.envs.configs import FLAPMetaWorldEnvConfig

    policy = tuner.policy
    policy.config.use_planner, policy.config.planner.num_samples = True, 32
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(policy.config.pretrained_path))
    env_cfg = FLAPMetaWorldEnvConfig(
        task="drawer-open-v3", camera="corner3", episode_length=4, image_size=policy.config.image_size
    )
    vec = env_cfg.create_envs(n_envs=4)["drawer-open-v3"][0]
    try:

        def followed(fraction, explore=True):
            tuner.fraction_planning = fraction
            episodes, _ = tuner.run_episodes(vec, pre, post, [0, 1, 2, 3], explore=explore, record=explore)
            return [e["subgoals"] for e in episodes]

        assert followed(1.0) == [True] * 4
        assert followed(0.0) == [False] * 4
        drawn = [f for _ in range(3) for f in followed(0.5)]
        assert 0 < sum(drawn) < len(drawn)  # some of 12 episodes planned, some did not
        assert followed(0.0, explore=False) == [True] * 4  # an evaluation plans as use_planner says
        assert [e["subgoals"] for e in tuner.online_episodes] == [True] * 4 + [False] * 4 + drawn
    finally:
        vec.close()


def test_use_state_trains_fine_tunes_and_evaluates(metaworld_checkpoint, tmp_path):
    """``--policy.use_state=true`` through every real entry point: lerobot-train (the state column of the
    image-free latent-stage frames), lerobot-flap-finetune (offline and online states in the batches) and
    lerobot-eval (the env's state)."""
    from tests.helpers import SMALL_CLI

    trained = run_cli(
        [
            "lerobot-train",
            "--policy.type=flap",
            f"--dataset.repo_id={metaworld_checkpoint['repo_id']}",
            f"--dataset.root={metaworld_checkpoint['root']}",
            f"--output_dir={tmp_path / 'train'}",
            "--steps=20",
            "--save_freq=1000",
            "--policy.backbone.steps=8",
            "--policy.use_state=true",
            *SMALL_CLI,
        ]
    )
    assert trained.returncode == 0, trained.stderr[-3000:]
    ckpt = tmp_path / "train" / "checkpoints" / "last" / "pretrained_model"
    assert json.loads((ckpt / "config.json").read_text())["use_state"] is True
    tuned = _finetune(
        ckpt, metaworld_checkpoint, tmp_path / "ft", 2, "--env.episode_length=6", "--policy.iql.awr_beta=0.5"
    )
    assert tuned.returncode == 0, tuned.stderr[-3000:]
    tuned_cfg = json.loads((tmp_path / "ft/checkpoints/last/pretrained_model/config.json").read_text())
    assert tuned_cfg["iql"]["awr_beta"] == 0.5  # a given beta is kept
    state = torch.load(tmp_path / "ft/checkpoints/last/training_state/flap_finetune.pt", weights_only=False)
    assert state["tuner"]["buffer"]["states"].shape == (2 * 7, 4)  # two episodes of 6 actions, 7 frames
    result = run_cli(
        [
            "lerobot-eval",
            f"--policy.path={tmp_path / 'ft/checkpoints/last/pretrained_model'}",
            "--policy.device=cpu",
            "--policy.use_planner=false",
            "--env.type=flap_metaworld",
            "--env.task=drawer-open-v3",
            "--env.camera=corner3",
            "--env.episode_length=5",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ]
    )
    assert result.returncode == 0, result.stderr[-3000:]


@pytest.mark.parametrize("reads_mean", [False, True])
def test_fine_tuning_trains_the_actor_on_what_pre_training_gave_it(tuner, reads_mean):
    """With ``iql.actor_reads_mean`` (the default) pi acts on mu_z and was pre-trained on it, so fine-tuning's
    actor loss reads mu_z too: it is the same under any draw of the encoder's noise."""
    from lerobot_flap.latent_update import finetune_terms

    iql = tuner.policy.config.iql
    iql.awr_beta, iql.actor_reads_mean = 1e6, reads_mean  # AWR weights all 1: the loss is -log pi alone
    batch = tuner.latent_batch()
    losses = []
    for seed in (0, 1):
        noise = torch.Generator().manual_seed(seed)
        terms, _ = finetune_terms(tuner.policy, batch, reward_threshold=0.95, generator=noise)
        losses.append(terms["actor"].item())
    assert (losses[0] == pytest.approx(losses[1])) == reads_mean


@pytest.mark.parametrize("offline_reward, reached", [("pretraining", 0.0), ("cosine", 1.0)])
def test_offline_frames_keep_pre_trainings_reward_unless_told(tuner, offline_reward, reached):
    """Offline goals equal to s_{t+1}'s image but not the next frame (a still stretch of an episode): the
    cosine calls them reached, pre-training's next-frame rule does not; online samples always take the
    cosine."""
    from lerobot_flap.latent_update import finetune_terms

    batch = tuner.latent_batch()
    batch.feats[1] = batch.feats[2]  # the goal looks exactly like s_{t+1}
    batch.goal_is_next = torch.zeros_like(batch.goal_is_next)
    batch.commanded = torch.zeros_like(batch.commanded)
    batch.online = torch.zeros_like(batch.online)
    _, info = finetune_terms(tuner.policy, batch, reward_threshold=0.95, offline_reward=offline_reward)
    assert info["reward/reached"] == reached
    batch.online = torch.ones_like(batch.online)
    _, info = finetune_terms(tuner.policy, batch, reward_threshold=0.95, offline_reward=offline_reward)
    assert info["reward/reached"] == 1.0
