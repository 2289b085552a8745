"""Learning curves of a training run, from its CSV logs."""

from __future__ import annotations

import csv
import pathlib


def _read(path: pathlib.Path) -> list[dict[str, float]]:
    if not path.exists():
        return []
    with open(path, newline="") as handle:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(handle)]


def plot_learning_curve(run: str | pathlib.Path, out: str | pathlib.Path | None = None) -> pathlib.Path:
    """learning_curve.png: per-step training loss (and its moving average) and per-epoch
    validation loss, in cm^2 on a log scale, against epochs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    run = pathlib.Path(run)
    steps, epochs = _read(run / "steps.csv"), _read(run / "metrics.csv")
    figure, axes = plt.subplots(figsize=(7, 4), dpi=110)
    if steps:
        x = np.array([s["epoch"] for s in steps])
        loss = np.array([s["loss"] for s in steps])
        axes.plot(x, loss, color="tab:blue", alpha=0.25, linewidth=0.8, label="train (step)")
        width = max(1, len(loss) // 50)
        smooth = np.convolve(loss, np.ones(width) / width, mode="valid")
        axes.plot(x[width - 1 :], smooth, color="tab:blue", label=f"train (mean of {width} steps)")
    val = [(e["epoch"], e["val_loss"]) for e in epochs if e["val_loss"] == e["val_loss"]]
    if val:
        axes.plot(*zip(*val), "o-", color="tab:orange", label="validation")
    axes.set_yscale("log")
    axes.set_xlabel("epoch")
    axes.set_ylabel("MSE of the root position (cm²)")
    axes.set_title(f"learning curve: {run.name}")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend()
    figure.tight_layout()
    out = pathlib.Path(out) if out else run / "learning_curve.png"
    figure.savefig(out)
    plt.close(figure)
    return out


def plot_learning_curves(runs: dict[str, str | pathlib.Path], out: str | pathlib.Path) -> pathlib.Path:
    """Several runs in one figure: smoothed training loss and validation loss per model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    figure, axes = plt.subplots(figsize=(8, 4.5), dpi=110)
    for index, (name, run) in enumerate(runs.items()):
        color = f"C{index}"
        steps = _read(pathlib.Path(run) / "steps.csv")
        if steps:
            x = np.array([s["epoch"] for s in steps])
            loss = np.array([s["loss"] for s in steps])
            width = max(1, len(loss) // 50)
            axes.plot(x[width - 1 :], np.convolve(loss, np.ones(width) / width, mode="valid"), color=color, label=f"{name} train")
        val = [(e["epoch"], e["val_loss"]) for e in _read(pathlib.Path(run) / "metrics.csv") if e["val_loss"] == e["val_loss"]]
        if val:
            axes.plot(*zip(*val), "o--", color=color, label=f"{name} validation")
    axes.set_yscale("log")
    axes.set_xlabel("epoch")
    axes.set_ylabel("MSE of the root position (cm²)")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(fontsize=8)
    figure.tight_layout()
    out = pathlib.Path(out)
    figure.savefig(out)
    plt.close(figure)
    return out
