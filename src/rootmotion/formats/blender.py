"""FBX and glTF (``.fbx``, ``.glb``, ``.gltf``) through Blender's own importers and exporters.

Needs ``bpy`` (Blender as a Python module, the ``blender`` extra; it pins numpy below 2).
Reading imports the file into an empty scene, takes its armature (the one with the most
bones) and samples every bone's pose at every frame of its action; the motion is then the
BVH way, the rest pose's joints with identity rotations: each joint's rotation is its
bone's turn from the rest pose, its offset the rest pose's vector from its parent's head.
Blender's Z up and metres become Y up and centimetres. The root is the topmost bone whose
head moves other than its parent carries it (of several, the one with the most bones below:
the body, not an IK control beside it); other bones that move so become animated offsets.

Writing changes only the root bone's translation keys, in the file's own terms: the file
the motion was read from is edited, not re-exported (:mod:`.fbxbin`, :mod:`.gltfdoc`), so
its rest and bind pose, every other bone's keys, every other take and every name stay as
they were, byte for byte, and the root's new keys fall at the source's key times and frame
rate. How a change of the root's translation moves its head in Blender's world is measured
once per file by a probe (the root's keys nudged along each axis, the file imported again):
the file's units, axes, parents and pivots, whatever they are; the file written is imported
once more to check that the root lands where the motion puts it (0.01 cm). A motion read
from another format cannot be written as FBX or glTF (there is no armature to put it on):
write BVH.

A file holds takes (FBX animation stacks, glTF animations; Blender's actions): one is read,
``action`` by name or the file's first with more than one frame. Blender's own output
(importer warnings, tracebacks) is hidden unless ``VERBOSE``; lights are skipped on FBX
import (Blender 5.0's importer fails on them: ``CyclesLightSettings.cast_shadow``).

glTF keys are seconds and say no rate: files are read at the rate their keys were made at
(the commonest spacing of their key times), else ``GLTF_FPS``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import tempfile

import numpy as np

from ..errors import InputError
from ..kinematics import quaternions as quat
from ..motion import Motion

GLTF_FPS = 60
TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # Blender (x, y, z up) -> (x, y up, z)
CM_PER_BLENDER_UNIT = 100.0  # Blender's unit is the metre
LANDS_CM = 0.01  # a root written must land this close to where the motion puts it
_MOVES_CM = 1e-3  # a head that leaves where its parent carries it by more than this has its own translation
VERBOSE = False  # show Blender's own output (the command line's --verbose)


@dataclasses.dataclass(frozen=True)
class BlenderSource:
    """Where a motion read through Blender came from: what writing it back needs."""

    path: str
    armature: str
    bones: list[str]  # the motion's joints, in its order
    first_frame: int
    root_positions: np.ndarray  # as read, to tell whether the root moved
    take: str | None = None  # the file's take (FBX animation stack, glTF animation) read; None: no animation
    takes: tuple = ()  # every take of the file, in its order
    root_world: np.ndarray | None = None  # (T, 3) the root's world positions as read, cm, Y up
    fps: float = 0.0  # Blender's scene rate when read (frames <-> the file's times)


def _bpy():
    try:
        import bpy
    except ModuleNotFoundError as error:
        if error.name == "bpy":
            raise ModuleNotFoundError("FBX and glTF need bpy, which comes with the blender extra", name="bpy") from None
        raise
    return bpy


@contextlib.contextmanager
def blender_output():
    """Blender's prints, C and Python alike, kept from the terminal unless ``VERBOSE``."""
    if VERBOSE:
        yield
        return
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    import io

    with tempfile.TemporaryFile() as sink, contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        os.dup2(sink.fileno(), 1)  # C's prints, and Python's where sys.stdout is the terminal's
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])


@contextlib.contextmanager
def _lights_skipped():
    """Blender 5.0.1's FBX importer fails on every light (it sets ``cycles.cast_shadow``,
    which Cycles no longer has): lights become empties, which no animation needs."""
    try:
        from io_scene_fbx import import_fbx
    except ImportError:
        yield
        return
    original = import_fbx.blen_read_light
    import_fbx.blen_read_light = lambda *args, **kwargs: None
    try:
        yield
    finally:
        import_fbx.blen_read_light = original


