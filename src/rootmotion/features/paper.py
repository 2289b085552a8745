"""The paper's per-frame features and targets (Kisa, Endo and Kuriyama).

Features, per frame, over the root and every joint below it (static joints above the root,
such as Bandai-Namco's ``joint_Root``, carry nothing and are left out):

- every joint's rotation quaternion (w, x, y, z): the root's global orientation, then each
  other joint's local rotation; signs made continuous in time (q and -q are one rotation);
- every non-root joint's position relative to the root, by forward kinematics, in world
  axes (translated to the root, not rotated), centimetres.

So J joints give 4J + 3(J - 1) values per frame, in that order.

Target, per window: the root's world position, its horizontal components (X, Z) relative
to the window's first frame and its height (Y) absolute, centimetres.
"""

from __future__ import annotations

import numpy as np

from ..kinematics import quaternions as quat
from ..kinematics.quaternions import Array, _like, _xp
from .bodyparts import FOOT_WORDS, has_words

HORIZONTAL = [0, 2]  # X and Z: the ground plane (Y up)


def num_features(num_joints: int) -> int:
    """4J + 3(J - 1): the feature width for a skeleton of J joints (root included)."""
    return 7 * num_joints - 3


def features_from_kinematics(rotations: Array, positions: Array) -> Array:
    """(..., 4J + 3(J-1)) features from a subtree's rotations and global positions (..., J, 4|3).

    Joint 0 is the root: ``rotations[..., 0, :]`` its global orientation, the rest local.
    """
    xp = _xp(rotations)
    relative = positions[..., 1:, :] - positions[..., :1, :]
    flat = rotations.shape[:-2]
    return xp.concatenate([rotations.reshape(*flat, -1), relative.reshape(*flat, -1)], axis=-1)


def motion_features(motion) -> tuple[np.ndarray, np.ndarray]:
    """Features (T, 4J + 3(J-1)) and root world positions (T, 3) of a :class:`~rootmotion.Motion`.

    J counts the root and the joints below it.
    """
    global_rotations, global_positions = motion.forward_kinematics()
    joints = motion.descendants()
    rotations = motion.rotations[:, joints].copy()
    rotations[:, 0] = global_rotations[:, motion.root]
    rotations = quat.make_continuous(rotations * np.where(rotations[:1, :, :1] < 0, -1.0, 1.0))
    features = features_from_kinematics(rotations, global_positions[:, joints])
    return features, global_positions[:, motion.root]


def window_targets(root_positions: Array) -> Array:
    """Root positions (..., N, 3) with X and Z made relative to each window's first frame."""
    xp = _xp(root_positions)
    first = root_positions[..., :1, :]
    offset = xp.stack([first[..., 0], xp.zeros_like(first[..., 1]), first[..., 2]], axis=-1)
    return root_positions - offset


def split_features(features: Array, num_joints: int) -> tuple[Array, Array]:
    """Rotations (..., J, 4) and root-relative positions (..., J-1, 3) back out of features."""
    rotations = features[..., : 4 * num_joints].reshape(*features.shape[:-1], num_joints, 4)
    relative = features[..., 4 * num_joints :].reshape(*features.shape[:-1], num_joints - 1, 3)
    return rotations, relative


def mirror_joints(joint_names: list[str]) -> list[int]:
    """Each joint's mirror image: the joint of the same body part on the other side (itself
    for a joint on the midline, or one whose other side the skeleton lacks)."""
    from .bodyparts import read_name

    read = [read_name(name) for name in joint_names]
    other = {"left": "right", "right": "left"}
    index = {(side, core): j for j, (side, core) in enumerate(read)}
    return [index.get((other.get(side), core), j) if side else j for j, (side, core) in enumerate(read)]


def mirror_left_right(features: Array, targets: Array, mirror: list[int], flip: Array) -> tuple[Array, Array]:
    """Features and targets of windows (B, N, ...) mirrored left for right where ``flip``
    (B,) is true: what the same motion performed by its mirror image gives (X negated, the
    sides' joints exchanged; a rotation mirrored in the YZ plane is (w, x, -y, -z)). Used
    to augment training data, in which one foot may lead more often than the other."""
    xp = _xp(features)
    joints = len(mirror)
    rotations, relative = split_features(features, joints)
    mirrored_rotations = rotations[..., mirror, :] * _like([1.0, 1.0, -1.0, -1.0], features)
    positions = relative[..., [j - 1 for j in mirror[1:]], :] * _like([-1.0, 1.0, 1.0], features)
    mirrored = features_from_kinematics(mirrored_rotations, xp.concatenate([positions[..., :1, :] * 0, positions], axis=-2))
    choose = flip[:, None, None]
    features = xp.where(choose, mirrored, features)
    targets = xp.where(choose, targets * _like([-1.0, 1.0, 1.0], targets), targets)
    return features, targets


