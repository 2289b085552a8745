"""Estimate the root trajectory of a whole clip and put it under the clip.

The clip is resampled to the model's frame rate, its features computed, covered by
overlapping windows whose estimates are stitched (:mod:`.stitch`), and the trajectory is
resampled back onto the clip's own frames. Only the root's translation changes.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import torch

from ..errors import InputError
from ..features import HORIZONTAL, features_from_kinematics, motion_features
from ..features.skeletons import match_joints
from ..kinematics import quaternions as quat
from ..kinematics import resample, resample_arrays
from ..models.estimator import check_rest_pose, check_skeleton, load_estimator
from ..motion import Motion
from .stitch import stitch_windows

DEFAULT_MODEL = "default"


def resolve_estimator(model: Any = None, device: str = "cpu"):
    """An estimator from what a user passes: None or "default" (the shipped model), a
    checkpoint or run folder path, or an estimator object."""
    if model is None or model == DEFAULT_MODEL:
        from ..pretrained import default_model_path

        model = default_model_path()
    if isinstance(model, (str, os.PathLike)):
        return load_estimator(model, device)
    return model


def clip_features(motion: Motion, estimator) -> np.ndarray:
    """The paper's features of the clip at the estimator's frame rate, on the estimator's skeleton.

    A clip on another rig is matched joint by joint (:mod:`rootmotion.features.skeletons`)
    when the estimator sees positions only; otherwise its skeleton must be the model's.
    """
    subtree = motion.descendants()
    joints = [motion.joint_names[j] for j in subtree]
    resampled = resample(motion, estimator.fps)
    representation = getattr(estimator, "representation", None)
    offsets = motion.offsets if motion.offsets.ndim == 2 else motion.offsets.mean(axis=0)
    if joints == estimator.joint_names:
        if representation is not None and representation.uses_rotations:
            check_rest_pose(getattr(estimator, "offsets", None), offsets[subtree], joints, motion.name or "clip")
        return motion_features(resampled)[0]
    if representation is None or representation.uses_rotations or not getattr(estimator, "bone_lengths", None):
        check_skeleton(estimator.joint_names, joints, motion.name or "clip")
    position = {int(j): i for i, j in enumerate(subtree)}
    parents = [position.get(int(motion.parents[j]), -1) for j in subtree]
    try:
        match = match_joints(estimator.joint_names, estimator.parents, np.asarray(estimator.bone_lengths),
                             joints, parents, np.linalg.norm(offsets[subtree], axis=-1))
    except ValueError as error:
        raise InputError(f"skeleton is not the model's and cannot be matched to it: {error}", motion.name or "clip") from None
    positions = match.apply(resampled.global_positions()[:, subtree])
    rotations = quat.identity((len(positions), len(estimator.joint_names)))  # unused by the model
    return features_from_kinematics(rotations, positions)


def root_trajectory(motion: Motion, estimator, hop: int | None = None, batch_size: int = 64) -> np.ndarray:
    """The estimated world root positions (T, 3) in cm on the clip's own frames."""
    features = clip_features(motion, estimator)
    length = estimator.window
    hop = hop or max(length // 2, 1)
    if length > 1 and not 0 < hop < length:
        raise InputError(f"the hop between windows must be between 1 and {length - 1} frames, got {hop}")

    @torch.no_grad()
    def predict(windows: np.ndarray, masks: np.ndarray) -> np.ndarray:
        return estimator(torch.from_numpy(windows.astype(np.float32)), torch.from_numpy(masks)).double().numpy()

    roots = stitch_windows(predict, features, length, hop, batch_size)
    if len(roots) != motion.num_frames or estimator.fps != motion.fps:
        identity = quat.identity((len(roots), 1))
        _, roots = resample_arrays(identity, roots, estimator.fps, motion.fps, motion.num_frames)
    return roots


def estimate(
    motion: Motion,
    model: Any = None,
    keep_start: bool = True,
    keep_height: bool = False,
    hop: int | None = None,
    batch_size: int = 64,
) -> Motion:
    """The clip with an estimated root trajectory.

    ``keep_start`` places the estimate where the clip's root started (on the ground
    plane); otherwise it starts above the origin. ``keep_height`` keeps the clip's own root
    height and estimates only the horizontal path. ``model`` is None (the shipped default),
    a checkpoint or run folder, or a loaded estimator.
    """
    if motion.num_frames == 0:
        raise InputError("the clip has no frames", motion.name or None)
    estimator = resolve_estimator(model)
    roots = root_trajectory(motion, estimator, hop, batch_size)
    global_rotations, global_positions = motion.forward_kinematics()
    original = global_positions[:, motion.root]
    roots[:, HORIZONTAL] -= roots[0, HORIZONTAL]
    if keep_start:
        roots[:, HORIZONTAL] += original[0, HORIZONTAL]
    if keep_height:
        roots[:, 1] = original[:, 1]
    return motion.replace(root_positions=_to_parent_frame(motion, roots, global_rotations, global_positions))


def _to_parent_frame(motion: Motion, world: np.ndarray, global_rotations, global_positions) -> np.ndarray:
    """World root positions as the root's translation in its parent's frame."""
    parent = motion.parents[motion.root]
    if parent < 0:
        return world
    inverse = quat.conjugate(global_rotations[:, parent])
    return quat.rotate(inverse, world - global_positions[:, parent])