def _import(path: str) -> None:
    """An empty scene with the file imported into it; any failure of Blender's importer is
    one InputError naming the file."""
    bpy = _bpy()
    if not os.path.exists(path):
        raise InputError("no such file", path)
    lowered = path.lower()
    fps = None
    if not lowered.endswith(".fbx"):
        from . import gltfdoc

        fps = gltfdoc.parse(path).frame_rate() or GLTF_FPS
    with blender_output():
        bpy.ops.wm.read_homefile(use_empty=True)
        try:
            if lowered.endswith(".fbx"):
                import addon_utils

                addon_utils.enable("io_scene_fbx", default_set=False)
                with _lights_skipped():
                    result = bpy.ops.import_scene.fbx(filepath=path, use_anim=True)
            else:
                bpy.context.scene.render.fps, bpy.context.scene.render.fps_base = int(round(fps)), round(fps) / fps
                result = bpy.ops.import_scene.gltf(filepath=path)
        except Exception as error:  # Blender's importers raise anything: RuntimeError, AttributeError, ...
            result, problem = None, _cause(error)
    if result is None:
        raise InputError(f"Blender cannot import it: {problem}", path) from None
    if "FINISHED" not in result:
        raise InputError("Blender cannot import it", path)


def _cause(error: Exception) -> str:
    """The last line of Blender's traceback that says what went wrong (not where)."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    causes = [line for line in lines if not line.startswith(("Location:", "File ", "Traceback", "^", "~")) and ":" in line]
    return (causes[-1] if causes else lines[-1] if lines else type(error).__name__)[:200]


def _armature(path: str):
    bpy = _bpy()
    armatures = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    if not armatures:
        raise InputError("the file has no armature (no skeleton to estimate a root for)", path)
    armature = max(armatures, key=lambda o: len(o.data.bones))
    _disconnect(armature)
    return armature


def _disconnect(armature) -> None:
    """Bones the importer connected to their parent's tail (where a bind pose puts the child's
    head there) ignore their location keys in Blender: disconnected, they follow the file."""
    bpy = _bpy()
    if not any(bone.use_connect for bone in armature.data.bones):
        return
    with blender_output():
        bpy.context.view_layer.objects.active = armature
        bpy.ops.object.mode_set(mode="EDIT")
        for bone in armature.data.edit_bones:
            bone.use_connect = False
        bpy.ops.object.mode_set(mode="OBJECT")


def file_takes(path: str) -> list[str]:
    """The file's takes in its own order and names: FBX animation stacks, glTF animations."""
    if path.lower().endswith(".fbx"):
        from . import fbxbin

        with open(path, "rb") as handle:
            data = handle.read()
        if not data.startswith(fbxbin.MAGIC):
            return []
        return list(fbxbin.Scene(fbxbin.parse(data, path)).stacks())
    from . import gltfdoc

    return gltfdoc.parse(path).animation_names()


def default_take(path: str) -> str | None:
    """The take read when none is named: the file's first that lasts more than an instant."""
    if path.lower().endswith(".fbx"):
        takes = file_takes(path)
        return takes[0] if takes else None
    from . import gltfdoc

    document = gltfdoc.parse(path)
    names = document.animation_names()
    lasting = [name for i, name in enumerate(names) if np.subtract(*document.animation_span(i)[::-1]) > 0]
    return (lasting or names or [None])[0]


def _action_of(take: str, armature):
    """Blender's action for the file's take on this armature (the importers name them
    ``OBJECT|STACK[|LAYER]`` for FBX, ``ANIMATION[_OBJECT]`` for glTF)."""
    bpy = _bpy()
    for action in bpy.data.actions:
        name = action.name
        if name in (take, f"{take}_{armature.name}", f"{armature.name}|{take}") or name.startswith(f"{armature.name}|{take}|"):
            return action
    return None


def actions(armature, path: str) -> list[tuple[str, int, int]]:
    """(take, first frame, last frame) of every take of the file that animates the armature."""
    found = []
    for take in file_takes(path):
        action = _action_of(take, armature)
        if action is not None:
            first, last = action.frame_range
            found.append((take, int(round(first)), int(round(last))))
    return found


def _use_action(armature, take: str | None, path: str) -> tuple[str | None, tuple, tuple[int, int]]:
    """Make the take (default: the file's first of more than one frame) the armature's only
    animation: its action active, the NLA muted. (take, all takes, frame range)."""
    listed = actions(armature, path)
    names = tuple(name for name, _, _ in listed)
    if take is not None and take not in names:
        known = ", ".join(names) if names else "none"
        raise InputError(f"no action {take!r} in the file (its actions: {known})", path)
    if take is None:
        take = default_take(path)
        if take not in names:
            longer = [name for name, first, last in listed if last > first]
            take = longer[0] if longer else names[0] if names else None
    data = armature.animation_data
    if take is None:
        if data is not None and data.action is not None:
            first, last = data.action.frame_range
            return None, names, (int(round(first)), int(round(last)))
        return None, names, (0, 0)  # a pose, no animation: one frame
    action = _action_of(take, armature)
    data = armature.animation_data or armature.animation_data_create()
    for track in data.nla_tracks:
        track.mute = True
    data.action = action
    if len(action.slots):
        data.action_slot = next((slot for slot in action.slots if slot.target_id_type == "OBJECT"), action.slots[0])
    first, last = action.frame_range
    return take, names, (int(round(first)), int(round(last)))


