"""A checkpoint made of BASE with the parameters under the given prefixes taken from OTHER (the same
architecture), to tell which fine-tuned part changed the success rate.

    python results/finetune_actor/swap.py BASE OTHER OUT actor.
    python results/finetune_actor/swap.py BASE OTHER OUT value. critic. critic_target.

BASE, OTHER: ``pretrained_model`` folders; OUT: a copy of BASE (processors and config too) that
``lerobot-eval --policy.path=OUT`` loads.
"""

import shutil
import sys
from pathlib import Path

from safetensors.torch import load_file, save_file


def main(base: str, other: str, out: str, *prefixes: str) -> None:
    out_dir = Path(out)
    shutil.rmtree(out_dir, ignore_errors=True)
    shutil.copytree(base, out_dir)
    params, donor = load_file(f"{base}/model.safetensors"), load_file(f"{other}/model.safetensors")
    taken = [key for key in params if key.startswith(prefixes)]
    for key in taken:
        params[key] = donor[key]
    save_file(params, out_dir / "model.safetensors", metadata={"format": "pt"})
    print(f"{out_dir}: {len(taken)} tensors from {other} ({sorted({k.split('.')[0] for k in taken})})")


if __name__ == "__main__":
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    main(*sys.argv[1:])
