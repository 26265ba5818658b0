"""Give a FLAP checkpoint trained before `planner.data_frames` existed the dataset frames that
`--policy.planner.snap` plans on: the same fixed sample a training run keeps, from the feature cache of the
checkpoint's backbone (read from $LEROBOT_FLAP_CACHE when the training run kept it). Usage:
    .venv/bin/python results/planner_snap/keep_frames.py CKPT REPO_ID DATA_ROOT OUT"""

import shutil
import sys
from pathlib import Path

from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
from safetensors.torch import save_model

from lerobot_flap.data.feature_cache import load_or_build_feature_cache
from lerobot_flap.data.offline import OfflineFrames
from lerobot_flap.inspection.episodes import load_flap

ckpt, repo_id, root, out = sys.argv[1:5]
policy, _ = load_flap(ckpt)
frames = OfflineFrames(LeRobotDatasetMetadata(repo_id, root=root))
cfg = policy.config
cache = load_or_build_feature_cache(
    policy.backbone, frames, image_key=cfg.image_key, image_size=cfg.image_size, device="cpu"
)
policy.keep_planner_frames(cache)
shutil.copytree(ckpt, out, dirs_exist_ok=True)
save_model(policy, str(Path(out) / "model.safetensors"))
print(f"{out}: {int(policy.num_planner_frames)} of {cache.num_frames} frames kept")
