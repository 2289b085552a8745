"""The Blender extension: built, installed as Blender installs it, and run on an armature,
first in a Python that has nothing but ``bpy`` (as a stock Blender's has nothing but its own
modules), then in this one for the sidebar's other choices."""

import importlib.metadata
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import pytest

os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="blender-"))  # bpy writes its settings there
bpy = pytest.importorskip("bpy")

import rootmotion  # noqa: E402
from rootmotion import procedural  # noqa: E402
from rootmotion.cli import main  # noqa: E402

# Run by a Python with bpy alone: install the zip with Blender's own installer (which unpacks
# the wheels into the extensions' site-packages, as Blender does), press the button, and
# write down what came of it.
STOCK_SESSION = """
import importlib.util, json, sys
package, clip, out = sys.argv[1:]
before = {name: importlib.util.find_spec(name) is not None for name in ("rootmotion", "torch", "scipy", "tqdm", "typing_extensions", "sympy")}
import bpy
bpy.ops.wm.read_homefile(use_empty=True)
installed = bpy.ops.extensions.package_install_files(filepath=package, repo="user_default", enable_on_install=True)
bpy.ops.import_scene.fbx(filepath=clip)
armature = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
bpy.context.view_layer.objects.active = armature
pressed = bpy.ops.rootmotion.estimate_root()
import numpy, rootmotion, torch
from rootmotion.formats.blender import armature_motion
motion = armature_motion(armature, clip)
numpy.save(out + "/hips.npy", motion.global_positions()[:, motion.root])
with open(out + "/session.json", "w") as file:
    json.dump({"before": before, "installed": sorted(installed), "pressed": sorted(pressed), "torch": torch.__file__,
               "rootmotion": rootmotion.__file__, "extensions": bpy.utils.user_resource("EXTENSIONS")}, file)
"""


def hips(motion):
    return motion.global_positions()[:, motion.root]


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """A procedural walk as FBX, made by Blender's own BVH importer and FBX exporter."""
    folder = tmp_path_factory.mktemp("extension")
    procedural.walk_clip(seconds=3.0).motion.save(folder / "walk.bvh")
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.import_anim.bvh(filepath=str(folder / "walk.bvh"), update_scene_fps=True, global_scale=0.01)  # cm -> Blender's metres
    bpy.ops.export_scene.fbx(filepath=str(folder / "walk.fbx"), bake_anim_simplify_factor=0.0, add_leaf_bones=False)
    return folder / "walk.fbx"


@pytest.fixture(scope="module")
def bpy_alone(tmp_path_factory):
    """A fresh virtual environment with bpy (the version installed here) and nothing else;
    ROOTMOTION_BPY_ALONE names the Python of one made before instead."""
    if os.environ.get("ROOTMOTION_BPY_ALONE"):
        yield os.environ["ROOTMOTION_BPY_ALONE"]
        return
    folder = tmp_path_factory.mktemp("bpy-alone")
    subprocess.run([sys.executable, "-m", "venv", str(folder / "venv")], check=True)
    python = str(folder / "venv" / "bin" / "python")
    subprocess.run([python, "-m", "pip", "install", "-q", "--no-compile", f"bpy=={importlib.metadata.version('bpy')}"],
                   check=True, timeout=1800, stdout=subprocess.DEVNULL)
    yield python
    shutil.rmtree(folder, ignore_errors=True)  # 1.5 GB


