"""Fitting a trained model's travel calibration (:mod:`rootmotion.estimation.travel`), after
its fusion: ours. A grid of the gain's two numbers, each scored by the whole-clip MSE it gives
on every ``data`` set, relative to the set's MSE without it, every set alike; on validation
capture unlike the network's training, where it travels short, and like it,
where it does not, so that the gain is what both can bear."""

from __future__ import annotations

import itertools
import pathlib

import numpy as np

from ..datasets import resolve
from ..evaluation.evaluate import evaluate
from ..evaluation.generalisation import windows_for

SLOPES = (0.05, 0.1, 0.15, 0.2, 0.25)  # gain per leg/s of the network's speed
LARGEST = (1.1, 1.2, 1.3, 1.4)  # the gain's ceiling


def fit_travel_gain(estimator, data: list[str], split: str = "val", slopes=SLOPES, largest=LARGEST,
                    report=print) -> dict | None:
    """The ``{"slope", "largest", "fitted_on"}`` of the grid with the lowest mean relative MSE
    over the ``data`` sets' ``split`` (whole clips, the estimate's defaults), or None where no
    setting beats none; each setting's scores passed to ``report``."""
    sets = {spec: windows_for(resolve([spec], split), estimator) for spec in data}
    before = estimator.travel_gain
    try:
        estimator.travel_gain = None
        plain = {spec: evaluate(estimator, windows, whole_clips=True)["overall"]["mse_cm2"] for spec, windows in sets.items()}
        report("without: " + ", ".join(f"{pathlib.Path(spec).name} {mse:.2f}" for spec, mse in plain.items()))
        best, best_score = None, 1.0
        for slope, ceiling in itertools.product(slopes, largest):
            estimator.travel_gain = {"slope": float(slope), "largest": float(ceiling)}
            scores = {spec: evaluate(estimator, windows, whole_clips=True)["overall"]["mse_cm2"] for spec, windows in sets.items()}
            score = float(np.mean([scores[spec] / max(plain[spec], 1e-12) for spec in sets]))
            report(f"slope {slope:g}, largest {ceiling:g}: " + ", ".join(f"{pathlib.Path(spec).name} {mse:.2f}" for spec, mse in scores.items())
                   + f" (mean {score:.3f} of without)")
            if score < best_score:
                best, best_score = dict(estimator.travel_gain), score
    finally:
        estimator.travel_gain = before
    if best is not None:
        best["fitted_on"] = [f"{pathlib.Path(spec).name} {split}" for spec in data]
    return best
