"""Copy a FLAP checkpoint with its affordance CVAE's weights replaced by retrain.py's. Usage (repository root):
    .venv/bin/python results/affordance_loss/swap.py CKPT OUT/aff_ERROR_BETA.pt NEW_CKPT"""
import shutil, sys
from pathlib import Path
import torch
from safetensors.torch import load_file, save_file
ckpt, aff, out = Path(sys.argv[1]), sys.argv[2], Path(sys.argv[3])
shutil.copytree(ckpt, out, dirs_exist_ok=True)
state = load_file(ckpt / "model.safetensors")
new = torch.load(aff)
keys = [k for k in state if k.startswith("affordance.")]
assert sorted(keys) == sorted("affordance." + k for k in new), (keys, list(new))
state.update({"affordance." + k: v.contiguous() for k, v in new.items()})
save_file(state, out / "model.safetensors")
print("replaced", len(keys), "tensors ->", out)
