"""Feet that stay where they are put: the network's root path fused with the stance foot.

A network's root path is right on average but lets planted feet drift a little each frame,
and on capture it never saw (other studios and rigs) by a lot; the stance-foot solver holds
a planted foot exactly and is lost whenever no foot is down (runs, jumps). A model with
contact outputs reads from the pose which foot point is down, so the two are fused where
they say so (:func:`plant_on_contacts`): the TransPose/WHAM way; how much of each step is
the stance foot's comes from the model's learned fusion where it has one
(:func:`step_features`, :mod:`rootmotion.models.blend`), else from the stance point's contact
probability (:func:`stance_confidence`). A model without them plants
the points its own path shows low and slow (:func:`plant_feet`), which cannot see a
contact where the path itself is off.

The rule's measurements (the earlier default on the validation split, whole-clip estimates
with a one-frame smoothing): MSE 8.55 -> 8.21 cm², foot sliding 0.122 -> 0.089 cm/frame;
ramps ending at 30 or 40 cm/s, a full hold below 10 cm/s, a stance kept while under 50
cm/s, the single most planted point and two passes each cost more MSE than they saved.
"""

from __future__ import annotations

import numpy as np

from ..features.contacts import contact_weights, floor_under, stance_points


def stand_on_floor(roots: np.ndarray, feet: np.ndarray, fps: float, floor: float) -> np.ndarray:
    """Root positions (T, 3) raised or lowered as a whole so that the foot points ``feet``
    (T, F, 3, relative to the root) stand at height ``floor``: where a rig's joints sit
    above its soles is a convention of the rig, which joint rotations cannot tell (the
    default model's training rig stands with its ankles at about 12 cm, toes at 4 cm)."""
    heights = (roots[:, None, 1] + feet[..., 1])[None]
    standing = np.median(floor_under(heights, fps)[0].min(axis=-1))
    return roots + [0.0, floor - standing, 0.0]


CONFIDENCE_RAMP = (0.45, 0.85)  # contact probabilities: no planting up to the first, full from the second


def contact_confidence(probabilities: np.ndarray) -> np.ndarray:
    """A network's contact probabilities as planting weights: none up to 0.45, full from
    0.85, linear between (TransPose clamps its contact blend to 0.5-0.9 the same way).

    The ramp's ends: ``docs/measurements.md``, "Notes moved from the code"."""
    low, high = CONFIDENCE_RAMP
    return np.clip((probabilities - low) / (high - low), 0.0, 1.0)


def plant_feet(roots: np.ndarray, feet: np.ndarray, fps: float, leg: float) -> np.ndarray:
    """Root positions (T, 3) with the feet the estimate itself shows low and slow held
    (:func:`~rootmotion.features.contacts.contact_weights`), from the estimate ``roots``
    (T, 3), the foot points relative to the root ``feet`` (T, F, 3) and the leg length: for
    a model without contact outputs. Heights are kept."""
    if len(roots) < 2:
        return roots
    world = roots[:, None, :] + feet
    steps = np.diff(world, axis=0)  # (T-1, F, 3)
    weights = contact_weights(world[None], fps, leg)[0]  # (T-1, F)
    correction = -(weights[..., None] * steps[..., [0, 2]]).sum(axis=1) / np.maximum(weights.sum(axis=1), 1.0)[:, None]
    planted = roots.copy()
    planted[1:, [0, 2]] = roots[0, [0, 2]] + np.cumsum(np.diff(roots[:, [0, 2]], axis=0) + correction, axis=0)
    return planted


def stance_steps(feet: np.ndarray, stance: np.ndarray) -> np.ndarray:
    """(T-1, 3) the root's step t -> t+1 that holds the stance point ``stance`` (T-1,) of the
    foot points ``feet`` (T, F, 3, relative to the root) still: the opposite of its motion."""
    steps_at = np.arange(len(stance))
    return -(feet[steps_at + 1, stance] - feet[steps_at, stance])


