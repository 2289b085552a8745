"""Root motion for game engines: the body's travel on a root bone on the ground, and back.

Unity's and Unreal's root motion read the character's travel from a bone at the top of the
hierarchy that stays on the ground: its translation is the hips' projected onto the floor
(Y = 0) and its rotation the body's facing (a turn about Y), with the hips moving relative
to it. :func:`to_root_motion` puts a clip's travel there; every joint stays where it was in
the world. :func:`to_in_place` is the inverse engines and Mixamo call "in place": the
travel on the ground removed, the facing and every height kept, so the hips stay above the
point where they started.

The facing is the hips' (up x (right hip - left hip), as the network reads it), through a
Gaussian of ``FACING_SMOOTHING_S`` so that the pelvis's sway in each step stays on the hips
rather than turning the whole character back and forth. The bone's path is likewise the
hips' on the ground through a low-pass below ``PATH_CUTOFF_HZ``, as engines' root motion
extraction filters it: the gait's side-to-side sway (one cycle a stride, about 1 Hz) stays on
the hips instead of wobbling the engine's capsule; turns and starts are kept. ``keep_sway``
puts the hips' whole ground position on the bone.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..features.contacts import leg_chains
from ..features.bodyparts import heading_of
from ..kinematics import quaternions as quat
from ..motion import Motion

FACING_SMOOTHING_S = 0.25
PATH_CUTOFF_HZ = 0.4  # the bone's path: a stride's 0.8-1 Hz sway kept to 5 % or less, a 12 s circle's radius to 99.8 %
SWAY_BAND_HZ = 0.5  # lateral_sway measures the oscillation faster than this


def to_root_motion(motion: Motion, name: str = "root", joint: int | None = None, keep_sway: bool = False) -> Motion:
    """``motion`` with the travel of its ``joint`` (default: the root, the hips) on a root
    bone ``name``: the joint's parent if it is called so and is the top of the hierarchy
    (Bandai-Namco's ``joint_Root``, Unreal's ``root``), else a new joint above the hips. The
    world positions of every joint are unchanged; the bone's path is smoothed unless
    ``keep_sway`` (see the module's docstring)."""
    joint = motion.root if joint is None else joint
    parent = int(motion.parents[joint])
    if parent >= 0 and (motion.joint_names[parent] != name or motion.parents[parent] >= 0):
        raise InputError(f"the hips ({motion.joint_names[joint]}) hang from {motion.joint_names[parent]}: a root bone must be "
                         f"their parent at the top of the hierarchy; name it with --root-bone {motion.joint_names[parent]}", motion.name or None)
    if parent < 0 and name in motion.joint_names:
        where = "is the hips themselves" if motion.joint_names.index(name) == joint else "is not above the hips"
        raise InputError(f"the clip's joint {name!r} {where}: name the root bone otherwise (--root-bone NAME)", motion.name or None)
    rotations, positions = motion.forward_kinematics([joint])
    hips_rotation, hips_position = rotations[:, 0], positions[:, 0]
    bone_rotation, bone_position = root_bone_path(motion, joint, keep_sway)
    local_rotation = quat.multiply(quat.conjugate(bone_rotation), hips_rotation)
    local_position = quat.rotate(quat.conjugate(bone_rotation), hips_position - bone_position)
    if parent < 0:
        motion = _with_bone_above(motion, joint, name)
        joint, parent = joint + 1, 0
    rotations = motion.rotations.copy()
    rotations[:, parent], rotations[:, joint] = bone_rotation, local_rotation
    motion = _with_translation(motion.replace(rotations=rotations), parent, bone_position)
    return _with_translation(motion, joint, local_position)


def root_bone_path(motion: Motion, joint: int | None = None, keep_sway: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(T, 4) the root bone's rotation, the body's facing about Y, and (T, 3) its position
    on the ground under the ``joint`` (default: the root), in the world (see the module's docstring)."""
    joint = motion.root if joint is None else joint
    _, positions = motion.forward_kinematics([joint])
    bone_position = positions[:, 0] * [1.0, 0.0, 1.0]
    if not keep_sway:
        bone_position = smoothed_path(bone_position, motion.fps)
    return quat.about_axis("Y", facing(motion)), bone_position


def to_in_place(motion: Motion, name: str | None = None) -> Motion:
    """``motion`` without its travel on the ground: the root bone ``name``'s translation, or
    without one the root's, held where it starts on the ground plane. Facing and heights
    are kept."""
    if name is not None and name not in motion.joint_names:
        raise InputError(f"no root bone {name!r} in the clip", motion.name or None)
    joint = motion.root if name is None else motion.joint_names.index(name)
    translation = _translation(motion, joint).copy()
    translation[:, [0, 2]] = translation[:1, [0, 2]]
    return _with_translation(motion, joint, translation)


def smoothed_path(path: np.ndarray, fps: float, cutoff_hz: float = PATH_CUTOFF_HZ, order: int = 2) -> np.ndarray:
    """(T, 3) ``path`` through a zero-phase Butterworth low-pass (forwards and backwards, the
    ends padded by point reflection, so a steady travel comes out as it went in): flat below
    the cutoff, so a turn keeps its radius, where a Gaussian as strong would cut inside it."""
    from scipy.signal import butter, filtfilt

    path = np.asarray(path, dtype=float)
    if len(path) < 4 or cutoff_hz >= fps / 2:
        return path.copy()
    b, a = butter(order, cutoff_hz, fs=fps)
    return filtfilt(b, a, path, axis=0, padtype="odd", padlen=min(3 * max(len(a), len(b)) * 10, len(path) - 1))


def lateral_sway(path: np.ndarray, fps: float) -> float:
    """RMS (cm) of ``path``'s (T, 3) side-to-side oscillation on the ground faster than
    ``SWAY_BAND_HZ`` (a gait's, one cycle a stride), across its direction of travel, a second
    at each end left out: the sway of the hips, or what is left of it on a root bone."""
    ground = np.asarray(path, dtype=float) * [1.0, 0.0, 1.0]
    reference = smoothed_path(ground, fps, SWAY_BAND_HZ, order=4)
    direction = np.gradient(reference, axis=0)
    across = np.stack([direction[:, 2], np.zeros(len(direction)), -direction[:, 0]], axis=1)
    length = np.linalg.norm(across, axis=1)
    inside = np.zeros(len(ground), dtype=bool)  # a second at each end left out, where the reference's own padding shows
    edge = int(fps) if len(ground) > 3 * fps else 0
    inside[edge:len(ground) - edge] = True
    moving = (length > 1e-6) & inside
    side = ((ground - reference) * across).sum(axis=1)[moving] / length[moving]
    return float(np.sqrt(np.mean(side ** 2))) if side.size else 0.0


def _translation(motion: Motion, joint: int) -> np.ndarray:
    """(T, 3) the joint's translation in its parent's frame."""
    if joint == motion.root:
        return motion.root_positions
    return np.broadcast_to(motion.offsets, (motion.num_frames, motion.num_joints, 3))[:, joint]


def _with_translation(motion: Motion, joint: int, translation: np.ndarray) -> Motion:
    """The clip with the joint's translation (T, 3): the root's positions, which keep the
    file's own layout (an AMC writes back), or its offsets per frame, which need a new one."""
    if joint == motion.root:
        return motion.replace(root_positions=np.array(translation))
    offsets = np.array(np.broadcast_to(motion.offsets, (motion.num_frames, motion.num_joints, 3)))
    offsets[:, joint] = translation
    return motion.replace(offsets=offsets, source=None)


def facing(motion: Motion) -> np.ndarray:
    """(T,) the body's facing about +Y, radians, from its hip joints (see the module's docstring)."""
    subtree, names, parents = motion.skeleton_below_root()
    try:
        legs = leg_chains(names, parents)
    except ValueError as error:
        raise InputError(f"cannot tell which way the body faces: {error}", motion.name or None) from None
    _, hips = motion.forward_kinematics([subtree[legs["left"][1]], subtree[legs["right"][1]]])
    angle = np.unwrap(heading_of(hips[:, 0], hips[:, 1]))
    from scipy.ndimage import gaussian_filter1d  # here: scipy's import is half of `in-place`'s start-up

    return gaussian_filter1d(angle, FACING_SMOOTHING_S * motion.fps, mode="nearest")


def _with_bone_above(motion: Motion, top: int, name: str) -> Motion:
    """The clip with a new joint ``name`` at index 0, the parent of ``top`` (the hierarchy's top)."""
    if not name or any(c.isspace() or c in "{}" for c in name):  # a file others would read with another name, or not at all
        raise InputError(f"a root bone must be named without spaces or braces, got {name!r}", motion.name or None)
    parents = np.concatenate([[-1], np.where(motion.parents < 0, 0, motion.parents + 1)])
    offsets = motion.offsets
    zero = np.zeros((*offsets.shape[:-2], 1, 3))
    rotations = np.concatenate([quat.identity((motion.num_frames, 1)), motion.rotations], axis=1)
    return motion.replace(joint_names=[name, *motion.joint_names], parents=parents, offsets=np.concatenate([zero, offsets], axis=-2),
                          rotations=rotations, root=motion.root + 1, source=None)