def _rotation_of(matrices: np.ndarray) -> np.ndarray:
    """Quaternions (w, x, y, z) of the rotation part of (..., 3, 3) matrices with scale."""
    from scipy.spatial.transform import Rotation

    unit = matrices / np.linalg.norm(matrices, axis=-2, keepdims=True)
    xyzw = Rotation.from_matrix(unit.reshape(-1, 3, 3)).as_quat()
    return xyzw[:, [3, 0, 1, 2]].reshape(*matrices.shape[:-2], 4)


def read_blender(path: str | os.PathLike, action: str | None = None) -> Motion:
    """The motion of the armature in an FBX or glTF file over one of its takes, ``action``
    (see the module's docstring)."""
    path = os.fspath(path)
    _import(path)
    armature = _armature(path)
    take, takes, frames = _use_action(armature, action, path)
    motion = armature_motion(armature, path, frames)
    return motion.replace(source=dataclasses.replace(motion.source, take=take, takes=takes))


def armature_motion(armature, path: str = "", frames: tuple[int, int] | None = None) -> Motion:
    """The motion of a Blender armature object in the current scene over ``frames`` (first,
    last; default its action's), as :func:`read_blender` reads it; ``path`` names its file."""
    bpy = _bpy()
    scene = bpy.context.scene
    if frames is None:
        action = armature.animation_data.action if armature.animation_data else None
        frames = (0, 0) if action is None else tuple(int(round(f)) for f in action.frame_range)
    first, last = frames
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
    root = _body_root(moves, parents)
    animated = moves.copy()
    animated[root] = False
    joint_offsets = np.repeat(offsets[None], frames, axis=0) if animated.any() else offsets
    if animated.any():
        joint_offsets[:, animated] = translations[:, animated]
    fps = scene.render.fps / scene.render.fps_base
    root_positions = translations[:, root].copy()
    return Motion(fps=float(fps), joint_names=names, parents=parents, offsets=joint_offsets, rotations=quat.normalize(local),
                  root_positions=root_positions, root=root, name=os.path.splitext(os.path.basename(path))[0] or armature.name,
                  source=BlenderSource(path, armature.name, names, first, root_positions.copy(), root_world=heads[:, root].copy(),
                                       fps=float(scene.render.fps)), units="cm")


def _body_root(moves: np.ndarray, parents: np.ndarray) -> int:
    """Of the moving joints that no moving joint carries, the one with the most joints below
    it: the body, not an IK control beside it (Maya's foot controls at the top of the kenney
    character's hierarchy)."""
    if not moves.any():
        return 0
    below = np.ones(len(parents), dtype=int)
    for joint in range(len(parents) - 1, -1, -1):  # parents come before children (depth first)
        if parents[joint] >= 0:
            below[parents[joint]] += below[joint]
    carried = np.zeros(len(parents), dtype=bool)
    for joint in range(len(parents)):
        if parents[joint] >= 0:
            carried[joint] = carried[parents[joint]] or moves[parents[joint]]
    tops = np.flatnonzero(moves & ~carried)
    return int(tops[np.argmax(below[tops])])


