"""lerobot-flap-reproduce: the pipeline end to end on a tiny config, resume after a killed stage, the
commands each method trains with, and bad configs refused before any work."""

import dataclasses
import json
import subprocess
from pathlib import Path

import draccus
import pytest

from lerobot_flap.collect import CollectConfig
from lerobot_flap.configuration_flap import FLAPConfig
from lerobot_flap.online.config import FinetuneConfig
from lerobot_flap.reproduce import (
    LAST_CHECKPOINT,
    ReproduceConfig,
    finetune_command,
    summarize,
    train_command,
    wall_time_in_all,
)
from tests.helpers import run_cli, terminate_when

# two evaluations side by side whatever the machine's cores (the default is one per core)
TINY = [
    "--config_path=configs/reproduce_tiny.json",
    "--methods=[flap]",
    "--vib_alphas=[]",
    "--evals_side_by_side=2",
]


def test_methods_train_with_their_own_flags(tmp_path):
    root = tmp_path / "data"
    (root / "meta").mkdir(parents=True)
    (root / "meta" / "info.json").write_text("{}")
    records = [
        {"episode_index": i, "task": "reach-v3", "camera": cam, "seed": i}
        for i, cam in enumerate(["corner", "corner3", "corner", "corner3"])
    ]
    (root / "meta" / "flap_episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    cfg = ReproduceConfig(
        data_root=root,
        targets=["drawer-open-v3@corner3"],
        seen=["reach-v3@corner"],
        vib_alphas=[0.5],
        train_args=["--steps=7"],
        finetune=False,
    )
    assert cfg.all_methods() == ["flap", "gcbc", "target_data", "vib0.5"]
    flap = train_command(cfg, "flap", 3, root)
    assert flap[:2] == ["lerobot-train", "--policy.type=flap"] and "--seed=3" in flap and "--steps=7" in flap
    assert train_command(cfg, "gcbc", 3, root)[-1] == "--policy.iql.awr_beta=1e6"
    assert train_command(cfg, "target_data", 3, root)[-1] == "--dataset.episodes=[1,3]"  # the corner3 scene
    assert train_command(cfg, "vib0.5", 3, root)[-1] == "--policy.encoder.vib_alpha=0.5"


def test_latent_variants_reuse_the_flap_backbone_for_as_many_latent_steps(tmp_path):
    """gcbc and the VIB sweep differ from flap in the latent stage only: they load flap's VQ-VAE and run the
    latent steps flap ran; target_data (other data) and every method with share_backbone=false train their
    own."""
    cfg = ReproduceConfig(
        collect_config="configs/collect_tiny.json",
        methods=["gcbc", "target_data", "flap"],
        vib_alphas=[0.5],
        finetune=False,
    )
    assert cfg.all_methods() == ["flap", "gcbc", "target_data", "vib0.5"]  # flap first: the others need it
    assert [m for m in cfg.all_methods() if cfg.shares_backbone(m)] == ["gcbc", "vib0.5"]
    ckpt = tmp_path / "flap_ckpt"
    ckpt.mkdir()
    flap_run = {"steps": 23000, "policy": {"backbone": {"steps": 3000}}}  # what lerobot-train saved
    (ckpt / "train_config.json").write_text(json.dumps(flap_run))
    cmd = train_command(
        ReproduceConfig(collect_config="configs/collect_tiny.json", train_args=["--steps=23000"]),
        "gcbc",
        1,
        tmp_path,
        backbone_from=ckpt,
    )
    flags = dict(a.split("=", 1) for a in cmd[1:])  # the last occurrence of a flag is the one parsed
    assert flags["--policy.backbone.init_from"] == str(ckpt) and flags["--policy.backbone.steps"] == "0"
    assert flags["--steps"] == "20000" and flags["--policy.iql.awr_beta"] == "1e6"
    alone = ReproduceConfig(collect_config="configs/collect_tiny.json", share_backbone=False, finetune=False)
    assert not any(alone.shares_backbone(m) for m in alone.all_methods())


