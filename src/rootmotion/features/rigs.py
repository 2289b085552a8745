"""A clip's features on another skeleton: how capture from any rig trains, scores and is
estimated by one model.

A model that reads joint positions only (the ``heading`` representation) needs, for each
of its own joints, a position on the clip's body: :func:`.skeletons.match_joints` gives it
by the body's structure, and the features are computed from those positions (the local
rotations, which such a model does not read, are left at identity).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..errors import InputError
from ..kinematics import quaternions as quat
from ..motion import Motion
from .paper import features_from_kinematics
from .skeletons import match_joints


@dataclasses.dataclass(frozen=True)
class Rig:
    """The skeleton clips are put onto: joint names (root first), parents (-1 for the root),
    bone lengths (cm, each joint's distance from its parent) and the rest offsets (cm)."""

    joint_names: list[str]
    parents: list[int]
    bone_lengths: list[float]
    offsets: list[list[float]] | None = None

    @classmethod
    def of(cls, estimator: Any) -> "Rig":
        """The skeleton a trained estimator reads."""
        return cls(list(estimator.joint_names), list(estimator.parents), list(estimator.bone_lengths), estimator.offsets)

    def description(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def rig_features(motion: Motion, rig: Rig, joint_map: dict[str, str] | None = None) -> np.ndarray:
    """The paper's features (T, C) of ``motion`` on ``rig``'s joints. An InputError when the
    clip's skeleton cannot be matched says what is missing."""
    subtree, names, parents = motion.skeleton_below_root()
    lengths = np.linalg.norm(motion.rest_offsets()[subtree], axis=-1)
    options = {} if joint_map is None else {"joint_map": joint_map}
    try:
        match = match_joints(rig.joint_names, rig.parents, np.asarray(rig.bone_lengths), names, list(parents), lengths, **options)
    except ValueError as error:
        raise InputError(f"skeleton is not the model's and cannot be matched to it: {error}", motion.name or "clip") from None
    positions = match.apply(motion.global_positions()[:, subtree])
    rotations = quat.identity((len(positions), len(rig.joint_names)))  # unread by a positions-only model
    return features_from_kinematics(rotations, positions)
