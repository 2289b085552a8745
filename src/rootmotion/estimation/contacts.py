"""Foot planting: the root moved so that feet the estimate puts on the ground stay there.

A network's root path is right on average but lets planted feet drift a little each frame
(the default model: 0.12 cm per frame of ground-truth contact on validation clips, three
times the capture's own 0.04). Where the estimate itself shows a foot point low and slow,
the root's horizontal step is corrected by that point's step, so the point stands still;
a point counts fully at rest and not at all from the contact speed up, with a linear ramp
between (:func:`rootmotion.features.contacts.contact_weights`), and several planted points
share the correction by their weights. This is the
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

from ..features.contacts import contact_weights, floor_under


def stand_on_floor(roots: np.ndarray, feet: np.ndarray, fps: float, floor: float) -> np.ndarray:
    """Root positions (T, 3) raised or lowered as a whole so that the foot points ``feet``
    (T, F, 3, relative to the root) stand at height ``floor``: where a rig's joints sit
    above its soles is a convention of the rig, which joint rotations cannot tell (the
    default model's training rig stands with its ankles at about 12 cm, toes at 4 cm)."""
    heights = (roots[:, None, 1] + feet[..., 1])[None]
    standing = np.median(floor_under(heights, fps)[0].min(axis=-1))
    return roots + [0.0, floor - standing, 0.0]


def contact_confidence(probabilities: np.ndarray) -> np.ndarray:
    """A network's contact probabilities as planting weights: none up to 0.5, full from 0.9,
    linear between (TransPose clamps its contact blend to 0.5-0.9 the same way)."""
    return np.clip((probabilities - 0.5) / 0.4, 0.0, 1.0)


def plant_feet(roots: np.ndarray, feet: np.ndarray, fps: float, leg: float, contacts: np.ndarray | None = None) -> np.ndarray:
    """Root positions (T, 3) with planted feet held, from the estimate ``roots`` (T, 3), the
    foot points relative to the root ``feet`` (T, F, 3) and the leg length. Heights are kept.

    ``contacts`` (T, F): a network's probability that each point is planted from frame t to
    t+1, read from the pose (:func:`contact_confidence`); without it, the points the
    estimate itself shows low and slow are held (:func:`~rootmotion.features.contacts.contact_weights`)."""
    if len(roots) < 2:
        return roots
    world = roots[:, None, :] + feet
    steps = np.diff(world, axis=0)  # (T-1, F, 3)
    weights = contact_weights(world[None], fps, leg)[0] if contacts is None else contact_confidence(contacts[:-1])  # (T-1, F)
    correction = -(weights[..., None] * steps[..., [0, 2]]).sum(axis=1) / np.maximum(weights.sum(axis=1), 1.0)[:, None]
    planted = roots.copy()
    planted[1:, [0, 2]] = roots[0, [0, 2]] + np.cumsum(np.diff(roots[:, [0, 2]], axis=0) + correction, axis=0)
    return planted