def test_the_full_extension_runs_in_a_python_with_only_bpy_and_agrees_with_the_command_line(walk, bpy_alone, tmp_path, capfd):
    """The zip with every dependency bundled, installed by Blender's installer into a Python
    that has bpy alone (no torch, scipy, tqdm, typing_extensions, ...), estimates on the
    armature what `rootmotion estimate` gives on its file, and names the model's terms."""
    from rootmotion.blender_addon.build import build

    package = build(tmp_path / "dist")
    blender = tmp_path / "blender"  # the bpy-alone session's user folder: its extensions and their wheels
    environment = {name: value for name, value in os.environ.items() if not name.startswith("PYTHON")}
    environment["BLENDER_USER_RESOURCES"] = str(blender)
    try:
        session = subprocess.run([bpy_alone, "-I", "-c", STOCK_SESSION, str(package), str(walk), str(tmp_path)], env=environment,
                                 capture_output=True, text=True, timeout=1800)
        assert session.returncode == 0, session.stderr[-3000:]
        told = json.loads((tmp_path / "session.json").read_text())
        in_blender = np.load(tmp_path / "hips.npy")
    finally:
        shutil.rmtree(blender, ignore_errors=True)  # torch unpacked: 1 GB
        package.unlink()  # 240 MB
    assert not any(told["before"].values()), told["before"]  # that Python had none of them
    assert told["installed"] == ["FINISHED"] and told["pressed"] == ["FINISHED"]
    for module in ("torch", "rootmotion"):  # both from the wheels the zip brought
        assert told[module].startswith(told["extensions"]), told[module]
    status = [line for line in session.stdout.splitlines() if line.startswith("Info: Hips of walk estimated")]
    assert len(status) == 1 and "model default: non-commercial use only" in status[0] and "CC BY-NC 4.0" in status[0]
    assert "Traceback" not in session.stdout + session.stderr
    assert main(["estimate", str(walk), "-o", str(tmp_path / "cli.fbx")]) == 0
    np.testing.assert_allclose(in_blender, hips(rootmotion.load(tmp_path / "cli.fbx")), atol=0.01)


@pytest.fixture(scope="module")
def extension(tmp_path_factory):
    """The extension without its dependencies (this Python has them), installed and enabled:
    its module, as Blender imported it."""
    from rootmotion.blender_addon.build import build

    package = build(tmp_path_factory.mktemp("dist"), dependencies=False)
    bpy.ops.wm.read_homefile(use_empty=True)
    assert bpy.ops.extensions.package_install_files(filepath=str(package), repo="user_default", enable_on_install=True) == {"FINISHED"}
    return sys.modules["bl_ext.user_default.rootmotion"]


def _armature_from(path):
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.import_scene.fbx(filepath=str(path))
    armature = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
    bpy.context.view_layer.objects.active = armature
    return armature


def _status(capfd) -> list[str]:
    return [line for line in capfd.readouterr().out.splitlines() if line.startswith("Info: ")]


def test_an_armature_animated_by_nla_strips_alone_is_estimated_through_its_strips_action(walk, extension, tmp_path, capfd):
    from rootmotion.formats.blender import armature_motion

    assert main(["estimate", str(walk), "-o", str(tmp_path / "cli.fbx")]) == 0
    armature = _armature_from(walk)
    animation = armature.animation_data
    action = animation.action
    animation.nla_tracks.new().strips.new("walking", int(action.frame_range[0]), action)
    animation.action = None  # the animation is in the strip alone
    capfd.readouterr()
    assert bpy.ops.rootmotion.estimate_root() == {"FINISHED"}
    status = _status(capfd)
    assert len(status) == 1 and f"NLA strip 'walking': action '{action.name}'" in status[0], status
    assert animation.action is None and animation.use_nla  # the strip plays it, as before
    animation.action = action
    in_blender = armature_motion(armature, str(walk))
    np.testing.assert_allclose(hips(in_blender), hips(rootmotion.load(tmp_path / "cli.fbx")), atol=0.01)


def test_the_sidebar_names_the_bones_of_a_rig_whose_names_do_not_tell_as_a_joint_map_does(walk, extension, tmp_path):
    from rootmotion.formats.blender import armature_motion

    armature = _armature_from(walk)
    parts = {"hips": "Hips", "left_foot": "Foot_L", "right_foot": "Foot_R", "head": "Head", "left_hand": "Hand_L", "right_hand": "Hand_R"}
    names = {bone.name: f"b{number:02d}" for number, bone in enumerate(armature.data.bones)}
    for bone in list(armature.data.bones):
        bone.name = names[bone.name]  # Blender renames the keys' channels with them
    bpy.ops.export_scene.fbx(filepath=str(tmp_path / "plain.fbx"), bake_anim_simplify_factor=0.0, add_leaf_bones=False)
    joint_map = {part: names[bone] for part, bone in parts.items()}
    (tmp_path / "map.json").write_text(json.dumps(joint_map))
    assert main(["estimate", str(tmp_path / "plain.fbx"), "-o", str(tmp_path / "cli.fbx"), "--joint-map", str(tmp_path / "map.json")]) == 0
    armature = _armature_from(tmp_path / "plain.fbx")
    with pytest.raises(RuntimeError, match="cannot be matched") as refused:
        bpy.ops.rootmotion.estimate_root()
    assert len(str(refused.value).strip().splitlines()) == 1 and "Rig fields" in str(refused.value)
    settings = bpy.context.scene.rootmotion
    for part, bone in joint_map.items():
        setattr(settings, part, bone)
    try:
        assert bpy.ops.rootmotion.estimate_root() == {"FINISHED"}
    finally:
        for part in joint_map:
            setattr(settings, part, "")
    in_blender = armature_motion(armature, str(tmp_path / "plain.fbx"))
    np.testing.assert_allclose(hips(in_blender), hips(rootmotion.load(tmp_path / "cli.fbx")), atol=0.01)


