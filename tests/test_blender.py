"""FBX and glTF through Blender (the blender extra): read, estimate, write only the root's translation."""

import os
import tempfile

import numpy as np
import pytest

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="blender-"))  # bpy writes its settings there
bpy = pytest.importorskip("bpy")

import rootmotion  # noqa: E402
from rootmotion import InputError, procedural  # noqa: E402
from rootmotion.cli import main  # noqa: E402


@pytest.fixture(scope="module")
def clips(tmp_path_factory):
    """A procedural walk as BVH, and as FBX, GLB and glTF made from it by Blender's own BVH importer
    and exporters (as another tool would hand them over)."""
    folder = tmp_path_factory.mktemp("blender")
    walk = procedural.walk_clip(seconds=3.0).motion
    walk.save(folder / "walk.bvh")
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.import_anim.bvh(filepath=str(folder / "walk.bvh"), update_scene_fps=True, global_scale=0.01)  # cm -> Blender's metres
    bpy.ops.export_scene.fbx(filepath=str(folder / "walk.fbx"), bake_anim_simplify_factor=0.0, add_leaf_bones=False)
    bpy.ops.export_scene.gltf(filepath=str(folder / "walk.glb"))
    bpy.ops.export_scene.gltf(filepath=str(folder / "walk.gltf"), export_format="GLTF_SEPARATE")  # walk.gltf names walk.bin
    return walk, folder


def _same_joints(motion, other):
    names = [n for n in motion.joint_names if n in other.joint_names]
    return [motion.joint_names.index(n) for n in names], [other.joint_names.index(n) for n in names]


@pytest.mark.parametrize("suffix", [".fbx", ".glb"])
def test_reads_the_armature_as_the_bvh_it_came_from(clips, suffix):
    walk, folder = clips
    motion = rootmotion.load(folder / f"walk{suffix}")
    assert motion.fps == 60.0 and motion.num_frames == walk.num_frames and motion.joint_names[motion.root] == "Hips"
    assert motion.units == "cm"
    ours, theirs = _same_joints(motion, walk)
    assert len(ours) >= 21  # every joint Blender kept
    np.testing.assert_allclose(motion.global_positions()[:, ours], walk.global_positions()[:, theirs], atol=0.01)


@pytest.mark.parametrize("suffix", [".fbx", ".glb"])
def test_estimate_changes_only_the_roots_translation(clips, suffix, capsys):
    _, folder = clips
    source = folder / f"walk{suffix}"
    assert main(["estimate", str(source), "--jobs", "1"]) == 0
    before, after = rootmotion.load(source), rootmotion.load(folder / f"walk-root{suffix}")
    expected = rootmotion.estimate(before)
    assert after.joint_names == before.joint_names and after.num_frames == before.num_frames
    np.testing.assert_allclose(np.abs((after.rotations * before.rotations).sum(-1)), 1.0, atol=1e-6)  # rotations as they were
    body = [j for j in range(before.num_joints) if j != before.root]  # the root's offset is unused: its translation is
    np.testing.assert_allclose(after.offsets[body], before.offsets[body], atol=2e-3)  # FBX holds float32: 1e-4 cm of noise
    np.testing.assert_allclose(after.global_positions()[:, after.root], expected.global_positions()[:, expected.root], atol=0.01)
    assert np.abs(after.root_positions - before.root_positions).max() > 1.0  # it did change


def test_in_place_writes_the_fbx_back(clips, tmp_path, capsys):
    _, folder = clips
    assert main(["in-place", str(folder / "walk.fbx"), "-o", str(tmp_path / "still.fbx")]) == 0
    before, still = rootmotion.load(folder / "walk.fbx"), rootmotion.load(tmp_path / "still.fbx")
    np.testing.assert_allclose(still.root_positions[:, [0, 2]], before.root_positions[:1, [0, 2]].repeat(len(before.root_positions), 0), atol=0.01)
    np.testing.assert_allclose(still.root_positions[:, 1], before.root_positions[:, 1], atol=0.01)  # heights kept


