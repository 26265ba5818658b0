"""Average the weights of several checkpoints of one FLAP run into a new checkpoint folder.

    python results/finetune_diagnosis/average.py OUT CKPT [CKPT ...]   (pretrained_model folders)

OUT is a copy of the last CKPT (config, processors) with every float tensor averaged over the CKPTs.
"""

import shutil
import sys
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file
out, *ckpts = sys.argv[1:]
out = Path(out)
shutil.rmtree(out, ignore_errors=True)
shutil.copytree(ckpts[-1], out)
states = [load_file(f"{c}/model.safetensors") for c in ckpts]
avg = {}
for k, v in states[-1].items():
    if v.is_floating_point():
        avg[k] = torch.stack([s[k] for s in states]).mean(0)
    else:
        avg[k] = v
save_file(avg, str(out / "model.safetensors"))
print("averaged", len(ckpts), "checkpoints into", out)