def write_blender(motion: Motion | list[Motion], path: str | os.PathLike) -> None:
    """``motion`` (read from FBX or glTF; or several takes of one file) written to ``path``
    in the format of the file it was read from, with only its root bone's translation keys
    changed (see the module's docstring)."""
    path = os.fspath(path)
    motions = motion if isinstance(motion, list) else [motion]
    sources = [m.source for m in motions]
    if not all(isinstance(source, BlenderSource) for source in sources):
        raise InputError("FBX and glTF are written only for a motion read from FBX or glTF (its armature is the file's); "
                         "write BVH instead", path)
    source = sources[0]
    if any(s.path != source.path for s in sources):
        raise InputError("the takes to write come from different files", path)
    input_kind, output_kind = _kind(source.path), _kind(path)
    if input_kind != output_kind:
        raise InputError(f"a motion read from {input_kind} is written as {input_kind} (its file edited), not {output_kind}", path)
    from ..files import atomic_files, check_finite

    for m in motions:
        check_finite(m.root_positions, "the root positions", path)
    changes = []
    for m, s in zip(motions, sources):
        if m.joint_names != s.bones:
            raise InputError("only the root's translation can be written back to FBX or glTF; the joints are not the file's", path)
        moved = m.global_positions()[:, m.root] - s.root_world
        if s.take is not None and np.abs(moved).max() > 1e-9:
            changes.append((s.take, m.joint_names[m.root], moved, s))
    editor = _Editor(source.path)
    if changes:
        with tempfile.TemporaryDirectory(prefix="rootmotion-probe-") as folder:
            probe = os.path.join(folder, "probe" + os.path.splitext(path)[1])
            take, bone, _, s = changes[0]
            to_world = _probe(editor, take, bone, s, probe)
        for take, bone, moved, s in changes:
            editor.move_root(take, bone, moved / CM_PER_BLENDER_UNIT @ TO_Y_UP @ np.linalg.inv(to_world).T, s)
    with atomic_files(path) as staged:
        for written, data in editor.files(staged, path):
            with open(written, "wb") as handle:
                handle.write(data)
        for m, s in zip(motions, sources):
            if s.take is not None and changes:
                _check_lands(staged, m, s, path)


def write_root_bone(motion: Motion, path: str | os.PathLike, name: str = "root", keep_sway: bool = False) -> None:
    """``motion`` (read from glTF, its root estimated) written to ``path`` with its travel and
    facing on a new bone ``name``, the parent of its root (the hips), at the top: Unreal's
    root motion (:mod:`..estimation.rootbone`). The new bone is at rest where the hips'
    parent is and keyed in this take only, so other takes play as they did; the hips' keys in
    this take become relative to it; nothing else changes."""
    from ..estimation.rootbone import root_bone_path
    from ..files import atomic_files, check_finite
    from . import gltfdoc

    path = os.fspath(path)
    source = motion.source
    if not isinstance(source, BlenderSource) or source.take is None:
        raise InputError("a root bone is written into FBX or glTF only for an animated motion read from one", path)
    if _kind(source.path) != _kind(path):
        raise InputError(f"a motion read from {_kind(source.path)} is written as {_kind(source.path)}, not {_kind(path)}", path)
    check_finite(motion.root_positions, "the root positions", path)
    if _kind(path) == "FBX":
        return _fbx_root_bone(motion, path, name, keep_sway)
    document = gltfdoc.parse(source.path)
    hips_name = motion.joint_names[motion.root]
    hips = document.node(hips_name)
    if hips is None or source.take not in document.animation_names():
        raise InputError(f"no node {hips_name!r} or animation {source.take!r} in the glTF file", source.path)
    if document.node(name) is not None:
        raise InputError(f"the file already has a node {name!r}: name the root bone otherwise (--root-bone NAME)", source.path)
    animation = document.animation_names().index(source.take)
    parent = document.parent_of(hips)
    above, node = set(), parent
    while node is not None:
        above.add(node)
        node = document.parent_of(node)
    frames = source.first_frame + np.arange(motion.num_frames)
    times = frames / source.fps
    for node in above & document.animated(animation):  # keyed, as exporters key every bone, but still?
        if np.ptp(document.local_matrices(animation, node, times), axis=0).max() > 1e-6:
            raise InputError(f"the hips' parents move in {source.take!r}: a root bone cannot be put between them", source.path)
    to_parent = document.world_matrix(parent) if parent is None or not above & document.animated(animation) else \
        document.world_matrix(document.parent_of(parent)) @ document.local_matrices(animation, parent, times[:1])[0]
    hips_world = to_parent @ document.local_matrices(animation, hips, times)
    metres = 1.0 / CM_PER_BLENDER_UNIT  # glTF's metres, Y up: the motion's axes, Blender's importer and the reader undoing each other
    off = np.abs(hips_world[:, :3, 3] - source.root_world * metres).max() / metres
    if off > LANDS_CM:
        raise InputError(f"the file's hips are not where Blender puts them ({off:.3g} cm off): a root bone cannot be placed", source.path)
    hips_world[:, :3, 3] = motion.global_positions()[:, motion.root] * metres
    rotation, position = root_bone_path(motion, motion.root, keep_sway)
    from scipy.spatial.transform import Rotation

    bone_world = np.repeat(np.eye(4)[None], motion.num_frames, axis=0)
    bone_world[:, :3, :3] = Rotation.from_quat(rotation[:, [1, 2, 3, 0]]).as_matrix() @ to_parent[:3, :3]
    bone_world[:, :3, 3] = position * metres
    bone_local = np.linalg.solve(to_parent, bone_world)
    hips_local = np.linalg.solve(bone_world, hips_world)
    bone_translation, bone_rotation, _ = gltfdoc.decompose(bone_local)
    hips_translation, hips_rotation, _ = gltfdoc.decompose(hips_local)
    nodes = document.gltf["nodes"]
    nodes.append({"name": name, "children": [hips]})
    bone = len(nodes) - 1
    if parent is None:
        for scene in document.gltf.get("scenes", []):
            scene["nodes"] = [bone if n == hips else n for n in scene.get("nodes", [])]
    else:
        nodes[parent]["children"] = [bone if n == hips else n for n in nodes[parent]["children"]]
    document.add_to_skins(bone, hips, np.linalg.inv(to_parent))
    document.set_channel(animation, bone, "translation", times, bone_translation)
    document.set_channel(animation, bone, "rotation", times, bone_rotation)
    document.set_channel(animation, hips, "translation", times, hips_translation)
    document.set_channel(animation, hips, "rotation", times, hips_rotation)
    with atomic_files(path) as staged:
        for written, data in gltfdoc.write(document, staged, path):
            with open(written, "wb") as handle:
                handle.write(data)
        _check_root_bone(staged, motion, source, name, hips_name, path)


