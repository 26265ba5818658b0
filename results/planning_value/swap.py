"""Copy a fine-tuned FLAP checkpoint with the pre-trained checkpoint's V (``value.*``) put back.

usage: python results/planning_value/swap.py PRE_TRAINED FINE_TUNED OUT (pretrained_model folders)
"""

import shutil
import sys
from pathlib import Path

from safetensors.torch import load_file, save_file

pre_trained, fine_tuned, out = map(Path, sys.argv[1:4])
shutil.copytree(fine_tuned, out)
weights = load_file(str(fine_tuned / "model.safetensors"))
pre = load_file(str(pre_trained / "model.safetensors"))
restored = {k: v for k, v in pre.items() if k.startswith("value.")}
weights.update(restored)
save_file(weights, str(out / "model.safetensors"))
print(f"{out}: the fine-tuned checkpoint with the pre-trained V ({len(restored)} tensors)")
