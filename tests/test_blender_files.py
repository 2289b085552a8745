"""FBX and glTF written back change only the root: the input's rest pose, every other bone's
keys, every other take and every name as they were, checked per bone, key and frame, on
files made here with bpy (a Mixamo-named armature-only FBX, a skinned mesh, a glTF with two
actions at 24 fps) and on the peer files of ../shared/data/peer-fbx where present."""

import gzip
import os
import pathlib
import shutil
import tempfile

import numpy as np
import pytest

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="blender-"))  # bpy writes its settings there
bpy = pytest.importorskip("bpy")

import rootmotion  # noqa: E402
from rootmotion import procedural  # noqa: E402
from rootmotion.cli import main  # noqa: E402
from rootmotion.formats import fbxbin  # noqa: E402

from conftest import DATA  # noqa: E402

PEER = DATA.parent / "peer-fbx"


def _armature_from_walk(folder, fps, prefix="", seconds=2.0):
    """Blender's armature of a procedural walk (its BVH imported), bones named with ``prefix``,
    without the walk's joint_Root: the hips at the top, as Mixamo has them."""
    walk = procedural.walk_clip(seconds=seconds, fps=fps).motion
    walk.save(folder / f"walk{fps}.bvh")
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.import_anim.bvh(filepath=str(folder / f"walk{fps}.bvh"), update_scene_fps=True, global_scale=0.01)
    armature = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    armature.name = "Armature"
    bpy.context.view_layer.objects.active = armature
    bpy.ops.object.mode_set(mode="EDIT")
    armature.data.edit_bones.remove(armature.data.edit_bones["joint_Root"])
    bpy.ops.object.mode_set(mode="OBJECT")
    for bone in armature.data.bones:
        bone.name = prefix + bone.name
    first, last = armature.animation_data.action.frame_range
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = int(first), int(last)
    return armature


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """name -> path of the files made with bpy."""
    folder = tmp_path_factory.mktemp("made")
    armature = _armature_from_walk(folder, 30, "mixamorig:")
    armature.animation_data.action.name = "mixamo.com"
    bpy.ops.export_scene.fbx(filepath=str(folder / "mixamo.fbx"), bake_anim_simplify_factor=0.0, add_leaf_bones=False)

    armature = _armature_from_walk(folder, 60)
    bpy.ops.mesh.primitive_cube_add(size=0.3, location=(0, 0, 1.0))
    cube = bpy.context.object
    cube.data.materials.append(bpy.data.materials.new("Skin"))
    cube.parent = armature
    cube.modifiers.new("Armature", "ARMATURE").object = armature
    cube.vertex_groups.new(name="Hips").add(list(range(len(cube.data.vertices))), 1.0, "REPLACE")
    bpy.ops.export_scene.fbx(filepath=str(folder / "skinned.fbx"), bake_anim_simplify_factor=0.0, add_leaf_bones=False)
    bpy.ops.export_scene.gltf(filepath=str(folder / "skinned.glb"))

    armature = _armature_from_walk(folder, 24)
    walk = armature.animation_data.action
    walk.name = "walk"
    stand = walk.copy()
    stand.name = "stand"
    from bpy_extras import anim_utils

    for curve in anim_utils.action_get_channelbag_for_slot(stand, stand.slots[0]).fcurves:
        for point in list(curve.keyframe_points)[20:][::-1]:
            curve.keyframe_points.remove(point)
    for action in (walk, stand):
        armature.animation_data.nla_tracks.new().strips.new(action.name, 1, action)
    armature.animation_data.action = None
    bpy.ops.export_scene.gltf(filepath=str(folder / "actions.glb"), export_animation_mode="ACTIONS")
    return {path.name: path for path in folder.iterdir() if path.suffix in (".fbx", ".glb")}


def blender_view(path):
    """What Blender reads of a file: each bone's rest matrix, every action's every F-curve's
    keys (time, value), and the names of its meshes, materials and vertex groups."""
    from bpy_extras import anim_utils

    from rootmotion.formats.blender import _armature, _import

    _import(str(path))
    armature = _armature(str(path))
    rest = {bone.name: np.array(bone.matrix_local) for bone in armature.data.bones}
    keys = {}
    for action in bpy.data.actions:
        for slot in action.slots:
            bag = anim_utils.action_get_channelbag_for_slot(action, slot)
            for curve in bag.fcurves if bag else []:
                co = np.empty(2 * len(curve.keyframe_points), dtype=np.float32)
                curve.keyframe_points.foreach_get("co", co)
                keys[(action.name, curve.data_path, curve.array_index)] = co.reshape(-1, 2)
    objects = bpy.context.scene.objects
    names = {"meshes": sorted(o.name for o in objects if o.type == "MESH"), "materials": sorted(m.name for m in bpy.data.materials),
             "vertex groups": sorted(g.name for o in objects for g in getattr(o, "vertex_groups", []))}
    return rest, keys, names


