#!/bin/sh
# The planner on Task C after fine-tuning, on validation episodes (50 from seed 910000000, which no collection
# used and the test cells do not): FLAP's fine-tuned checkpoint (R: the configs/reproduce_tasks.json run) with
# the planner off, as it fine-tuned (4 subgoals, timeout dt = 20), with a 10-step timeout, with 2 subgoals and
# planning with the fine-tuned V;
# then Model-Free's fine-tuned checkpoint with the planner off, and the checkpoint both were fine-tuned from (the
# run's second candidate) with the planner on and off.
# Each cell is skipped once its output exists. Usage: R=<run> OUT=<dir> sh results/reproduce_tasks_home/planner_after.sh
set -e
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
CKPT=$R/stages/finetune/flap/seed1000/flap-task-c@corner/checkpoints/last/pretrained_model
mkdir -p "$OUT"
ev() {  # ev NAME SEED FLAG...: one lerobot-eval cell of Task C, 50 episodes of 400 steps (of CKPT)
    name=$1 seed=$2
    shift 2
    [ -f "$OUT/$name/eval_info.json" ] || .venv/bin/lerobot-eval --policy.path="$CKPT" "$@" \
        --env.type=flap_metaworld --env.task=flap-task-c --env.camera=corner --env.image_size=48 \
        --env.episode_length=400 --eval.n_episodes=50 --eval.batch_size=10 --eval.use_async_envs=false \
        --seed="$seed" --output_dir="$OUT/$name" > "$OUT/$name.log" 2>&1
}
ev val_planner_off 910000000 --policy.use_planner=false &
ev val_planner_on 910000000 --policy.use_planner=true &
wait
ev val_timeout10 910000000 --policy.use_planner=true --policy.planner.timeout=10 &
ev val_subgoals2 910000000 --policy.use_planner=true --policy.planner.num_subgoals=2 &
wait
# planning with the fine-tuned V instead of the frozen pre-trained one the checkpoint keeps (its planning_value
# weights are then left unloaded, which LeRobot's loader warns of)
ev val_finetuned_v 910000000 --policy.use_planner=true --policy.planner.separate_value=false
CKPT=$R/stages/finetune/model_free/seed1000/flap-task-c@corner/checkpoints/last/pretrained_model  # Model-Free's
ev val_model_free_planner_off 910000000 --policy.use_planner=false
CKPT=$R/stages/train/flap/seed1000/candidate1/run/checkpoints/last/pretrained_model
ev val_pretrained_planner_on 910000000 --policy.use_planner=true &
ev val_pretrained_planner_off 910000000 --policy.use_planner=false &
wait
