"""``lerobot-flap-plot-finetune``: the fine-tuning curve of one or several runs (e.g. seeds), with the
mean and the shaded standard deviation across runs (the paper's fine-tuning figure).

    lerobot-flap-plot-finetune --runs='[outputs/ft_s0,outputs/ft_s1,outputs/ft_s2]' --output=curve.png
"""

import json
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import check, entrypoint
from ..online.plots import plot_curves


@dataclass
class PlotConfig:
    """The fine-tuning curves to draw."""

    runs: list[Path] = field(default_factory=list)  # lerobot-flap-finetune output folders (finetune_log.json)
    output: Path = Path("finetune_curve.png")  # the figure's path


@entrypoint()
def main(cfg: PlotConfig):
    check(bool(cfg.runs), "runs", None, "required: one or more lerobot-flap-finetune output folders")
    logs = []
    for run in cfg.runs:
        path = Path(run) / "finetune_log.json"
        check(
            path.exists(),
            "runs",
            run,
            "holds no finetune_log.json: is it a lerobot-flap-finetune output folder?",
        )
        logs.append(json.loads(path.read_text()))
    Path(cfg.output).parent.mkdir(parents=True, exist_ok=True)
    plot_curves(logs, Path(cfg.output), labels=[Path(r).name for r in cfg.runs])
    print(f"wrote {cfg.output} ({len(logs)} runs)")


if __name__ == "__main__":
    main()