_EULER_ORDERS = {0: "xyz", 1: "xzy", 2: "yzx", 3: "yxz", 4: "zxy", 5: "zyx"}  # FBX's RotationOrder: X first for "xyz"


def _fbx_root_bone(motion: Motion, path: str, name: str, keep_sway: bool) -> None:
    """:func:`write_root_bone` for FBX: a LimbNode ``name`` between the hips and their parent,
    its Lcl Translation and Rotation keyed in the take, the hips' made relative to it. How the
    hips' translation maps to the world is the probe's; the parent's frame must be a rotation
    and a uniform scale of the world's (as the importers make it)."""
    import copy

    from scipy.spatial.transform import Rotation

    from ..estimation.rootbone import root_bone_path
    from ..files import atomic_files
    from . import fbxbin

    source = motion.source
    hips_name = motion.joint_names[motion.root]
    editor = _Editor(source.path)
    scene = fbxbin.Scene(editor.fbx)
    hips, stack = scene.model(hips_name), scene.stacks().get(source.take)
    if hips is None or stack is None or not scene.layers(stack):
        raise InputError(f"no bone {hips_name!r} or take {source.take!r} in the FBX file's objects", source.path)
    if scene.model(name) is not None:
        raise InputError(f"the file already has a bone {name!r}: name the root bone otherwise (--root-bone NAME)", source.path)
    layer = scene.layers(stack)[0]
    for pivot in (b"RotationPivot", b"RotationOffset", b"ScalingPivot", b"ScalingOffset"):
        if np.abs(scene.property(hips, pivot, np.zeros(3))).max() > 1e-9:
            raise InputError(f"the hips have a {pivot.decode()}: a root bone is not put above them", source.path)
    with tempfile.TemporaryDirectory(prefix="rootmotion-probe-") as folder:
        to_world = _probe(editor, source.take, hips_name, source, os.path.join(folder, "probe.fbx"))  # Blender world per file unit
    scale = np.cbrt(np.linalg.det(to_world))
    turn = to_world / scale
    if np.abs(turn.T @ turn - np.eye(3)).max() > 1e-4:
        raise InputError("the hips' parent's frame is not a turn and a uniform scale of the world's: a root bone is not put above them", source.path)
    frames = source.first_frame + np.arange(motion.num_frames, dtype=float)
    _, frame_times, _, _ = editor.keys_at(source.take, hips_name, frames, source.fps)
    node = lambda prop: scene.translation_node(hips, layer, prop)
    curves = lambda prop: scene.curves(node(prop)) if node(prop) is not None else {}

    def evaluated(prop: bytes) -> np.ndarray:
        default, found = scene.default_translation(hips, prop), curves(prop)
        return np.stack([fbxbin.evaluate_curve(scene.objects[found[a]], frame_times) if a in found else np.full(len(frame_times), default[a])
                         for a in range(3)], axis=1)

    old_translation, old_euler = evaluated(b"Lcl Translation"), evaluated(b"Lcl Rotation")
    world_old = source.root_world / CM_PER_BLENDER_UNIT @ TO_Y_UP
    origin = world_old - old_translation @ to_world.T  # where the parent's frame has its origin in the world
    if np.abs(origin - origin.mean(axis=0)).max() * CM_PER_BLENDER_UNIT > LANDS_CM:
        raise InputError("the hips' parent moves: a root bone is not put between them", source.path)
    origin = origin.mean(axis=0)
    from_world = np.linalg.inv(to_world)
    hips_translation = (motion.global_positions()[:, motion.root] / CM_PER_BLENDER_UNIT @ TO_Y_UP - origin) @ from_world.T
    facing, position = root_bone_path(motion, motion.root, keep_sway)
    facing_world = TO_Y_UP.T @ Rotation.from_quat(facing[:, [1, 2, 3, 0]]).as_matrix() @ TO_Y_UP  # about Blender's Z
    root_turn = turn.T @ facing_world @ turn  # in the parent's frame
    root_translation = (position / CM_PER_BLENDER_UNIT @ TO_Y_UP - origin) @ from_world.T
    order = _EULER_ORDERS.get(int(scene.property(hips, b"RotationOrder", 0)))
    if order is None:
        raise InputError("the hips' rotation order is spheric: a root bone is not put above them", source.path)
    pre = Rotation.from_euler("xyz", scene.property(hips, b"PreRotation", np.zeros(3)), degrees=True).as_matrix()
    post = Rotation.from_euler("xyz", scene.property(hips, b"PostRotation", np.zeros(3)), degrees=True).as_matrix()
    old_turn = pre @ Rotation.from_euler(order, old_euler, degrees=True).as_matrix() @ post.T
    new_turn = np.linalg.inv(pre) @ np.transpose(root_turn, (0, 2, 1)) @ old_turn @ post
    hips_euler = np.degrees(np.unwrap(Rotation.from_matrix(new_turn).as_euler(order), axis=0))
    hips_local = np.einsum("tji,tj->ti", root_turn, hips_translation - root_translation)  # the root's turn undone
    root_euler = np.degrees(np.unwrap(Rotation.from_matrix(root_turn).as_euler("xyz"), axis=0))
    # the bone, its attribute and links: a copy of the hips' with the rest at the parent's frame
    hips_node = scene.objects[hips]
    bone = scene.new_id()
    model = fbxbin.Node(b"Model", [], [copy.deepcopy(c) for c in hips_node.children if c.name != b"Properties70"], True)
    model.props = [fbxbin.Node.make(b"x", [(b"L", bone)]).props[0], fbxbin.Node.make(b"x", [(b"S", name.encode() + b"\x00\x01Model")]).props[0],
                   hips_node.props[2]]
    properties = fbxbin.Node(b"Properties70", [], [fbxbin.p70(b"Lcl Translation", b"Lcl Translation", (0, 0, 0)),
                                                   fbxbin.p70(b"Lcl Rotation", b"Lcl Rotation", (0, 0, 0)),
                                                   fbxbin.p70(b"Lcl Scaling", b"Lcl Scaling", (1, 1, 1))], True)
    model.children.insert(1 if model.children and model.children[0].name == b"Version" else 0, properties)
    scene.add_object(model)
    attributes = [c for c, linked in scene.children(hips) if linked is None and scene.objects.get(c) is not None and scene.objects[c].name == b"NodeAttribute"]
    if attributes:
        attribute = copy.deepcopy(scene.objects[attributes[0]])
        attribute.props[0] = fbxbin.Node.make(b"x", [(b"L", scene.new_id())]).props[0]
        attribute.props[1] = fbxbin.Node.make(b"x", [(b"S", name.encode() + b"\x00\x01NodeAttribute")]).props[0]
        scene.connect(b"OO", scene.add_object(attribute), bone)
    parents = [(i, c) for i, c in enumerate(scene.connections_node.children) if c.value(0) == b"OO" and c.value(1) == hips
               and (c.value(2) == 0 or getattr(scene.objects.get(c.value(2)), "name", None) == b"Model")]  # not a skin's cluster
    if len(parents) != 1:
        raise InputError("the hips hang from no single parent in the FBX file", source.path)
    index, link = parents[0]
    parent = link.value(2)
    link.props[2] = fbxbin.Node.make(b"x", [(b"L", bone)]).props[0]
    scene.links = [(k, c, bone if (k, c, p) == (b"OO", hips, parent) else p, q) for k, c, p, q in scene.links]
    scene.connect(b"OO", bone, parent)
    fbxbin.set_curves(scene, bone, layer, b"Lcl Translation", b"T", frame_times, root_translation)
    fbxbin.set_curves(scene, bone, layer, b"Lcl Rotation", b"R", frame_times, root_euler)
    fbxbin.set_curves(scene, hips, layer, b"Lcl Translation", b"T", frame_times, hips_local)
    fbxbin.set_curves(scene, hips, layer, b"Lcl Rotation", b"R", frame_times, hips_euler)
    with atomic_files(path) as staged:
        with open(staged, "wb") as handle:
            handle.write(fbxbin.write(editor.fbx))
        _check_root_bone(staged, motion, source, name, hips_name, path)