def test_model_free_fine_tunes_with_its_own_flags_too(tmp_path):
    """Both methods fine-tune with finetune_args; Model-Free (planner off) adds model_free_finetune_args
    after them, so its flag is the one parsed."""
    ckpt = tmp_path / "ckpt"
    ckpt.mkdir()
    features = {"observation.images.image": {"type": "VISUAL", "shape": [3, 32, 32]}}
    (ckpt / "config.json").write_text(
        json.dumps({"image_key": "observation.images.image", "input_features": features})
    )
    cfg = ReproduceConfig(
        collect_config="configs/collect_tiny.json",
        finetune_args=["--online_episodes=10", "--policy.iql.awr_beta=0.01"],
        model_free_finetune_args=["--policy.iql.awr_beta=1.0"],
    )
    flap = finetune_command(cfg, ckpt, "drawer-open-v3@corner3", True, 1000, tmp_path)
    model_free = finetune_command(cfg, ckpt, "drawer-open-v3@corner3", False, 1000, tmp_path)
    assert "--policy.use_planner=true" in flap and "--policy.use_planner=false" in model_free
    assert flap[-2:] == cfg.finetune_args and "--online_episodes=10" in model_free
    assert model_free[-1] == "--policy.iql.awr_beta=1.0"
    chosen = finetune_command(
        cfg, ckpt, "drawer-open-v3@corner3", True, 1000, tmp_path, [tmp_path / "b", tmp_path / "c"]
    )
    assert (
        chosen[: len(flap) - 2] == flap[:-2]
        and chosen[-3] == f"--candidates=[{tmp_path / 'b'},{tmp_path / 'c'}]"
    )


def test_seen_pairs_are_evaluated_for_the_seen_methods_only():
    """Every method meets the target with the planner on and off; FLAP and BC also the seen pairs. The
    target-scene-only run saw no seen scene, and the VIB sweep is compared on the target."""
    cfg = ReproduceConfig(
        collect_config="configs/collect_tiny.json",
        seen=["reach-v3@corner", "push-v3@corner"],
        vib_alphas=[0.5],
        finetune=False,
    )
    target = [("drawer-open-v3@corner3", True), ("drawer-open-v3@corner3", False)]
    seen = [("reach-v3@corner", False), ("push-v3@corner", False)]
    assert cfg.evaluations("flap") == cfg.evaluations("gcbc") == seen + target
    assert cfg.evaluations("target_data") == cfg.evaluations("vib0.5") == target
    swept = ReproduceConfig(
        collect_config="configs/collect_tiny.json", vib_alphas=[0.5], seen_methods=["vib0.5"]
    )
    assert swept.evaluations("vib0.5")[0] == ("drawer-open-v3@corner", False)
    assert swept.evaluations("flap") == [("drawer-open-v3@corner3", True), ("drawer-open-v3@corner3", False)]


def test_several_targets_each_evaluated_and_only_collected_pairs_held_out():
    """The paper's Tasks A, B, C beside a held-out pair: every target is evaluated with the planner on and
    off, and the collection holds out the pair it would collect (a composite task it never collects)."""
    cfg = ReproduceConfig(
        collect_config="configs/collect_tiny.json",
        targets=["drawer-open-v3@corner3", "flap-task-c@corner"],
        seen=["reach-v3@corner2"],
        methods=["flap"],
        finetune=False,
    )
    assert cfg.evaluations("flap") == [
        ("reach-v3@corner2", False),
        ("drawer-open-v3@corner3", True),
        ("drawer-open-v3@corner3", False),
        ("flap-task-c@corner", True),
        ("flap-task-c@corner", False),
    ]
    assert cfg.held_out() == ["drawer-open-v3@corner3"]


