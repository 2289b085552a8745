"""Foot contact, defined once: for the training labels and loss, the metrics, foot planting
and the plots alike, on numpy arrays or torch tensors.

A foot point is planted from frame t to t+1 when it moves slower than ``CONTACT_SPEED``
leg lengths per second and sits within ``CONTACT_HEIGHT`` leg lengths of its floor, the
lowest that point gets within ``FLOOR_REACH_S`` seconds (so a jump's flight is measured
from the floor it left, and a staircase has a floor per step). Speeds in leg lengths per
second and heights in leg lengths mean the same at 30, 60 or 120 fps and on a child or a
giant; on the Bandai-Namco rig (80 cm from hip to ankle) they are 20 cm/s and 10 cm, the
rule rootmotion used before in cm (between HuMoR's 15 cm/s and GVHMR's 25 cm/s).

The leg length is the hip-to-ankle length along the leg (thigh and shin), averaged over
both legs and the frames of a window.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..kinematics.quaternions import _xp

CONTACT_SPEED = 0.25  # leg lengths per second
CONTACT_HEIGHT = 0.125  # leg lengths above the point's floor
FLOOR_REACH_S = 1.0  # the floor under a frame: the lowest within this many seconds either side


def _is_torch(array: Any) -> bool:
    return _xp(array) is not np


def leg_chains(joint_names: list[str], parents: list[int] | np.ndarray) -> dict[str, list[int]]:
    """Each leg as joint indices: the hips, then from the top of the thigh down to the ankle
    (the first foot joint where no ankle is named), read by :func:`.skeletons.read_body`."""
    from .paper import foot_joints
    from .skeletons import read_body

    parents = [int(p) for p in parents]
    feet = set(foot_joints(joint_names))
    body = read_body(joint_names, parents)
    legs: dict[str, list[int]] = {}
    for side in ("left", "right"):
        chain = body.chains.get(f"leg_{side}")
        if chain is None:
            continue
        foot = body.parts.get(f"{side}_foot", next((j for j in chain[1:] if j in feet), chain[-1]))
        top = body.parts.get(f"{side}_thigh", chain[1])
        legs[side] = [body.parts["hips"], *chain[chain.index(top): chain.index(foot) + 1]]
    if set(legs) != {"left", "right"}:
        raise ValueError(f"cannot find a left and a right leg (root child down to a foot) in {', '.join(joint_names)}")
    return legs


def leg_length(relative, legs: dict[str, list[int]], mask=None):
    """(W,) hip-to-ankle length of windows of root-relative joint positions (W, N, J-1, 3),
    the root left out as in the features (:func:`.paper.split_features`), averaged over both
    legs and the valid frames of ``mask`` (W, N). ``legs`` from :func:`leg_chains`."""
    torch_arrays = _is_torch(relative)
    norm = (lambda v: v.norm(dim=-1)) if torch_arrays else (lambda v: np.linalg.norm(v, axis=-1))
    lengths = []
    for chain in legs.values():
        below = [j - 1 for j in chain[1:]]  # from the hip down, into the root-less positions
        lengths.append(norm(relative[..., below[1:], :] - relative[..., below[:-1], :]).sum(-1))
    length = sum(lengths) / len(lengths)  # (W, N)
    weight = (length * 0 + 1) if mask is None else mask * 1.0
    total = (length * weight).sum(-1) / ((weight.sum(-1) + 1e-9) if not torch_arrays else weight.sum(-1).clamp_min(1e-9))
    return total.clamp_min(1e-3) if torch_arrays else np.maximum(total, 1e-3)


def floor_under(heights, fps: float, mask=None):
    """(W, N, F) the floor under each foot point: its lowest height within ``FLOOR_REACH_S``
    seconds (valid frames of ``mask`` (W, N) only)."""
    reach = max(int(round(FLOOR_REACH_S * fps)), 1)
    if _is_torch(heights):
        import torch.nn.functional as F

        raised = heights if mask is None else heights.masked_fill(~mask[..., None], math.inf)
        flat = raised.permute(0, 2, 1).reshape(-1, 1, heights.shape[1])
        floor = -F.max_pool1d(-flat, 2 * reach + 1, stride=1, padding=reach)
        return floor.reshape(heights.shape[0], heights.shape[2], -1).permute(0, 2, 1)
    from scipy.ndimage import minimum_filter1d

    raised = heights if mask is None else np.where(mask[..., None], heights, np.inf)
    return minimum_filter1d(raised, size=2 * reach + 1, axis=1, mode="nearest")


def _speed_and_low(feet, fps: float, leg: Any, mask):
    """Each point's speed from t to t+1 in leg lengths per second, and whether it sits in
    the height band above its floor at t: (W, N-1, F) each."""
    torch_arrays = _is_torch(feet)
    leg = leg if not isinstance(leg, (int, float)) else (feet[..., 0, 0, 0] * 0 + leg)
    leg = leg[:, None, None]
    step = feet[:, 1:] - feet[:, :-1]
    speed = (step.norm(dim=-1) if torch_arrays else np.linalg.norm(step, axis=-1)) * fps / leg
    floor = floor_under(feet[..., 1], fps, mask)
    low = feet[:, :-1, :, 1] <= floor[:, :-1] + CONTACT_HEIGHT * leg
    if mask is not None:
        low = low & (mask[:, 1:] & mask[:, :-1])[..., None]
    return speed, low


def foot_contacts(feet, fps: float, leg: Any, mask=None):
    """(W, N-1, F) True where foot point f is planted from frame t to t+1. ``feet`` (W, N, F, 3)
    are world positions; ``leg`` the leg length (W,) or a number, in the same units."""
    speed, low = _speed_and_low(feet, fps, leg, mask)
    return (speed < CONTACT_SPEED) & low


def contact_weights(feet, fps: float, leg: Any, mask=None):
    """(W, N-1, F) in [0, 1]: the soft form of :func:`foot_contacts` foot planting uses, 1 for a
    point at rest falling linearly to 0 at ``CONTACT_SPEED``, 0 above the height band."""
    speed, low = _speed_and_low(feet, fps, leg, mask)
    ramp = 1.0 - speed / CONTACT_SPEED
    return (ramp.clamp(0.0, 1.0) if _is_torch(ramp) else np.clip(ramp, 0.0, 1.0)) * low


CUES_PER_POINT = 9


def contact_cues(feet: np.ndarray, leg, fps: float) -> np.ndarray:
    """(..., T, F * ``CUES_PER_POINT``) float32: what :class:`rootmotion.models.footcontacts.FootContacts`
    reads of the foot points ``feet`` (..., T, F, 3) relative to the root (the left foot's
    first, then the right's in the same order), given the leg length ``leg`` (a number or
    (...,)) and the rate. Per point: its height, its height above the lowest point, its
    velocity and horizontal speed, and its velocity against the other foot's same point, in
    legs and legs per second, so that they mean the same on any body and at any rate."""
    leg = np.asarray(leg, dtype=np.float64)[..., None, None, None]
    relative = feet / leg
    velocity = np.gradient(relative, axis=-3) * fps if feet.shape[-3] > 1 else np.zeros_like(relative)
    above_lowest = relative[..., 1] - relative[..., 1].min(axis=-1, keepdims=True)
    points = feet.shape[-2]
    other = (np.arange(points) + points // 2) % points  # the other foot's same point: left heel against right heel
    cues = [relative[..., 1:2], above_lowest[..., None], velocity, np.linalg.norm(velocity[..., [0, 2]], axis=-1)[..., None],
            velocity - velocity[..., other, :]]
    return np.concatenate(cues, axis=-1).reshape(*feet.shape[:-2], -1).astype(np.float32)


TIE_CM = 1e-3  # foot points this close in height stand level: the first of them is the stance point


ANKLE_ENDED_GAP = 0.01  # legs: foot points closer than this (the median over frames) are one point


def feet_end_at_ankles(feet: np.ndarray, leg: float) -> bool:
    """Whether the foot points ``feet`` (T, F, 3) of a clip put on a model's rig coincide in
    pairs: a rig without toe joints (CMU's Daz rig), whose toes were matched onto its ankles,
    so that its lowest foot point, the ankle, stands well above the floor where a toe would
    touch it (docs/measurements.md, "The floor of a rig without toes")."""
    feet = np.asarray(feet)[:: max(len(feet) // 2000, 1)]
    if feet.shape[1] < 2 or not len(feet):
        return False
    gaps = np.linalg.norm(feet[:, :, None] - feet[:, None, :], axis=-1)
    gaps[:, np.arange(feet.shape[1]), np.arange(feet.shape[1])] = np.inf
    return float(np.median(gaps.min(axis=(1, 2)))) < ANKLE_ENDED_GAP * leg


def stance_points(feet):
    """(..., T-1) the stance point of each step t -> t+1 among the foot points ``feet``
    (..., T, F, 3; relative to the root or in the world, in cm): the lowest over both frames,
    so that a foot lifting off or landing loses the tie to the one that stays down (the
    stance-foot solver's choice, and the kinematic baseline's). Points level to ``TIE_CM``
    go to the first of them, so that a file's last digits do not flip the stance between a
    heel and a toe that stand exactly level (keyframed or synthetic feet), which the learned
    fusion's features would see (its share moved by up to 0.6 on such a walk)."""
    xp = _xp(feet)
    return xp.round((feet[..., :-1, :, 1] + feet[..., 1:, :, 1]) / TIE_CM).argmin(-1)


def contact_labels(feet, fps: float, leg: Any, mask=None):
    """(W, N, F) 1.0 where foot point f is planted from frame t to t+1 (:func:`foot_contacts`;
    the last frame takes the one before): the targets of a network's contact outputs."""
    planted = foot_contacts(feet, fps, leg, mask) * 1.0
    if _is_torch(planted):
        import torch

        return torch.cat([planted, planted[:, -1:]], dim=1)
    return np.concatenate([planted, planted[:, -1:]], axis=1)
