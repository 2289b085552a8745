"""Learning curves of training runs, from their CSV logs."""

from __future__ import annotations

import csv
import pathlib

from . import save_figure


def _read(path: pathlib.Path) -> list[dict[str, float]]:
    if not path.exists():
        return []
    with open(path, newline="") as handle:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(handle)]


def plot_learning_curves(runs: dict[str, str | pathlib.Path], out: str | pathlib.Path, title: str | None = None) -> pathlib.Path:
    """Training loss per step (faint, with a moving average) and validation loss per epoch,
    in cm^2 on a log scale against epochs, one colour per run."""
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
            axes.plot(x, loss, color=color, alpha=0.2, linewidth=0.7)
            smooth = np.convolve(loss, np.ones(width) / width, mode="valid")
            axes.plot(x[width - 1 :], smooth, color=color, label=f"{name} train (mean of {width} steps)")
        val = [(e["epoch"], e["val_loss"]) for e in _read(pathlib.Path(run) / "metrics.csv") if e["val_loss"] == e["val_loss"]]
        if val:
            axes.plot(*zip(*val), "o--", color=color, label=f"{name} validation")
    axes.set_yscale("log")
    axes.set_xlabel("epoch")
    axes.set_ylabel("MSE of the root position (cm²)")
    if title:
        axes.set_title(title)
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(fontsize=8)
    figure.tight_layout()
    save_figure(figure, out)
    plt.close(figure)
    return pathlib.Path(out)


def plot_learning_curve(run: str | pathlib.Path) -> pathlib.Path:
    """A run's own learning_curve.png."""
    run = pathlib.Path(run)
    return plot_learning_curves({run.name: run}, run / "learning_curve.png", f"learning curve: {run.name}")