def test_the_models_offered_are_those_rootmotion_ships_each_with_its_terms(walk, extension, tmp_path, monkeypatch, capfd):
    """A model added beside the default appears in the sidebar's list with no change to it, and
    the status line names the terms of the one used."""
    import torch

    from rootmotion import pretrained
    from rootmotion.models.estimator import load_estimator

    shipped = tmp_path / "pretrained"
    shipped.mkdir()
    shutil.copy(pretrained.DEFAULT_CHECKPOINT, shipped / "default.pt")
    other = load_estimator(pretrained.DEFAULT_CHECKPOINT)
    other.licence = "commercial use allowed: trained on procedural walks"
    torch.save(other.checkpoint(), shipped / "open.pt")
    monkeypatch.setattr(pretrained, "__file__", str(shipped / "__init__.py"))
    monkeypatch.setattr(extension, "_shipped", None)
    offered = {item[0]: item[2] for item in extension._model_items(None, bpy.context)}
    assert offered.keys() == {"default", "open", extension.CHECKPOINT}
    assert offered["default"].startswith("non-commercial use only") and offered["open"] == other.licence
    _armature_from(walk)
    bpy.context.scene.rootmotion.model = "open"
    capfd.readouterr()
    try:
        assert bpy.ops.rootmotion.estimate_root() == {"FINISHED"}
    finally:
        bpy.context.scene.rootmotion.model = "default"
    status = _status(capfd)
    assert len(status) == 1 and status[0].endswith(f"model open: {other.licence}")


