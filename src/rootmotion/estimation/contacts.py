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


GRAVITY_CM_S2 = 981.0  # 9.81 m/s² in the motion's centimetres
LONGEST_FLIGHT_S = 1.0  # a gap without contact longer than this is not a flight (lying, crawling, hanging)


def fuse_height(roots: np.ndarray, feet: np.ndarray, fps: float, contacts: np.ndarray) -> np.ndarray:
    """Root heights from the feet the network says are down, and from gravity between them.

    Where points are planted (``contacts`` (T, F), the network's probabilities) the root
    stands on them: the height at which each point stands (its median under the estimate
    while confidently planted) minus its height below the root, blended with the estimate's
    own height by the contact confidence. Between a take-off and a landing at most
    ``LONGEST_FLIGHT_S`` apart, the root follows the parabola of free fall through both.
    """
    weights = contact_confidence(contacts)  # (T, F)
    heights = roots[:, 1].copy()
    standing = roots[:, None, 1] + feet[..., 1]  # (T, F)
    confident = weights > 0.5
    stands_at = np.array([np.median(standing[confident[:, f], f]) if confident[:, f].any() else np.nan for f in range(feet.shape[1])])
    usable = np.isfinite(stands_at)
    if not usable.any():
        return roots
    w = weights[:, usable]
    total = w.sum(axis=1)
    on_feet = (w * (stands_at[usable] - feet[:, usable, 1])).sum(axis=1) / np.maximum(total, 1e-9)
    blend = np.clip(total, 0.0, 1.0)
    heights = blend * on_feet + (1.0 - blend) * heights
    down = total > 0
    edges = np.flatnonzero(np.diff(down.astype(np.int8)))  # last frame before a change
    take_offs, landings = edges[down[edges]], edges[~down[edges]] + 1
    for take_off in take_offs:
        after = landings[landings > take_off]
        if not len(after) or after[0] > take_off + LONGEST_FLIGHT_S * fps:
            continue
        landing = int(after[0])
        span = (landing - take_off) / fps
        t = np.arange(landing - take_off + 1) / fps
        rise = (heights[landing] - heights[take_off] + 0.5 * GRAVITY_CM_S2 * span**2) / span
        heights[take_off : landing + 1] = heights[take_off] + rise * t - 0.5 * GRAVITY_CM_S2 * t**2
    fused = roots.copy()
    fused[:, 1] = heights
    return fused
