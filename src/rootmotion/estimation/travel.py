"""The network's travel calibrated to capture unlike its training (ours).

A network trained where it is nearly exact (the open model on its procedural clips) travels
short on captured locomotion unlike its training, the more so the faster the body goes
(``docs/measurements.md``, "The open model's travel").
Its horizontal steps are scaled, where they enter the fusion with the stance foot, by
``min(1 + slope * v, largest)``, ``v`` its own speed in legs per second over half a second;
the stance foot's steps, which are measured and not guessed, are left as they are. The two
numbers are a model's own, fitted on validation capture by ``rootmotion fit-travel``
(:mod:`rootmotion.training.travel`); a model without them is left alone.
"""

from __future__ import annotations

import numpy as np

SPEED_OVER_S = 0.5  # the network's speed that sets each step's gain: a moving mean over this long


def travel_gains(roots: np.ndarray, fps: float, leg: float, slope: float, largest: float) -> np.ndarray:
    """(T-1,) each step's gain of the network's path ``roots`` (T, 3): ``min(1 + slope * v,
    largest)``, ``v`` its horizontal speed in legs/s averaged over ``SPEED_OVER_S``."""
    from scipy.ndimage import uniform_filter1d

    speed = np.linalg.norm(np.diff(roots[:, [0, 2]], axis=0), axis=1) * fps / leg
    speed = uniform_filter1d(speed, max(int(round(SPEED_OVER_S * fps)), 1), mode="nearest")
    return np.minimum(1.0 + slope * speed, largest)


def calibrated_travel(roots: np.ndarray, fps: float, leg: float, slope: float, largest: float) -> np.ndarray:
    """The path ``roots`` (T, 3) with its horizontal steps scaled by :func:`travel_gains`,
    from the same start; heights as they are."""
    if len(roots) < 2:
        return roots
    steps = np.diff(roots[:, [0, 2]], axis=0) * travel_gains(roots, fps, leg, slope, largest)[:, None]
    scaled = roots.copy()
    scaled[1:, [0, 2]] = roots[0, [0, 2]] + np.cumsum(steps, axis=0)
    return scaled