def test_results_table_rows_come_by_method_and_phase():
    """A (method, phase)'s rows come together, seen pairs, their mean, then targets, whatever the order the
    seeds ran in; each cell is the mean and spread over seeds."""

    def run(seed, phase, pair, success, planner=False):
        target = pair.startswith("flap-task")
        return {
            "seed": seed,
            "method": "flap",
            "phase": phase,
            "pair": pair,
            "target": target,
            "planner": planner,
            "success": success,
            "episodes": 50,
        }

    seen = {
        1000: {"reach-v3@corner": 40, "push-v3@corner": 60},
        1001: {"reach-v3@corner": 60, "push-v3@corner": 60},
    }
    runs = [
        run(seed, "pretrained", pair, ok)
        for seed in seen
        for pair, ok in [*seen[seed].items(), ("flap-task-c@corner", 0)]
    ]
    # seed 1000's fine-tuning ran before seed 1001's pre-trained cells
    runs.insert(3, run(1000, "finetuned", "flap-task-c@corner", 30, planner=True))
    rows = summarize({"runs": runs})
    assert [(r["phase"], r["cell"]) for r in rows] == [
        ("pretrained", "reach-v3@corner planner off"),
        ("pretrained", "push-v3@corner planner off"),
        ("pretrained", "seen pairs, mean"),
        ("pretrained", "flap-task-c@corner planner off (target)"),
        ("finetuned", "flap-task-c@corner planner on (target)"),
    ]
    reach, _, mean = rows[:3]
    assert (reach["mean"], reach["std"], reach["seeds"]) == (50, 10, 2)
    assert (mean["mean"], mean["episodes"]) == (55, 100)  # seed means 50 and 60; two pairs a seed


def test_compute_counts_stages_run_side_by_side_once():
    records = [
        {"start": 0.0, "wall_s": 10.0},  # two evaluations side by side, then a third, then a gap
        {"start": 2.0, "wall_s": 5.0},
        {"start": 9.0, "wall_s": 4.0},
        {"start": 20.0, "wall_s": 1.0},
        {"wall_s": 3.0},  # a stage recorded before starts were: counted whole
    ]
    assert wall_time_in_all(records) == 13.0 + 1.0 + 3.0


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--methods=[flap,dagger]"], "['dagger'] unknown: choose among flap, gcbc, target_data"),
        (["--seen_methods=[flap,vib9]"], "error: --seen_methods=[flap,vib9]: ['vib9'] unknown"),
        (["--seen=[drawer-open-v3@corner3]"], "cannot be a seen pair"),
        (["--targets=[drawer-open-v3]"], "not a 'task@camera' pair"),
        (["--targets=[]"], "error: --targets=[]: must hold at least one task@camera pair"),
        (["--targets=[reach-v3@corner,reach-v3@corner]"], "names a pair twice"),
        (
            ["--methods=[flap,target_data]", "--targets=[drawer-open-v3@corner3,flap-task-c@corner]"],
            "target_data trains on the target scene's episodes, but the targets are in 2 scenes",
        ),
        (["--seen=[reach-v3@side]"], "error: --seen=side: unknown camera"),
        (["--eval_episodes=0"], "error: --eval_episodes=0: must be >= 1"),
        (["--evals_side_by_side=-1"], "error: --evals_side_by_side=-1: must be >= 0"),
        (["--resume=true"], "error: --resume=true: there is no earlier run"),
        (["--candidates=0"], "error: --candidates=0: must be >= 1"),
        (["--finetune=false"], "error: --candidates=2: are chosen among by fine-tuning"),
    ],
)
def test_bad_config_is_refused_before_any_work(tmp_path, extra, message):
    out = tmp_path / "out"
    result = run_cli(["lerobot-flap-reproduce", *TINY, f"--output_dir={out}", *extra])
    assert result.returncode == 2 and message in result.stderr.strip().splitlines()[-1], result.stderr[-2000:]
    assert not out.exists()


