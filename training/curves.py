"""Plot the validation learning curves of training runs (``curve.csv`` of each run directory).

```bash
python -m training.curves runs/pursuer_s0 runs/evader_s0 --out docs/figures/training_curves.png
```

One panel per role: the mean ``T / V`` on the validation set against environment steps (one line
per run), and for the pursuer the capture rate on a second axis.
"""

from __future__ import annotations

import argparse
import csv
import json
from collections.abc import Sequence
from pathlib import Path


def read_curve(run_dir: Path) -> tuple[str, dict[str, list[float]]]:
    meta = json.loads((run_dir / "run.json").read_text())
    with open(run_dir / "curve.csv") as f:
        rows = list(csv.DictReader(f))
    columns = {key: [float(r[key]) for r in rows] for key in rows[0]} if rows else {}
    return meta["role"], columns


def plot(run_dirs: Sequence[Path], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = [(d, *read_curve(d)) for d in run_dirs]
    roles = [r for r in ("pursuer", "evader") if any(c[1] == r for c in curves)]
    fig, axes = plt.subplots(1, len(roles), figsize=(6 * len(roles), 4), squeeze=False)
    for ax, role in zip(axes[0], roles, strict=True):
        for run_dir, r, columns in curves:
            if r != role or not columns:
                continue
            (line,) = ax.plot(
                columns["timesteps"], columns["ratio_mean"], label=f"{run_dir.name} T/V"
            )
            if role == "pursuer":
                ax2 = ax.twinx() if not hasattr(ax, "_twin") else ax._twin
                ax._twin = ax2
                ax2.plot(
                    columns["timesteps"], columns["capture_rate"], ls=":", color=line.get_color()
                )
                ax2.set_ylabel("capture rate (dotted)")
                ax2.set_ylim(0, 1.02)
        ax.axhline(1.0, color="k", lw=0.7)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("validation mean T / V(x0)")
        ax.set_title(f"PPO {role}")
        ax.legend(fontsize=7)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, default=Path("docs/figures/training_curves.png"))
    args = parser.parse_args(argv)
    plot(args.runs, args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