def assert_only_the_root_changed(source, written, root, changed_takes):
    """``written`` is ``source`` but for the root bone's location keys in ``changed_takes``."""
    rest, keys, names = blender_view(source)
    rest_after, keys_after, names_after = blender_view(written)
    assert names_after == names
    assert rest_after.keys() == rest.keys()
    for bone in rest:
        np.testing.assert_array_equal(rest_after[bone], rest[bone], err_msg=f"rest pose of {bone}")
    root_location = f'pose.bones["{root}"].location'
    assert {a for a, _, _ in keys_after} == {a for a, _, _ in keys}  # the same actions, by the same names
    assert set(keys_after) >= set(keys)
    for key, value in keys.items():
        if key[1] != root_location:
            np.testing.assert_array_equal(keys_after[key], value, err_msg=str(key))  # same times and values
    for key in set(keys_after) - set(keys):
        assert key[1] == root_location
    if path_is_fbx(source):
        assert_fbx_objects_kept(source, written, root)
    assert os.path.getsize(written) <= 1.2 * os.path.getsize(source) + 4096  # the new keys only
    for take in rootmotion.load(source).source.takes:
        before, after = rootmotion.load(source, action=take), rootmotion.load(written, action=take)
        assert after.joint_names == before.joint_names and after.num_frames == before.num_frames
        np.testing.assert_allclose(np.abs((after.rotations * before.rotations).sum(-1)), 1.0, atol=1e-6)  # every joint, every frame
        body = [j for j in range(before.num_joints) if j != before.root]
        np.testing.assert_allclose(np.broadcast_to(after.offsets, before.offsets.shape)[..., body, :], before.offsets[..., body, :], atol=2e-3)
        if take not in changed_takes:
            np.testing.assert_allclose(after.global_positions(), before.global_positions(), atol=1e-3)


def path_is_fbx(path):
    return str(path).lower().endswith(".fbx")


def assert_fbx_objects_kept(source, written, root):
    """Every FBX node but the root's translation curves byte for byte as it was."""
    read = lambda path: fbxbin.parse(pathlib.Path(path).read_bytes())
    before, after = read(source), read(written)
    for node in before.nodes:
        if node.name not in (b"Objects", b"Connections"):
            assert after.top(node.name) == node, node.name
    scene_before, scene_after = fbxbin.Scene(before), fbxbin.Scene(after)
    model = scene_before.model(root)
    root_curves = {curve for layer_id in scene_before.objects for curve in _root_curves(scene_before, model, layer_id)}
    for identifier, node in scene_before.objects.items():
        if identifier not in root_curves:
            assert scene_after.objects[identifier] == node, fbxbin.object_name(node)
    assert set(scene_after.links) >= set(scene_before.links)


def _root_curves(scene, model, layer):
    node = scene.translation_node(model, layer)
    return [] if node is None else list(scene.curves(node).values())


def test_an_fbx_written_unchanged_is_the_same_bytes(made, tmp_path):
    data = made["mixamo.fbx"].read_bytes()
    assert fbxbin.write(fbxbin.parse(data)) == data


@pytest.mark.parametrize("name", ["mixamo.fbx", "skinned.fbx", "skinned.glb"])
def test_estimate_changes_only_the_roots_keys(made, name, tmp_path, capsys):
    source = made[name]
    written = tmp_path / f"out-{name}"
    assert main(["estimate", str(source), "-o", str(written), "--jobs", "1"]) == 0
    before = rootmotion.load(source)
    root = before.joint_names[before.root]
    assert_only_the_root_changed(source, written, root, {before.source.take})
    after, expected = rootmotion.load(written), rootmotion.estimate(before)
    np.testing.assert_allclose(after.global_positions()[:, after.root], expected.global_positions()[:, expected.root], atol=0.01)
    assert np.abs(after.root_positions - before.root_positions).max() > 1.0  # it did change


def test_an_armature_only_fbx_keeps_its_rest_pose(made, tmp_path, capsys):
    """Blender's exporter wrote the last frame as an armature-only file's rest pose."""
    assert main(["in-place", str(made["mixamo.fbx"]), "-o", str(tmp_path / "still.fbx")]) == 0
    rest, _, _ = blender_view(made["mixamo.fbx"])
    rest_after, _, _ = blender_view(tmp_path / "still.fbx")
    for bone in rest:
        np.testing.assert_array_equal(rest_after[bone], rest[bone])