def _check_root_bone(staged: str, motion: Motion, source: BlenderSource, name: str, hips_name: str, path: str) -> None:
    _import(staged)
    armature = _armature(staged)
    _use_action(armature, source.take, staged)
    landed = armature_motion(armature, staged, (source.first_frame, source.first_frame + motion.num_frames - 1))
    if name not in landed.joint_names or landed.parents[landed.joint_names.index(hips_name)] != landed.joint_names.index(name):
        raise InputError(f"Blender does not read the bone {name!r} above the hips in the file written; nothing written", path)
    ours = [landed.joint_names.index(n) for n in motion.joint_names]
    off = np.abs(landed.global_positions()[:, ours] - motion.global_positions()).max()
    if off > LANDS_CM:
        raise InputError(f"the body written lands {off:.3g} cm from the motion's (more than {LANDS_CM} cm); nothing written", path)


def _kind(path: str) -> str:
    return "FBX" if path.lower().endswith(".fbx") else "glTF"


class _Editor:
    """The file read, for setting one bone's translation keys in a take, in its own terms."""

    def __init__(self, path: str):
        self.path = path
        if path.lower().endswith(".fbx"):
            from . import fbxbin

            with open(path, "rb") as handle:
                self.fbx = fbxbin.parse(handle.read(), path)
            self.gltf = None
        else:
            from . import gltfdoc

            self.gltf, self.fbx = gltfdoc.parse(path), None

    def keys_at(self, take: str, bone: str, frames: np.ndarray, fps: float):
        """(times in the file's unit, translations (N, 3) in the file's terms, a setter) of the
        bone in the take at the union of its key times and ``frames`` (Blender's)."""
        if self.fbx is not None:
            return self._fbx_keys(take, bone, frames, fps)
        return self._gltf_keys(take, bone, frames, fps)

    def _fbx_keys(self, take, bone, frames, fps):
        from . import fbxbin

        scene = fbxbin.Scene(self.fbx)
        model = scene.model(bone)
        stack = scene.stacks().get(take)
        if model is None or stack is None:
            raise InputError(f"no bone {bone!r} or take {take!r} in the FBX file's objects", self.path)
        layers = scene.layers(stack)
        if not layers:
            raise InputError(f"the take {take!r} has no animation layer", self.path)
        per_second = fbxbin.KTIME_PER_SECOND if self.fbx.version < 8000 else 141120000
        frame_times = np.round((frames - 1.0) * per_second / fps).astype(np.int64)  # the importer's frame 1 is time 0
        node = scene.translation_node(model, layers[0])
        curves = scene.curves(node) if node is not None else {}
        key_times = np.unique(np.concatenate([np.empty(0, np.int64), *(fbxbin.curve_keys(scene.objects[c])[0] for c in curves.values())]))
        frame_times = _snapped(frame_times, key_times, per_second * 1e-4)
        times = np.unique(np.concatenate([frame_times, key_times]))
        default = scene.default_translation(model)
        values = np.stack([fbxbin.evaluate_curve(scene.objects[curves[axis]], times) if axis in curves else np.full(len(times), default[axis])
                           for axis in range(3)], axis=1)

        def put(new_values: np.ndarray) -> None:
            target = node if node is not None else fbxbin.new_translation_node(scene, model, layers[0], default)
            found = scene.curves(target)
            for axis in range(3):
                if axis in found:
                    fbxbin.set_curve_keys(scene.objects[found[axis]], times, new_values[:, axis])
                else:
                    curve = fbxbin.new_curve(scene, times, new_values[:, axis])
                    scene.connect(b"OP", curve, target, f"d|{'XYZ'[axis]}".encode())

        return times, frame_times, values, put

    def _gltf_keys(self, take, bone, frames, fps):
        document = self.gltf
        node = document.node(bone)
        names = document.animation_names()
        if node is None or take not in names:
            raise InputError(f"no node {bone!r} or animation {take!r} in the glTF file", self.path)
        animation = names.index(take)
        sampler = document.translation_sampler(animation, node)
        frame_times = frames / fps
        key_times = document.keys(sampler)[0] if sampler is not None else np.empty(0)
        frame_times = _snapped(frame_times, key_times, 1e-4)
        times = np.unique(np.concatenate([frame_times, key_times]))
        values = document.evaluate(sampler, node, times)
        return times, frame_times, values, lambda new_values: document.set_translation(animation, node, times, new_values)

    def move_root(self, take: str, bone: str, moved: np.ndarray, source: BlenderSource, set_keys: bool = True) -> None:
        """Move the bone's translation keys in the take by ``moved`` (T, 3), one row per frame
        read, in the file's terms."""
        frames = source.first_frame + np.arange(len(moved), dtype=float)
        times, frame_times, values, put = self.keys_at(take, bone, frames, source.fps)
        shift = np.stack([np.interp(times.astype(float), frame_times.astype(float), moved[:, axis]) for axis in range(3)], axis=1)
        put(values + shift)

    def files(self, staged: str, target: str) -> list[tuple[str, bytes]]:
        if self.fbx is not None:
            from . import fbxbin

            return [(staged, fbxbin.write(self.fbx))]
        from . import gltfdoc

        return gltfdoc.write(self.gltf, staged, target)