def bone_lengths(features: np.ndarray, parents: list[int]) -> np.ndarray:
    """(J,) mean distance of every joint from its parent (0 for the root), from features."""
    joints = len(parents)
    _, relative = split_features(features, joints)
    positions = np.concatenate([np.zeros_like(relative[..., :1, :]), relative], axis=-2)
    parent = np.maximum(np.asarray(parents), 0)
    lengths = np.linalg.norm(positions - positions[..., parent, :], axis=-1).reshape(-1, joints).mean(axis=0)
    return np.where(np.asarray(parents) < 0, 0.0, lengths)


def foot_joints(joint_names: list[str]) -> list[int]:
    """Indices (into ``joint_names``, root first) of the joints that touch the ground: names
    read as a foot or toe (:data:`.bodyparts.FOOT_WORDS`: Foot_L, LeftToeBase, left_ankle,
    ltoes, Bip01 L Toe0, ball_l, ...)."""
    feet = [i for i, name in enumerate(joint_names) if has_words(name, FOOT_WORDS)]
    if not feet:
        raise ValueError(f"no foot joints (names with {', '.join(FOOT_WORDS)}) in {', '.join(joint_names)}")
    return feet


def turn_about_vertical(features: Array, targets: Array, angles: Array, num_joints: int) -> tuple[Array, Array]:
    """Features and targets of the same windows turned by ``angles`` (radians, one per window)
    about the vertical axis through each window's first root position.

    What the clip would give had it been captured facing another way: the root's global
    orientation and the root-relative positions turn, local rotations do not, and neither
    does the height. Used to augment training data, whose clips mostly face a few directions.
    """
    xp = _xp(features)
    rotations, relative = split_features(features, num_joints)
    yaw = quat.about_axis("Y", angles)  # (W, 4)
    root = quat.multiply(yaw[:, None, :], rotations[..., 0, :])
    turned_relative = quat.rotate(yaw[:, None, None, :], relative)
    flat = features.shape[:-1]
    rotations = xp.concatenate([root[..., None, :], rotations[..., 1:, :]], axis=-2)
    features = xp.concatenate([rotations.reshape(*flat, -1), turned_relative.reshape(*flat, -1)], axis=-1)
    return features, quat.rotate(yaw[:, None, :], targets)


def scale_bones(features: Array, targets: Array, bone_scales: Array, root_scales: Array, parents: list[int]) -> tuple[Array, Array]:
    """Features and targets of the same windows performed by a body of other proportions.

    ``bone_scales`` (W, J) multiplies each joint's bone (from its parent; the root's entry
    is unused), ``root_scales`` (W,) the root trajectory. The joint rotations stay, so
    global positions are rebuilt from the scaled bone vectors. Exact when the legs scale
    together by ``root_scales`` (feet planted before stay planted); other segments (spine,
    arms, hip width) may scale independently, which the root does not feel.
    """
    xp = _xp(features)
    num_joints = len(parents)
    rotations, relative = split_features(features, num_joints)
    positions = xp.concatenate([xp.zeros_like(relative[..., :1, :]), relative], axis=-2)  # root first, at 0
    scaled = [positions[..., 0, :]]
    for joint in range(1, num_joints):
        bone = positions[..., joint, :] - positions[..., parents[joint], :]
        scaled.append(scaled[parents[joint]] + bone * bone_scales[:, joint, None, None])
    relative = xp.stack(scaled[1:], axis=-2)
    flat = features.shape[:-1]
    features = xp.concatenate([rotations.reshape(*flat, -1), relative.reshape(*flat, -1)], axis=-1)
    return features, targets * root_scales[:, None, None]


def warp_time(features, targets, mask, rates, num_joints: int):
    """Windows (torch tensors) of the same motion performed ``rates`` (W,) times as fast.

    Frame i of a window is read at time ``i * rate`` of the original, interpolated between
    its two neighbours (quaternions renormalised; signs are continuous, so this is nlerp);
    a faster window runs out of motion earlier and the rest of it is masked. What changes
    is the tempo, not the frame rate: a model that reads speed from how fast the feet move,
    not from the pose, is right at any tempo.
    """
    import torch

    length = features.shape[1]
    valid = mask.sum(dim=1, keepdim=True).to(features.dtype)  # (W, 1) real frames
    times = torch.arange(length, dtype=features.dtype, device=features.device)[None] * rates[:, None]
    new_mask = times <= valid - 1
    times = torch.minimum(times, valid - 1)
    before = times.floor().long().clamp_max(length - 1)
    after = (before + 1).clamp_max(length - 1)
    weight = (times - before)[..., None]

    def sample(values):
        index = lambda frames: frames[..., None].expand(-1, -1, values.shape[-1])
        first, second = values.gather(1, index(before)), values.gather(1, index(after))
        return torch.lerp(first, second, weight.to(values.dtype))

    warped = sample(features)
    rotations = warped[..., : 4 * num_joints].unflatten(-1, (num_joints, 4))
    rotations = rotations / rotations.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    warped = torch.cat([rotations.flatten(-2), warped[..., 4 * num_joints :]], dim=-1)
    warped = warped.masked_fill(~new_mask[..., None], 0.0)
    warped_targets = sample(targets).masked_fill(~new_mask[..., None], 0.0)
    return warped, warped_targets, new_mask