def test_a_glb_with_two_actions_at_24_fps_keeps_the_other_action_and_its_rate(made, tmp_path, capsys):
    source = made["actions.glb"]
    motion = rootmotion.load(source)
    assert motion.fps == 24.0 and motion.source.takes == ("stand", "walk")
    assert main(["estimate", str(source), "--action", "walk", "-o", str(tmp_path / "out.glb"), "--jobs", "1"]) == 0
    assert_only_the_root_changed(source, tmp_path / "out.glb", "Hips", {"walk"})
    walk, stand = rootmotion.load(tmp_path / "out.glb", action="walk"), rootmotion.load(tmp_path / "out.glb", action="stand")
    assert walk.fps == 24.0 and walk.num_frames == rootmotion.load(source, action="walk").num_frames
    assert stand.num_frames == rootmotion.load(source, action="stand").num_frames == 20


def test_a_skinned_glb_keeps_its_mesh_and_only_the_roots_keys_change(made, tmp_path, capsys):
    source = made["skinned.glb"]
    assert main(["in-place", str(source), "-o", str(tmp_path / "still.glb")]) == 0
    assert_only_the_root_changed(source, tmp_path / "still.glb", "Hips", {rootmotion.load(source).source.take})


PEER_FILES = (sorted(PEER.glob("*.gz")) + sorted(PEER.glob("*/*.gltf"))) if PEER.is_dir() else []


def _unpacked(packed, folder):
    if packed.suffix == ".gltf":
        shutil.copytree(packed.parent, folder / packed.parent.name)
        return folder / packed.parent.name / packed.name
    target = folder / packed.name[: -len(".gz")]
    target.write_bytes(gzip.decompress(packed.read_bytes()))
    return target


@pytest.mark.skipif(not PEER_FILES, reason=f"peer files not found at {PEER}")
@pytest.mark.parametrize("command", ["estimate", "in-place", "root-bone"])
@pytest.mark.parametrize("packed", PEER_FILES, ids=lambda path: path.name.split("__")[-1].split(".")[0])
def test_a_peer_file_is_written_with_only_its_root_changed_or_refused_in_one_line(packed, command, tmp_path, capsys):
    source = _unpacked(packed, tmp_path)
    written = tmp_path / "out" / ("written" + "".join(source.suffixes))
    arguments = {"estimate": ["estimate", "--jobs", "1"], "in-place": ["in-place"], "root-bone": ["estimate", "--jobs", "1", "--root-bone", "root"]}
    code = main([*arguments[command], str(source), "-o", str(written)])
    error = capsys.readouterr().err.strip().splitlines()
    if code == 2:
        assert len(error) == 1 and source.name in error[0] and "Traceback" not in error[0], error
        assert not written.exists()
        return
    assert code == 0 and not [line for line in error if not line.startswith("warning: ")], error  # a plausibility warning may say what it saw
    before = rootmotion.load(source)
    hips = before.joint_names[before.root]
    if command != "root-bone":
        assert_only_the_root_changed(source, written, hips, {before.source.take})
        return
    after = rootmotion.load(written, action=before.source.take)
    assert after.parents[after.joint_names.index(hips)] == after.joint_names.index("root")
    rest, keys, names = blender_view(source)
    rest_after, keys_after, names_after = blender_view(written)
    assert names_after == names
    for bone in rest:
        np.testing.assert_allclose(rest_after[bone], rest[bone], atol=1e-5, err_msg=f"rest pose of {bone}")
    for key, value in keys.items():  # every bone's keys but the hips' in the take estimated
        if f'pose.bones["{hips}"]' not in key[1]:
            np.testing.assert_array_equal(keys_after[key], value, err_msg=str(key))