def test_the_manifest_states_the_codes_licence_and_the_description_the_models(tmp_path):
    import tomllib
    import zipfile

    from rootmotion.blender_addon.build import build

    built = build(tmp_path, dependencies=False)
    with zipfile.ZipFile(built) as package:
        manifest = tomllib.loads(package.read("blender_manifest.toml").decode())
        assert {"LICENSE", "MODEL_CARD.md", "__init__.py"} <= set(package.namelist())
    validator = pathlib.Path(bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli", "blender_ext.py")  # Blender's own
    checked = subprocess.run([sys.executable, str(validator), "validate", str(built)], capture_output=True, text=True)
    assert checked.returncode == 0 and "Success" in checked.stdout, checked.stdout + checked.stderr
    assert manifest["license"] == ["SPDX:MIT"]
    assert manifest["tagline"] == "Estimate root motion; default model non-commercial (CC BY-NC)" and len(manifest["tagline"]) <= 64


def test_the_full_build_bundles_what_rootmotion_needs_at_run_time_followed_down_but_numpy():
    from rootmotion.blender_addon.build import runtime_requirements

    names = {pin.split("=")[0] for pin in runtime_requirements()}
    assert {"torch", "scipy", "tqdm", "typing-extensions", "sympy", "mpmath", "jinja2", "markupsafe", "networkx", "fsspec", "filelock"} <= names
    assert "numpy" not in names and "rootmotion" not in names and "pytest" not in names  # Blender's own; itself; an extra's
    assert all("==" in pin for pin in runtime_requirements())  # the versions installed here


def test_errors_in_the_operator_are_one_line(walk, extension):
    armature = _armature_from(walk)
    armature.animation_data_clear()
    with pytest.raises(RuntimeError) as no_animation:
        bpy.ops.rootmotion.estimate_root()
    assert str(no_animation.value).strip() == "Error: walk: the armature has no animation (no action, no NLA strip)"
    armature = _armature_from(walk)
    bpy.context.scene.rootmotion.hips = "Pelvis"
    try:
        with pytest.raises(RuntimeError) as no_bone:
            bpy.ops.rootmotion.estimate_root()
    finally:
        bpy.context.scene.rootmotion.hips = ""
    assert str(no_bone.value).strip() == "Error: walk: no bone named 'Pelvis' in the armature"


def test_the_root_the_sidebar_names_carries_the_travel_and_the_hips_land_where_the_command_line_puts_them(walk, extension, tmp_path):
    from rootmotion.formats.blender import armature_motion

    assert main(["estimate", str(walk), "-o", str(tmp_path / "cli.fbx")]) == 0
    armature = _armature_from(walk)
    top = armature.data.bones[0].name  # the BVH's joint_Root, above the hips, which the reading takes to be still
    assert armature_motion(armature, str(walk)).joint_names[armature_motion(armature, str(walk)).root] == "Hips"
    bpy.context.scene.rootmotion.root_bone = top
    try:
        assert bpy.ops.rootmotion.estimate_root() == {"FINISHED"}
    finally:
        bpy.context.scene.rootmotion.root_bone = ""
    in_blender, command_line = armature_motion(armature, str(walk)), rootmotion.load(tmp_path / "cli.fbx")
    assert in_blender.joint_names[in_blender.root] == top  # the travel is on it now
    position = lambda motion, name: motion.global_positions()[:, motion.joint_names.index(name)]
    np.testing.assert_allclose(position(in_blender, "Hips"), position(command_line, "Hips"), atol=0.01)


PEER_FBX = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "peer-fbx"


@pytest.mark.skipif(not PEER_FBX.is_dir(), reason=f"peer FBX files not found at {PEER_FBX}")
def test_naming_the_hips_estimates_a_maya_rig_whose_ik_control_bone_is_read_as_its_root(extension, tmp_path):
    """The Maya kenney character: its top moving bones are IK controls beside the body's; the
    reader takes the body's (the one with the most bones below it), and named in the
    sidebar, the hips themselves carry the estimate."""
    import gzip

    clip = tmp_path / "kenney.fbx"
    clip.write_bytes(gzip.decompress((PEER_FBX / "ufbx__ufbx__data__maya_kenney_character_7700_binary.fbx.gz").read_bytes()))
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.import_scene.fbx(filepath=str(clip))
    armature = max((o for o in bpy.context.scene.objects if o.type == "ARMATURE"), key=lambda o: len(o.data.bones))
    bpy.context.view_layer.objects.active = armature
    def hips_locations():  # the hips in the world, metres
        scene = bpy.context.scene
        return np.array([scene.frame_set(frame) or tuple(armature.matrix_world @ armature.pose.bones["Hips"].head)
                         for frame in range(1, 18)])

    before = hips_locations()
    assert bpy.ops.rootmotion.estimate_root() == {"FINISHED"}  # on the body's own root, not an IK control
    unnamed = hips_locations()
    assert np.abs(unnamed - before).max() > 1e-3  # the hips moved with the estimate
    bpy.context.scene.rootmotion.hips = "Hips"
    try:
        assert bpy.ops.rootmotion.estimate_root() == {"FINISHED"}
    finally:
        bpy.context.scene.rootmotion.hips = ""
    assert np.abs(hips_locations() - before).max() > 1e-3  # named, they carry the estimate too


def test_the_sidebars_unfamiliar_content_keys_what_the_command_lines_unfamiliar_writes(walk, extension, tmp_path):
    from rootmotion.formats.blender import armature_motion

    assert main(["estimate", str(walk), "--unfamiliar", "-o", str(tmp_path / "cli.fbx")]) == 0
    armature = _armature_from(walk)
    bpy.context.scene.rootmotion.unfamiliar = "on"
    try:
        assert bpy.ops.rootmotion.estimate_root() == {"FINISHED"}
    finally:
        bpy.context.scene.rootmotion.unfamiliar = "auto"
    in_blender, command_line = armature_motion(armature, str(walk)), rootmotion.load(tmp_path / "cli.fbx")
    hips = lambda motion: motion.global_positions()[:, motion.joint_names.index("Hips")]
    np.testing.assert_allclose(hips(in_blender), hips(command_line), atol=0.01)
    assert main(["estimate", str(walk), "--no-unfamiliar", "-o", str(tmp_path / "familiar.fbx")]) == 0
    assert not np.allclose(hips(rootmotion.load(tmp_path / "familiar.fbx")), hips(command_line), atol=0.01)