def test_a_separate_gltf_lands_with_its_buffer_and_nothing_else(clips, tmp_path, capsys):
    """glTF's separate form is two files, the .gltf naming its .bin: both land under the
    output's name, readable as any other output, and no temporary file is left."""
    import json

    _, folder = clips
    assert main(["estimate", str(folder / "walk.gltf"), "-o", str(tmp_path / "out.gltf"), "--jobs", "1"]) == 0
    assert sorted(os.listdir(tmp_path)) == ["out.bin", "out.gltf"]
    assert [buffer["uri"] for buffer in json.loads((tmp_path / "out.gltf").read_text())["buffers"]] == ["out.bin"]
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(tmp_path / "out.gltf").st_mode & 0o777 == 0o666 & ~umask
    after, expected = rootmotion.load(tmp_path / "out.gltf"), rootmotion.estimate(rootmotion.load(folder / "walk.gltf"))
    np.testing.assert_allclose(after.global_positions()[:, after.root], expected.global_positions()[:, expected.root], atol=0.01)


def test_an_interrupted_blender_write_leaves_nothing(clips, tmp_path, monkeypatch):
    from rootmotion.formats.blender import read_blender

    _, folder = clips
    motion = read_blender(folder / "walk.gltf")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        motion.save(tmp_path / "out.gltf")
    assert os.listdir(tmp_path) == []


def test_bad_files_are_one_line(clips, tmp_path, capsys):
    walk, _ = clips
    (tmp_path / "junk.fbx").write_text("not an FBX file\n")
    assert main(["estimate", str(tmp_path / "junk.fbx")]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "junk.fbx" in error[0] and "Traceback" not in error[0]
    assert not (tmp_path / "junk-root.fbx").exists()
    with pytest.raises(InputError, match="write BVH instead"):
        walk.save(tmp_path / "walk.fbx")


def test_the_extension_installs_and_agrees_with_the_command_line(clips, tmp_path, capsys):
    """The zip built by one command installs into Blender headless; its operator on the
    selected armature puts the same root under it as `rootmotion estimate` on the file."""
    from rootmotion.blender_addon.build import build
    from rootmotion.formats.blender import armature_motion

    _, folder = clips
    package = build(tmp_path / "dist", dependencies=False)
    bpy.ops.wm.read_homefile(use_empty=True)
    assert bpy.ops.extensions.package_install_files(filepath=str(package), repo="user_default", enable_on_install=True) == {"FINISHED"}
    assert main(["estimate", str(folder / "walk.fbx"), "-o", str(tmp_path / "cli.fbx")]) == 0
    assert main(["estimate", str(folder / "walk.fbx"), "-o", str(tmp_path / "network.fbx"), "--ground", "network"]) == 0
    bpy.ops.import_scene.fbx(filepath=str(folder / "walk.fbx"))
    armature = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    bpy.context.view_layer.objects.active = armature
    assert bpy.ops.rootmotion.estimate_root() == {"FINISHED"}
    in_blender = armature_motion(armature, str(folder / "walk.fbx"))
    bpy.context.scene.rootmotion.flat_ground = False  # the sidebar's switch is the command line's --ground network
    assert bpy.ops.rootmotion.estimate_root() == {"FINISHED"}
    on_network_ground = armature_motion(armature, str(folder / "walk.fbx"))
    hips = lambda motion: motion.global_positions()[:, motion.root]
    command_line, from_command_line = rootmotion.load(tmp_path / "cli.fbx"), rootmotion.load(tmp_path / "network.fbx")  # (each empties the scene)
    np.testing.assert_allclose(hips(in_blender), hips(command_line), atol=0.01)
    np.testing.assert_allclose(np.abs((in_blender.rotations * command_line.rotations).sum(-1)), 1.0, atol=1e-6)
    np.testing.assert_allclose(hips(on_network_ground), hips(from_command_line), atol=0.01)
    assert np.abs(hips(on_network_ground) - hips(in_blender)).max() > 0.1  # the switch changed something