def stance_confidence(feet: np.ndarray, contacts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The stance point of each step t -> t+1 (:func:`stance_points`) and how surely it is
    planted (:func:`contact_confidence` of its probability), each (T-1,)."""
    stance = stance_points(feet)
    return stance, contact_confidence(contacts[np.arange(len(stance)), stance])


STEP_CONTEXT_S = 0.15  # the step features' context: means, minima and maxima over this many seconds either side
STEP_FEATURES = 19


def step_features(roots: np.ndarray, feet: np.ndarray, fps: float, contacts: np.ndarray, leg: float,
                  stance: np.ndarray | None = None) -> np.ndarray:
    """(T-1, ``STEP_FEATURES``) what the learned fusion (:class:`~rootmotion.models.blend.StepBlend`)
    reads of each step t -> t+1, from the network's path ``roots`` (T, 3), the foot points
    ``feet`` (T, F, 3, relative to the root; two per foot, the left foot's first), their
    contact probabilities ``contacts`` (T, F) and the leg length (``stance``: their
    :func:`stance_points`, where the caller has them): lengths in legs and speeds in legs
    per second, so that they mean the same on any body and at any rate.

    Per step: the stance point's probability, its foot's other point's, the other foot's
    highest; how far the other foot's lowest point is above the stance point; the stance
    point's speed under the root and its vertical speed; how fast the two feet move apart;
    how far the stance foot's step and the network's disagree; the network's speed; whether
    the stance point changed. Then means of five of them, minima of two and maxima of two
    over ``STEP_CONTEXT_S`` either side."""
    from scipy.ndimage import maximum_filter1d, minimum_filter1d, uniform_filter1d

    steps_at = np.arange(len(roots) - 1)
    stance = stance_points(feet) if stance is None else stance
    foot_of = np.arange(feet.shape[1]) // 2
    partner = np.arange(feet.shape[1]) ^ 1  # the same foot's other point
    lows = (feet[:-1, :, 1] + feet[1:, :, 1]) / 2
    other_foot = foot_of[None, :] != foot_of[stance][:, None]
    margin = (np.where(other_foot, lows, np.inf).min(axis=1) - lows[steps_at, stance]) / leg
    held = stance_steps(feet, stance)
    network_steps = np.diff(roots, axis=0)
    per_second = fps / leg
    lowest = lambda points: points[np.arange(len(points)), points[..., 1].argmin(axis=1)]
    apart = np.diff(lowest(feet[:, 0:2]) - lowest(feet[:, 2:4]), axis=0)
    horizontal = lambda vectors: np.linalg.norm(vectors[..., [0, 2]], axis=-1)
    base = np.stack([
        contacts[steps_at, stance],
        contacts[steps_at, partner[stance]],
        np.where(other_foot, contacts[:-1], -1.0).max(axis=1),
        margin,
        horizontal(held) * per_second,
        horizontal(apart) * per_second,
        -held[:, 1] * per_second,
        horizontal(held - network_steps) * per_second,
        horizontal(network_steps) * per_second,
        np.concatenate([[0.0], (stance[1:] != stance[:-1]) * 1.0]),
    ], axis=1)
    size = 2 * max(int(round(STEP_CONTEXT_S * fps)), 1) + 1
    context = [uniform_filter1d(base[:, [0, 2, 4, 5, 7]], size, axis=0, mode="nearest"),
               minimum_filter1d(base[:, [0, 3]], size, axis=0, mode="nearest"),
               maximum_filter1d(base[:, [0, 4]], size, axis=0, mode="nearest")]
    return np.clip(np.nan_to_num(np.concatenate([base, *context], axis=1), posinf=20.0, neginf=-20.0), -20.0, 20.0)


STANDING = (0.8, 0.35)  # both feet's contact probabilities above the first, the stance point under the root slower than the second (legs/s)


def standing_still(steps: np.ndarray) -> np.ndarray:
    """(S,) which steps of the features ``steps`` (:func:`step_features`) stand still: both
    feet surely down and the stance point hardly moving under the root. The learned fusion
    gives these the stance foot's step whole, as the solver does (a standing gesture left to
    the fusion drifts a millimetre); the thresholds: ``docs/measurements.md``, "Notes moved from the code"."""
    sure, slow = STANDING
    stance_point, other_foot, stance_speed = steps[:, 0], steps[:, 2], steps[:, 4]  # as step_features lays them out
    return (stance_point > sure) & (other_foot > sure) & (stance_speed < slow)


LEVEL_REACH_S = 3.0  # the level the stance foot stands on: averaged over about this many seconds


def plant_on_contacts(roots: np.ndarray, feet: np.ndarray, fps: float, contacts: np.ndarray,
                      floor: float | None = None, stance: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Root positions (T, 3) fused from the network's path ``roots`` (T, 3) and its contact
    probabilities ``contacts`` (T, F) for the foot points ``feet`` (T, F, 3, relative to the
    root), read from the pose and not from the path (a path that is far off cannot tell
    which foot is down); ``stance``: their :func:`stance_confidence`, where the caller has it.

    Each step t -> t+1 blends the stance-foot step (the root moved opposite to the stance
    point's motion, :func:`stance_points`) with the network's step by that point's
    :func:`contact_confidence`. Heights likewise: where the stance point is down, the root
    stands on it at the level the network puts it (a Gaussian-weighted mean over
    ``LEVEL_REACH_S`` of where the network puts the confidently planted point: stairs and
    slopes followed, but also the network's errors of level on capture it never saw), and
    where no foot is down the root follows the network's height; with ``floor`` (cm; flat
    ground, the floor the model's training data stood on) the whole path is then moved, the
    feet in the air with it, so that that level is the floor.

    Why flat ground, this fusion and its gate: ``docs/measurements.md``, "Notes moved from the code".
    """
    if len(roots) < 2:
        return roots
    from scipy.ndimage import gaussian_filter1d

    stance, weight = stance_confidence(feet, contacts) if stance is None else stance  # (T-1,) each
    held = stance_steps(feet, stance)
    steps = np.diff(roots, axis=0)
    steps[:, [0, 2]] = weight[:, None] * held[:, [0, 2]] + (1.0 - weight[:, None]) * steps[:, [0, 2]]
    stance, weight = np.append(stance, stance[-1]), np.append(weight, weight[-1])  # per frame: the last keeps the last step's
    point = feet[np.arange(len(roots)), stance]  # (T, 3)
    fused = roots.copy()
    fused[1:, [0, 2]] = roots[0, [0, 2]] + np.cumsum(steps[:, [0, 2]], axis=0)
    planted = (weight > 0.5) * 1.0
    if planted.any():
        standing = roots[:, 1] + point[:, 1]  # where the network puts the stance point
        reach = LEVEL_REACH_S * fps
        total = gaussian_filter1d(planted, reach, mode="nearest")
        level = np.where(total > 1e-3, gaussian_filter1d(standing * planted, reach, mode="nearest") / np.maximum(total, 1e-3),
                         np.median(standing[planted > 0]))
        fused[:, 1] = weight * (level - point[:, 1]) + (1.0 - weight) * roots[:, 1]
        if floor is not None:  # the whole path moved to stand on the floor, the feet in the air with it
            fused[:, 1] += floor - level
    elif floor is not None:
        fused[:, 1] += floor - np.median(roots[:, 1] + point[:, 1])
    return fused