@pytest.mark.slow
def test_pipeline_end_to_end_and_resume_after_a_killed_stage(tmp_path):
    out = tmp_path / "out"
    # a second target, the paper's Task C: a composite tabletop task no collection holds
    two_targets = [*TINY, "--targets=[drawer-open-v3@corner3,flap-task-c@corner]"]
    # Killed during the first evaluation: the collection and the pre-training are finished stages.
    killed = terminate_when(
        ["lerobot-flap-reproduce", *two_targets, f"--output_dir={out}"],
        tmp_path / "log.txt",
        r"\[3\] eval/",
        timeout=400,
    )
    log = killed.stdout
    assert killed.returncode == 143, log[-2000:]
    assert "[2] train/flap/seed1000: finished" in log
    assert "Collecting" in log and "FLAP feature cache" in log  # the stages' own progress bars show too
    killed = out / "stages" / "eval" / "flap" / "seed1000" / "reach-v3@corner" / "planner_false"
    assert killed.exists() and not (killed / "stage.json").exists()
    assert "--resume=true" in log  # and the stage's own process was stopped with it:
    assert subprocess.run(["pgrep", "-f", f"output_dir={killed}"], capture_output=True).returncode == 1

    refused = run_cli(["lerobot-flap-reproduce", *two_targets, f"--output_dir={out}"])
    assert refused.returncode != 0 and "--resume=true" in refused.stderr

    resumed = run_cli(
        ["lerobot-flap-reproduce", *two_targets, f"--output_dir={out}", "--resume=true"], timeout=900
    )
    assert resumed.returncode == 0, resumed.stdout[-3000:] + resumed.stderr[-3000:]
    assert "[1] collect: done earlier, reused" in resumed.stdout
    assert "[2] train/flap/seed1000: done earlier, reused" in resumed.stdout
    assert "[3] eval/flap/seed1000/reach-v3@corner/planner_false: lerobot-eval" in resumed.stdout  # rerun

    results = json.loads((out / "results.json").read_text())
    cells = {(r["method"], r["phase"], r["cell"]) for r in results["table"]}
    for target in ("drawer-open-v3@corner3", "flap-task-c@corner"):  # each target, before and after
        assert ("flap", "pretrained", f"{target} planner on (target)") in cells
        assert ("flap", "pretrained", f"{target} planner off (target)") in cells  # Model-Free pre-trained
        assert ("flap", "finetuned", f"{target} planner on (target)") in cells
        assert ("flap", "finetuned", f"{target} planner off (target)") in cells  # the released code's
        assert ("model_free", "finetuned", f"{target} planner off (target)") in cells
    assert ("flap", "pretrained", "seen pairs, mean") in cells
    assert all(0 <= r["mean"] <= 100 and r["episodes"] == 2 for r in results["table"])
    assert "(side by side, 2 at a time; its output:" in resumed.stdout  # a checkpoint's evaluations
    for stage in (out / "stages").rglob("stage.json"):  # every stage records its command and wall time
        record = json.loads(stage.read_text())
        assert record["command"][0].startswith("lerobot-") and record["wall_s"] > 0
        if record["command"][0] == "lerobot-eval":  # side by side: the envs in the run's own process
            assert "--eval.use_async_envs=false" in record["command"]
        if record["command"][0] in ("lerobot-eval", "lerobot-flap-finetune"):  # envs render at the data's
            assert "--env.image_size=32" in record["command"]  # 32 px (tiny config), not the env's 48
    # Model-Free fine-tunes with its own flags (the tiny config's model_free_finetune_args: AWR beta 1.0)
    stages = {
        name: out / "stages" / "finetune" / name / "seed1000" / "drawer-open-v3@corner3"
        for name in ("flap", "model_free")
    }
    tuned = {
        name: json.loads((stage / "stage.json").read_text())["command"] for name, stage in stages.items()
    }
    assert tuned["model_free"][-1] == "--policy.iql.awr_beta=1.0" and tuned["flap"] == [
        a.replace("model_free", "flap").replace("use_planner=false", "use_planner=true")
        for a in tuned["model_free"][:-1]
    ]
    # the tiny config's second candidate: the latent stage again on the flap run's VQ-VAE, which both
    # fine-tunings choose between by their first 2 exploring episodes, in a budget of 4
    candidate = out / "stages" / "train" / "flap" / "seed1000" / "candidate1"
    trained = json.loads((candidate / "stage.json").read_text())["command"]
    flap_ckpt = out / "stages" / "train" / "flap" / "seed1000" / "run" / LAST_CHECKPOINT
    assert f"--policy.backbone.init_from={flap_ckpt}" in trained and "--seed=1000" in trained
    assert f"--candidates=[{candidate / 'run' / LAST_CHECKPOINT}]" in tuned["flap"]
    tunings = [run for run in results["runs"] if "curve" in run]  # one record per fine-tuning
    assert sorted((run["method"], run["pair"]) for run in tunings) == [
        (method, target)
        for method in ("flap", "model_free")
        for target in ("drawer-open-v3@corner3", "flap-task-c@corner")
    ]
    for run in tunings:
        picked = run["selection"]
        assert [c["episodes"] for c in picked["candidates"]] == [2, 2] and picked["winner"] in (0, 1)
        assert picked["winner_episodes"] == 2
    betas = {
        name: json.loads((stage / LAST_CHECKPOINT / "config.json").read_text())["iql"]["awr_beta"]
        for name, stage in stages.items()
    }
    assert betas == {"flap": FLAPConfig().iql.awr_beta, "model_free": 1.0}
    assert 0 < results["compute_total_s"] <= sum(results["compute"].values())
    assert "| flap | pretrained |" in (out / "results.md").read_text()
    # each pre-training's wall time split by stage (the budget benchmark)
    split = results["train_split"]["train/flap/seed1000"]
    assert split["backbone_s"] > 0 and split["cache_s"] > 0 and split["latent_and_rest_s"] > 0
    assert "train/flap/seed1000: backbone stage" in (out / "results.md").read_text()
    assert (out / "finetune_success.png").stat().st_size > 1000
    task_c = out / "stages" / "finetune" / "flap" / "seed1000" / "flap-task-c@corner" / "stage.json"
    assert "--env.task=flap-task-c" in json.loads(task_c.read_text())["command"]
    # the collection held the collected target pair out, next to the config's own holdout (the composite
    # task is not a pair it collects)
    collected = json.loads((out / "stages" / "collect" / "stage.json").read_text())["command"]
    holdout = next(a for a in collected if a.startswith("--holdout="))
    assert "drawer-open-v3@corner3" in holdout and "flap-task-c" not in holdout


