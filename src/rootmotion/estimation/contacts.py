"""Foot planting: the root moved so that feet the estimate puts on the ground stay there.

A network's root path is right on average but lets planted feet drift a little each frame
(the default model: 0.12 cm per frame of ground-truth contact on validation clips, three
times the capture's own 0.04). Where the estimate itself shows a foot point low and slow,
the root's horizontal step is corrected by that point's step, so the point stands still;
a point counts fully at rest and not at all from ``CONTACT_SPEED`` up, with a linear ramp
between, and several planted points share the correction by their weights. This is the
kinematic baseline's rule, applied only where the network already says a foot is down,
so flight phases keep the network's path.

Chosen on the validation split (whole-clip estimates of the earlier default model, then
the one-frame smoothing): MSE 8.55 -> 8.21 cm², mean horizontal error 3.09 -> 2.42 cm, foot
sliding 0.122 -> 0.089 cm/frame, jitter 136 -> 133 m/s³; for the model trained against
sliding, 6.41 -> 5.97 cm², 2.36 -> 1.78 cm, 0.090 -> 0.061 cm/frame (weight 200), and
5.047 -> 5.048 cm², 2.13 -> 1.74 cm, 0.076 -> 0.052 cm/frame (the current default, weight
500). Every variant that slid less cost more MSE (earlier default): ramps ending at 30 or
40 cm/s (0.075 / 0.066 cm/frame at 9.74 / 12.96 cm²), holding a point fully below 10 cm/s
(0.084 at 8.58), a stance that lasts while the point stays under 50 cm/s once it was under
20 (0.062 at 16.24), the single most planted point instead of the weighted mean (0.100 at
8.22), two passes (8.66). Most of what is left (55 %) comes from the 12 % of true contact
frames where the estimate moves the foot faster than 20 cm/s: a root-speed error that a
rule on the estimate cannot see.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import minimum_filter1d

from ..evaluation.metrics import CONTACT_HEIGHT, CONTACT_SPEED

FLOOR_REACH_S = 1.0  # the floor under a frame: the lowest foot point within this many seconds


def floor_under(heights: np.ndarray, fps: float) -> np.ndarray:
    """The floor under each frame (T,): the lowest of the foot points' heights (T, F) within
    ``FLOOR_REACH_S``, so that a jump's flight is measured from the floor it left."""
    reach = max(int(round(FLOOR_REACH_S * fps)), 1)
    return minimum_filter1d(heights.min(axis=1), size=2 * reach + 1, mode="nearest")


def stand_on_floor(roots: np.ndarray, feet: np.ndarray, fps: float, floor: float) -> np.ndarray:
    """Root positions (T, 3) raised or lowered as a whole so that the foot points ``feet``
    (T, F, 3, relative to the root) stand at height ``floor`` cm: where a rig's joints sit
    above its soles is a convention of the rig, which joint rotations cannot tell (the
    default model's training rig stands with its ankles at about 12 cm, toes at 4 cm)."""
    standing = np.median(floor_under(roots[:, None, 1] + feet[..., 1], fps))
    return roots + [0.0, floor - standing, 0.0]


def plant_feet(roots: np.ndarray, feet: np.ndarray, fps: float) -> np.ndarray:
    """Root positions (T, 3) in cm with planted feet held, from the estimate ``roots`` (T, 3)
    and the foot points relative to the root ``feet`` (T, F, 3). Heights are kept."""
    if len(roots) < 2:
        return roots
    world = roots[:, None, :] + feet
    steps = np.diff(world, axis=0)  # (T-1, F, 3)
    speeds = np.linalg.norm(steps, axis=-1) * fps
    floor = floor_under(world[..., 1], fps)
    low = world[:-1, :, 1] <= floor[:-1, None] + CONTACT_HEIGHT
    weights = np.clip(1.0 - speeds / CONTACT_SPEED, 0.0, 1.0) * low  # (T-1, F)
    correction = -(weights[..., None] * steps[..., [0, 2]]).sum(axis=1) / np.maximum(weights.sum(axis=1), 1.0)[:, None]
    planted = roots.copy()
    planted[1:, [0, 2]] = roots[0, [0, 2]] + np.cumsum(np.diff(roots[:, [0, 2]], axis=0) + correction, axis=0)
    return planted
