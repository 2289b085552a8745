"""Ground that is not flat (ours): the stance foot held in 3D, so that a foot planted on a
step, a box or a climbing frame keeps its height and the root rises and falls with the
feet that carry it (``--ground stance``), where flat ground puts every planted foot on
one floor and ``--ground network`` at the level the network puts it.
"""

from __future__ import annotations

import numpy as np

from .contacts import stance_steps


def held_in_3d(roots: np.ndarray, fused: np.ndarray, feet: np.ndarray, stance: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Root positions (T, 3): the fused path ``fused`` (T, 3) with its heights made by the
    same steps as its horizontal path, each step t -> t+1 the stance point's vertical step
    held (``stance``, ``weight``: (T-1,) each, as the fusion gives them) blended with the
    network's (``roots``, T, 3); the whole path then moved so that its median height is
    the fused one's (the level the floor puts it at)."""
    if len(roots) < 2:
        return fused
    held = stance_steps(feet, stance)[:, 1]
    steps = weight * held + (1.0 - weight) * np.diff(roots[:, 1])
    heights = np.concatenate([[0.0], np.cumsum(steps)])
    result = fused.copy()
    result[:, 1] = heights + np.median(fused[:, 1] - heights)
    return result
