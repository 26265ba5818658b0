.PHONY: setup test demo bench lint

export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl
export HF_HUB_OFFLINE ?= 1
export TOKENIZERS_PARALLELISM ?= false

setup:
	bash scripts/setup.sh

# the tests side by side, one worker per core (at most 4), each process on one thread: on 2 cores
# 14-16 min against 30 min 29 s one at a time (README, make test)
test: setup
	OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 .venv/bin/python -m pytest -q -n auto --maxprocesses=4 tests

lint: setup
	.venv/bin/ruff check lerobot_flap lerobot_policy_flap tests benchmarks
	.venv/bin/ruff format --check lerobot_flap lerobot_policy_flap tests benchmarks

demo: setup
	.venv/bin/python -m lerobot_flap.scripts.demo

bench: setup
	.venv/bin/python benchmarks/train_throughput.py
	.venv/bin/python benchmarks/train_workers.py
	.venv/bin/python benchmarks/env_throughput.py
	.venv/bin/python benchmarks/eval_side_by_side.py
	.venv/bin/python benchmarks/planner_latency.py
	.venv/bin/python benchmarks/bridge_conversion.py
	.venv/bin/python benchmarks/finetune_throughput.py
	.venv/bin/python benchmarks/tabletop.py
