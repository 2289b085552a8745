"""A clip's features on another skeleton: how capture from any rig trains, scores and is
estimated by one model.

A model that reads joint positions only (the ``heading`` representation) needs, for each
of its own joints, a position on the clip's body: :func:`.skeletons.match_joints` gives it
by the body's structure, and the features are computed from those positions (the local
rotations, which such a model does not read, are left at identity).
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any, Mapping

import numpy as np

from ..errors import InputError
from ..kinematics import quaternions as quat
from ..formats.bvh import end_site_offsets
from ..motion import Motion
from .bodyparts import PARTS, has_words
from .paper import features_from_kinematics
from .skeletons import JointMapError, JointMatch, load_joint_map, match_joints, rest_positions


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


def reads_positions_only(estimator: Any) -> bool:
    """Whether the estimator reads joint positions only (and knows its rig's bone lengths),
    so that a clip on another rig can be put onto its skeleton."""
    representation = estimator.representation
    return representation is not None and not representation.uses_rotations and bool(estimator.bone_lengths)


def rig_of(estimator: Any) -> Rig | None:
    """The rig clips are put onto for ``estimator``: its own for a positions-only model, None
    (every clip on the model's own skeleton) for one that reads rotations, or a baseline."""
    return Rig.of(estimator) if reads_positions_only(estimator) else None


def match_to_rig(motion: Motion, rig: Any, joint_map: Mapping[str, str] | str | os.PathLike | None = None) -> tuple[JointMatch, int]:
    """The clip's :class:`~.skeletons.JointMatch` onto ``rig`` (a :class:`Rig`, or anything
    with its ``joint_names``, ``parents`` and ``bone_lengths``: a trained estimator), and the
    clip joint the rig's root (its hips) sits at. ``joint_map``: a mapping or a file
    (:func:`~.skeletons.load_joint_map`). An InputError says what cannot be matched."""
    if isinstance(joint_map, (str, os.PathLike)):
        joint_map = load_joint_map(joint_map)
    subtree, names, parents = motion.skeleton_below_root()
    offsets = motion.rest_offsets()[subtree]
    parents = [int(p) for p in parents]
    tips = toe_tips(motion)
    position = {int(joint): i for i, joint in enumerate(subtree)}
    names = names + [f"{motion.joint_names[foot]}_end" for foot in tips]
    parents = parents + [position[foot] for foot in tips]
    offsets = np.concatenate([offsets, np.reshape(list(tips.values()), (-1, 3))])
    try:
        match = match_joints(rig.joint_names, rig.parents, np.asarray(rig.bone_lengths),
                             names, parents, np.linalg.norm(offsets, axis=-1), rest_positions(offsets, parents), joint_map)
    except JointMapError as error:
        raise InputError(str(error), motion.name or "clip") from None
    except ValueError as error:
        raise InputError(f"skeleton is not the model's and cannot be matched to it: {error}; "
                         "name its joints in a joint map (--joint-map FILE)", motion.name or "clip") from None
    _refuse_all_fours(names, parents, rest_positions(offsets, parents), joint_map, motion.name or "clip")
    return dataclasses.replace(match, ends=tips), int(subtree[match.first[0]])


UPRIGHT_DEGREES = 45.0  # a biped's shoulders stand within this of straight above its hips, over its feet


def _refuse_all_fours(names: list[str], parents: list[int], positions: np.ndarray, joint_map, where: str) -> None:
    """A rig whose chest is not above its hips in the rest pose, the legs telling which way is
    down (a fox: the "arms" are its front legs, the spine level) is not a biped: its root
    would be estimated as if it walked upright (Godot's Fox got 12 m of travel)."""
    from .skeletons import read_body

    try:
        body = read_body(names, parents, positions, joint_map)
    except ValueError:
        return
    arms = [body.chains[f"arm_{side}"][0] for side in ("left", "right") if f"arm_{side}" in body.chains]
    legs = [body.chains[f"leg_{side}"][-1] for side in ("left", "right") if f"leg_{side}" in body.chains]
    spine = body.chains.get("spine")
    top = arms[0] if arms else (spine[-1] if spine else None)
    if top is None or len(legs) < 2:
        return
    hips = positions[body.parts["hips"]]
    up, chest = hips - positions[legs].mean(axis=0), positions[top] - hips
    if np.linalg.norm(up) < 1e-6 or np.linalg.norm(chest) < 1e-6:
        return
    angle = np.degrees(np.arccos(np.clip(up @ chest / np.linalg.norm(up) / np.linalg.norm(chest), -1.0, 1.0)))
    if angle > UPRIGHT_DEGREES:
        raise InputError(f"not a biped: in its rest pose the chest ({names[top]}) is {angle:.0f} degrees off straight above the "
                         f"hips ({names[body.parts['hips']]}) over the feet, as on all fours; the root is estimated only for "
                         "people on two legs", where)


def matched_features(motion: Motion, match: JointMatch, joints: int) -> np.ndarray:
    """The paper's features (T, C) of ``motion``'s frames on the ``joints`` joints of the rig
    ``match`` puts them on (local rotations left at identity: a positions-only model reads none)."""
    return _matched(motion, match, joints)[0]


def rig_features(motion: Motion, rig: Any, joint_map=None) -> tuple[np.ndarray, np.ndarray]:
    """The paper's features (T, C) of ``motion`` on ``rig``'s joints (see :func:`match_to_rig`),
    and the world positions (T, 3) of the clip point the rig's root sits at: the trajectory
    those features are the body around."""
    return _matched(motion, match_to_rig(motion, rig, joint_map)[0], len(rig.joint_names))


def toe_tips(motion: Motion) -> dict[int, np.ndarray]:
    """Foot joint -> where its toes end (an offset in its frame), for each leg of ``motion``
    that ends at a foot with no toe joint but with a BVH End Site (CMU's Daz rig): the match
    then puts the model's toes there and not on the ankle, which stands 5 cm higher and
    points nowhere. Empty for every other rig."""
    below = motion.descendants()
    has_children = np.zeros(motion.num_joints, dtype=bool)
    has_children[motion.parents[motion.parents >= 0]] = True
    ankle_words = tuple(w for group in PARTS["foot"] for w in group)
    return {joint: offset for joint, offset in end_site_offsets(motion).items()
            if joint in below and not has_children[joint] and has_words(motion.joint_names[joint], ankle_words)
            and not has_words(motion.joint_names[joint], PARTS["toe"][0])}


def _matched(motion: Motion, match: JointMatch, joints: int) -> tuple[np.ndarray, np.ndarray]:
    rotations, positions = motion.forward_kinematics()
    points = [positions[:, motion.descendants()]]
    if match.ends:  # after the clip's joints, as the match counts them
        holders = list(match.ends)
        points.append(positions[:, holders] + quat.rotate(rotations[:, holders], np.stack(list(match.ends.values()))))
    positions = match.apply(np.concatenate(points, axis=1))
    return features_from_kinematics(quat.identity((len(positions), joints)), positions), positions[:, 0]