@pytest.mark.parametrize("one_target", [False, True], ids=["targets", "a run from before targets"])
def test_resume_refuses_a_changed_plan(tmp_path, one_target):
    """A finished stage's result depends on the training flags: resuming with others is refused, naming the
    field, before any stage runs. A run saved with one ``target`` reads as that one of ``targets``."""
    out = tmp_path / "out"
    out.mkdir()
    tiny = draccus.parse(ReproduceConfig, config_path=TINY[0].split("=", 1)[1], args=TINY[1:])
    earlier = dataclasses.replace(tiny, train_args=["--steps=5"]).plan()  # only the training flags differ
    if one_target:
        earlier["target"] = earlier.pop("targets")[0]
    (out / "plan.json").write_text(json.dumps(earlier))
    result = run_cli(["lerobot-flap-reproduce", *TINY, f"--output_dir={out}", "--resume=true"])
    last = result.stderr.strip().splitlines()[-1]
    assert (
        result.returncode == 2 and last.startswith("error: --train_args=") and "was started with" in last
    ), result.stderr[-2000:]
    assert sorted(p.name for p in out.iterdir()) == ["plan.json"]


@pytest.mark.parametrize("path", sorted(Path("configs").glob("reproduce_*.json")), ids=lambda p: p.name)
def test_shipped_configs_parse_with_real_fields(path, tmp_path):
    # A renamed or misspelled field in a shipped config fails here, not an hour into a user's run.
    cfg = draccus.parse(ReproduceConfig, config_path=path, args=[])
    for flags in (cfg.train_args, cfg.finetune_args, cfg.model_free_finetune_args):
        draccus.parse(
            FLAPConfig, args=[a.replace("--policy.", "--", 1) for a in flags if a.startswith("--policy.")]
        )
    for flags in (cfg.finetune_args, cfg.model_free_finetune_args):  # fine-tuning's own flags
        draccus.parse(FinetuneConfig, args=[a for a in flags if not a.startswith("--policy.")])
    if cfg.data_root is None:
        root = f"--root={tmp_path / 'data'}"
        collect = draccus.parse(CollectConfig, config_path=cfg.collect_config, args=[root, *cfg.collect_args])
        collect.layout.check()
