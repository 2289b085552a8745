"""Root trajectories drawn so a person sees where an estimate drifts: the path seen from
above (equal aspect, ground plane X-Z) and the height over time, ground truth against
every estimate."""

from __future__ import annotations

import pathlib

import numpy as np

from . import save_figure


def plot_trajectories(
    examples: list[tuple[str, np.ndarray, dict[str, np.ndarray]]],
    out: str | pathlib.Path,
    fps: float,
) -> pathlib.Path:
    """One column per example ``(title, true_roots (N, 3), {name: estimated_roots (N, 3)})``:
    top-down path above, height over time below. Positions in cm."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, len(examples), figsize=(5 * len(examples), 8), dpi=100, squeeze=False)
    for column, (title, truth, estimates) in enumerate(examples):
        top, side = axes[0, column], axes[1, column]
        time = np.arange(len(truth)) / fps
        top.plot(truth[:, 0], truth[:, 2], color="black", linewidth=2.5, label="ground truth")
        side.plot(time, truth[:, 1], color="black", linewidth=2.5, label="ground truth")
        for name, roots in estimates.items():
            top.plot(roots[:, 0], roots[:, 2], linewidth=1.3, label=name)
            side.plot(time, roots[:, 1], linewidth=1.3, label=name)
        top.plot(truth[0, 0], truth[0, 2], "o", color="black")
        top.set_aspect("equal", adjustable="datalim")
        top.invert_xaxis()  # seen from above (Y towards the viewer), +X is to the left when +Z is up
        top.set_title(f"{title}\npath from above", fontsize=10)
        top.set_xlabel("X (cm)")
        top.set_ylabel("Z (cm)")
        side.set_title("root height", fontsize=10)
        side.set_xlabel("time (s)")
        side.set_ylabel("Y (cm)")
        for axis in (top, side):
            axis.grid(True, alpha=0.3)
        top.legend(fontsize=8)
    figure.tight_layout()
    save_figure(figure, out)
    plt.close(figure)
    return pathlib.Path(out)