def _snapped(times: np.ndarray, keys: np.ndarray, within) -> np.ndarray:
    """``times`` moved onto the nearest of ``keys`` within ``within``: a writer's rounding of
    its frame times (Blender's FBX exporter puts 60 fps keys 183 ticks late) is not a new key."""
    if len(keys) == 0:
        return times
    place = np.searchsorted(keys, times)
    before, after = keys[np.clip(place - 1, 0, len(keys) - 1)], keys[np.clip(place, 0, len(keys) - 1)]
    best = np.where(np.abs(after - times) < np.abs(before - times), after, before)
    return np.where(np.abs(best - times) <= within, best, times).astype(times.dtype)


def _probe(editor: _Editor, take: str, bone: str, source: BlenderSource, probe: str) -> np.ndarray:
    """(3, 3) how the bone's head moves in Blender's world per unit of its translation in the
    file: the keys nudged along each axis in turn, frame by frame, and the file imported again."""
    frames = len(source.root_world)
    if frames < 3:
        raise InputError("a take of fewer than 3 frames cannot be written back (its root's axes cannot be measured)", source.path)
    trial = _Editor(source.path)
    nudges = np.eye(3)[np.arange(frames) % 3]
    trial.move_root(take, bone, nudges, source)
    for written, data in trial.files(probe, probe):
        with open(written, "wb") as handle:
            handle.write(data)
    moved = _root_world(probe, take, source) - source.root_world  # cm, Y up
    moved_blender = moved / CM_PER_BLENDER_UNIT @ TO_Y_UP
    to_world, residual, *_ = np.linalg.lstsq(nudges, moved_blender, rcond=None)
    fitted = nudges @ to_world
    if np.abs(fitted - moved_blender).max() * CM_PER_BLENDER_UNIT > LANDS_CM / 10 or np.linalg.matrix_rank(to_world) < 3:
        raise InputError(f"the root bone {bone!r} does not move with its translation keys alone (a parent that moves, or "
                         "constraints): its root cannot be written in the file's terms", source.path)
    return to_world.T  # world = to_world @ file translation


def _root_world(path: str, take: str, source: BlenderSource) -> np.ndarray:
    _import(path)
    armature = _armature(path)
    _use_action(armature, take, path)
    motion = armature_motion(armature, path, (source.first_frame, source.first_frame + len(source.root_world) - 1))
    if motion.joint_names != source.bones:
        raise InputError("the file written no longer holds the armature it was read from", path)
    return motion.source.root_world


def _check_lands(staged: str, motion: Motion, source: BlenderSource, path: str) -> None:
    landed = _root_world(staged, source.take, source)
    wanted = motion.global_positions()[:, motion.root]
    off = np.abs(landed - wanted).max()
    if off > LANDS_CM:
        raise InputError(f"the root written lands {off:.3g} cm from the motion's (more than {LANDS_CM} cm); nothing written", path)


def set_root_keys(armature, motion: Motion, first_frame: int) -> None:
    """(For the Blender extension, on the armature in the open scene.) The root bone's
    location keys at every frame from ``first_frame``, so that its head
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