def test_a_quadruped_is_refused_not_estimated(tmp_path, capsys):
    """Godot's Fox: two back legs with feet, front legs that read as arms, a level spine."""
    fox = next((p for p in PEER_FILES if "Fox" in p.name), None)
    if fox is None:
        pytest.skip("the Fox is not among the peer files")
    source = _unpacked(fox, tmp_path)
    assert main(["estimate", str(source), "-o", str(tmp_path / "fox.glb"), "--jobs", "1"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "not a biped" in error[0] and source.name in error[0]


def test_an_ik_control_beside_the_body_is_not_taken_for_its_root(tmp_path, capsys):
    """Maya's kenney character: foot controls at the top of the hierarchy before the hips'."""
    kenney = next((p for p in PEER_FILES if "kenney" in p.name), None)
    if kenney is None:
        pytest.skip("the kenney character is not among the peer files")
    motion = rootmotion.load(_unpacked(kenney, tmp_path))
    assert motion.joint_names[motion.root] == "HipsCtrl" and "Hips" in motion.joint_names[motion.root:motion.root + 2]


@pytest.mark.parametrize("name", ["actions.glb", "mixamo.fbx", "skinned.fbx"])
def test_root_motion_is_a_root_bone_above_the_hips_and_comes_off_again(made, name, tmp_path, capsys):
    """Unreal's convention: a bone named root at the top, the hips its child, on the ground
    under them and turned with the body; the walk's sway left on the hips; other actions as
    they were; in place again, the travel comes off the bone exactly (0.01 cm)."""
    from rootmotion.estimation.rootbone import lateral_sway

    source, written = made[name], tmp_path / f"rm-{name}"
    if name == "mixamo.fbx":  # in place first, as Mixamo hands it over: in place -> root motion -> in place
        assert main(["in-place", str(source), "-o", str(tmp_path / "inplace.fbx")]) == 0
        source = tmp_path / "inplace.fbx"
    take = "walk" if name == "actions.glb" else rootmotion.load(source).source.take
    assert main(["estimate", str(source), "--root-bone", "root", "--action", take, "-o", str(written), "--jobs", "1"]) == 0
    before = rootmotion.load(source, action=take)
    after = rootmotion.load(written, action=take)
    bone, hips = after.joint_names.index("root"), after.joint_names.index(before.joint_names[before.root])
    assert after.parents[hips] == bone and after.parents[bone] == -1
    world = after.global_positions()
    expected = rootmotion.estimate(before)
    np.testing.assert_allclose(world[:, [after.joint_names.index(n) for n in before.joint_names]], expected.global_positions(), atol=0.01)
    np.testing.assert_allclose(world[:, bone, 1], world[0, bone, 1], atol=0.01)  # on the ground
    turns = after.forward_kinematics()[0][:, bone]
    np.testing.assert_allclose(turns[:, [1, 3]], 0.0, atol=1e-5)  # a turn about Y only
    assert np.linalg.norm(world[-1, bone] - world[0, bone]) > 100  # the travel is on it
    assert lateral_sway(world[:, bone], after.fps) < 0.2 * lateral_sway(world[:, hips], after.fps)
    rest, _, _ = blender_view(source)
    rest_after, _, _ = blender_view(written)
    for bone_name in rest:  # the rest pose as it was, the new bone at the hips' parent's frame
        np.testing.assert_allclose(rest_after[bone_name], rest[bone_name], atol=1e-5)
    if name == "actions.glb":
        stand_before, stand_after = rootmotion.load(source, action="stand"), rootmotion.load(written, action="stand")
        ours = [stand_after.joint_names.index(n) for n in stand_before.joint_names]
        np.testing.assert_allclose(stand_after.global_positions()[:, ours], stand_before.global_positions(), atol=1e-3)
    assert os.path.getsize(written) <= 1.2 * os.path.getsize(source)

    # in place again: the travel comes off the root bone exactly, the body follows
    still_path = tmp_path / f"still-{name}"
    assert main(["in-place", str(written), "--root-bone", "root", "--action", take, "-o", str(still_path)]) == 0
    still = rootmotion.load(still_path, action=take)
    travel = world[:, bone] - world[:1, bone]
    np.testing.assert_allclose(still.global_positions(), world - travel[:, None], atol=0.01)




def test_in_place_of_every_action_writes_them_all_into_one_file(made, tmp_path, capsys):
    source, written = made["actions.glb"], tmp_path / "still.glb"
    assert main(["in-place", str(source), "--action", "all", "-o", str(written)]) == 0
    assert_only_the_root_changed(source, written, "Hips", {"walk", "stand"})
    for take in ("walk", "stand"):
        hips = rootmotion.load(written, action=take).global_positions()[:, 0]
        np.testing.assert_allclose(hips[:, [0, 2]], hips[:1, [0, 2]].repeat(len(hips), 0), atol=0.01)


def test_inspect_lists_every_action_with_its_frames_and_rate(made, capsys):
    assert main(["inspect", str(made["actions.glb"])]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "(action stand)" in lines[0]
    assert [line.split(":")[0].strip() for line in lines[1:]] == ["action stand", "action walk"]
    assert all("at 24 fps" in line for line in lines[1:])
