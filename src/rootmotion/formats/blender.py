"""FBX and glTF (``.fbx``, ``.glb``, ``.gltf``) through Blender's own importers and exporters.

Needs ``bpy`` (Blender as a Python module, the ``blender`` extra; it pins numpy below 2).
Reading imports the file into an empty scene, takes its armature (the one with the most
bones) and samples every bone's pose at every frame of its action; the motion is then the
BVH way, the rest pose's joints with identity rotations: each joint's rotation is its
bone's turn from the rest pose, its offset the rest pose's vector from its parent's head.
Blender's Z up and metres become Y up and centimetres. The root is the topmost bone whose
head moves other than its parent carries it; other bones that move so become animated
offsets.

Writing changes only the root bone's location keys: the file the motion was read from is
imported again, the root bone's location set at every frame so that its head lands on the
motion's root (the rest of the pose as it was), and the scene exported in the target's
format: FBX without curve simplification (Blender's default moves joints by up to 0.4 cm)
and without leaf bones, glTF at the scene's frame rate. A motion read from another format
cannot be written as FBX or glTF (there is no armature to put it on): write BVH.

Blender's frame rate for glTF is the scene's (glTF keys are seconds): files are read at
``GLTF_FPS``.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from ..errors import InputError
from ..kinematics import quaternions as quat
from ..motion import Motion

GLTF_FPS = 60
TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # Blender (x, y, z up) -> (x, y up, z)
CM_PER_BLENDER_UNIT = 100.0  # Blender's unit is the metre
_MOVES_CM = 1e-3  # a head that leaves where its parent carries it by more than this has its own translation


@dataclasses.dataclass(frozen=True)
class BlenderSource:
    """Where a motion read through Blender came from: what writing it back needs."""

    path: str
    armature: str
    bones: list[str]  # the motion's joints, in its order
    first_frame: int
    root_positions: np.ndarray  # as read, to tell whether the root moved


def _bpy():
    try:
        import bpy
    except ModuleNotFoundError as error:
        if error.name == "bpy":
            raise ModuleNotFoundError("FBX and glTF need bpy, which comes with the blender extra", name="bpy") from None
        raise
    return bpy


def _import(path: str) -> None:
    """An empty scene with the file imported into it; any failure of Blender's importer is
    one InputError naming the file."""
    bpy = _bpy()
    bpy.ops.wm.read_homefile(use_empty=True)
    lowered = path.lower()
    if not os.path.exists(path):
        raise InputError("no such file", path)
    try:
        if lowered.endswith(".fbx"):
            result = bpy.ops.import_scene.fbx(filepath=path, use_anim=True)
        else:
            bpy.context.scene.render.fps, bpy.context.scene.render.fps_base = GLTF_FPS, 1.0
            result = bpy.ops.import_scene.gltf(filepath=path)
    except Exception as error:  # Blender's importers raise anything: RuntimeError, AttributeError, ...
        problem = str(error).strip().splitlines()[-1] if str(error).strip() else type(error).__name__
        raise InputError(f"Blender cannot import it: {problem[:200]}", path) from None
    if "FINISHED" not in result:
        raise InputError("Blender cannot import it", path)


def _armature(path: str):
    bpy = _bpy()
    armatures = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    if not armatures:
        raise InputError("the file has no armature (no skeleton to estimate a root for)", path)
    return max(armatures, key=lambda o: len(o.data.bones))


def _frame_range(armature) -> tuple[int, int]:
    action = armature.animation_data.action if armature.animation_data else None
    if action is None:
        return 0, 0  # a pose, no animation: one frame
    first, last = action.frame_range
    return int(round(first)), int(round(last))


def _rotation_of(matrices: np.ndarray) -> np.ndarray:
    """Quaternions (w, x, y, z) of the rotation part of (..., 3, 3) matrices with scale."""
    from scipy.spatial.transform import Rotation

    unit = matrices / np.linalg.norm(matrices, axis=-2, keepdims=True)
    xyzw = Rotation.from_matrix(unit.reshape(-1, 3, 3)).as_quat()
    return xyzw[:, [3, 0, 1, 2]].reshape(*matrices.shape[:-2], 4)


def read_blender(path: str | os.PathLike) -> Motion:
    """The motion of the armature in an FBX or glTF file (see the module's docstring)."""
    path = os.fspath(path)
    _import(path)
    return armature_motion(_armature(path), path)


def armature_motion(armature, path: str = "", frames: tuple[int, int] | None = None) -> Motion:
    """The motion of a Blender armature object in the current scene over ``frames`` (first,
    last; default its action's), as :func:`read_blender` reads it; ``path`` names its file."""
    bpy = _bpy()
    scene = bpy.context.scene
    first, last = _frame_range(armature) if frames is None else frames
    order = _depth_first(armature)
    names = [b.name for b in order]
    index = {name: i for i, name in enumerate(names)}
    parents = np.array([index[b.parent.name] if b.parent else -1 for b in order])
    world = np.array(armature.matrix_world)
    rest = np.array([world @ np.array(b.matrix_local) for b in order])  # (J, 4, 4) world, Blender units
    frames = last - first + 1
    matrices = np.empty((frames, len(names), 4, 4))
    flat = np.empty(len(armature.pose.bones) * 16, dtype=np.float32)
    position = {b.name: i for i, b in enumerate(armature.pose.bones)}
    take = [position[name] for name in names]
    for frame in range(first, last + 1):
        scene.frame_set(frame)
        armature.pose.bones.foreach_get("matrix", flat)
        matrices[frame - first] = world @ flat.reshape(-1, 4, 4).transpose(0, 2, 1)[take]  # column-major in Blender
    heads = matrices[..., :3, 3] @ TO_Y_UP.T * CM_PER_BLENDER_UNIT  # (T, J, 3) cm, Y up
    rest_heads = rest[:, :3, 3] @ TO_Y_UP.T * CM_PER_BLENDER_UNIT
    turns = quat.multiply(_rotation_of(TO_Y_UP @ matrices[..., :3, :3] @ TO_Y_UP.T),
                          quat.conjugate(_rotation_of(TO_Y_UP @ rest[:, :3, :3] @ TO_Y_UP.T)))  # (T, J, 4) from the rest pose, world
    offsets = rest_heads - np.where(parents[:, None] >= 0, rest_heads[np.maximum(parents, 0)], 0.0)
    offsets[parents < 0] = rest_heads[parents < 0]
    local = turns.copy()
    has_parent = parents >= 0
    local[:, has_parent] = quat.multiply(quat.conjugate(turns[:, parents[has_parent]]), turns[:, has_parent])
    # each joint's translation in its parent's frame, and whether it is more than the rest offset
    translations = heads.copy()
    translations[:, has_parent] = quat.rotate(quat.conjugate(turns[:, parents[has_parent]]), heads[:, has_parent] - heads[:, parents[has_parent]])
    moves = np.abs(translations - offsets).max(axis=(0, 2)) > _MOVES_CM
    moves[parents < 0] |= np.ptp(translations[:, parents < 0], axis=0).max(axis=-1) > _MOVES_CM
    root = int(np.flatnonzero(moves)[0]) if moves.any() else 0
    animated = moves.copy()
    animated[root] = False
    joint_offsets = np.repeat(offsets[None], frames, axis=0) if animated.any() else offsets
    if animated.any():
        joint_offsets[:, animated] = translations[:, animated]
    fps = scene.render.fps / scene.render.fps_base
    root_positions = translations[:, root].copy()
    return Motion(fps=float(fps), joint_names=names, parents=parents, offsets=joint_offsets, rotations=quat.normalize(local),
                  root_positions=root_positions, root=root, name=os.path.splitext(os.path.basename(path))[0] or armature.name,
                  source=BlenderSource(path, armature.name, names, first, root_positions.copy()), units="cm")


def write_blender(motion: Motion, path: str | os.PathLike) -> None:
    """``motion`` (read from FBX or glTF) written to ``path`` with only its root bone's
    location keys changed (see the module's docstring)."""
    path = os.fspath(path)
    source = motion.source
    if not isinstance(source, BlenderSource):
        raise InputError("FBX and glTF are written only for a motion read from FBX or glTF (its armature is the file's); "
                         "write BVH instead", path)
    from ..formats import atomic_files, check_finite

    check_finite(motion.root_positions, "the root positions", path)
    bpy = _bpy()
    _import(source.path)
    armature = bpy.context.scene.objects.get(source.armature)
    if armature is None or [b.name for b in _depth_first(armature)] != source.bones:
        raise InputError(f"{source.path} no longer holds the armature this motion was read from", path)
    if not np.array_equal(motion.root_positions, source.root_positions):
        set_root_keys(armature, motion, source.first_frame)
    scene = bpy.context.scene  # the exporters take the scene's range: the motion's frames, no more
    scene.frame_start, scene.frame_end = source.first_frame, source.first_frame + motion.num_frames - 1
    lowered = path.lower()
    with atomic_files(path) as staged:
        if lowered.endswith(".fbx"):
            result = bpy.ops.export_scene.fbx(filepath=staged, bake_anim_simplify_factor=0.0, add_leaf_bones=False)
        else:
            result = bpy.ops.export_scene.gltf(filepath=staged, export_format="GLB" if lowered.endswith(".glb") else "GLTF_SEPARATE",
                                               export_frame_range=True)
        if "FINISHED" not in result:
            raise InputError("Blender could not export it", path)


def set_root_keys(armature, motion: Motion, first_frame: int) -> None:
    """The root bone's location keys at every frame from ``first_frame``, so that its head
    lands on the motion's root in the world: its pose matrix with the translation moved,
    back to the bone's own location channels by Blender."""
    import mathutils
    from bpy_extras import anim_utils

    bpy = _bpy()
    bone = armature.pose.bones[motion.joint_names[motion.root]]
    heads = motion.global_positions()[:, motion.root] / CM_PER_BLENDER_UNIT @ TO_Y_UP  # Blender world
    to_armature = np.linalg.inv(np.array(armature.matrix_world))
    targets = heads @ to_armature[:3, :3].T + to_armature[:3, 3]
    locations = np.empty((motion.num_frames, 3))
    for frame in range(motion.num_frames):
        bpy.context.scene.frame_set(first_frame + frame)
        matrix = bone.matrix.copy()
        matrix.translation = mathutils.Vector(targets[frame])
        locations[frame] = np.array(armature.convert_space(pose_bone=bone, matrix=matrix, from_space="POSE", to_space="LOCAL").translation)
    action = armature.animation_data.action
    fcurves = anim_utils.action_get_channelbag_for_slot(action, armature.animation_data.action_slot).fcurves
    data_path = f'pose.bones["{bone.name}"].location'
    keyed = np.arange(motion.num_frames) + first_frame
    for axis in range(3):
        fcurve = fcurves.find(data_path, index=axis) or fcurves.new(data_path, index=axis, group_name=bone.name)
        fcurve.keyframe_points.clear()
        fcurve.keyframe_points.add(motion.num_frames)
        fcurve.keyframe_points.foreach_set("co", np.stack([keyed, locations[:, axis]], axis=1).ravel().astype(np.float32))
        for point in fcurve.keyframe_points:
            point.interpolation = "LINEAR"
        fcurve.update()


def _depth_first(armature) -> list:
    """The armature's bones, parents before children, in Blender's order among siblings."""
    ordered = []

    def visit(bone) -> None:
        ordered.append(bone)
        for child in bone.children:
            visit(child)

    for bone in armature.data.bones:
        if bone.parent is None:
            visit(bone)
    return ordered
