"""The Blender extension: built, installed as Blender installs it, and run on an armature,
first in a Python that has nothing but ``bpy`` (as a stock Blender's has nothing but its own
modules), then in this one for the sidebar's other choices."""

import importlib.metadata
import json
import os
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
    assert not any(told["before"].values()), told["before"]  # that Python had none of them
    assert told["installed"] == ["FINISHED"] and told["pressed"] == ["FINISHED"]
    for module in ("torch", "rootmotion"):  # both from the wheels the zip brought
        assert told[module].startswith(told["extensions"]), told[module]
    status = [line for line in session.stdout.splitlines() if line.startswith("Info: Hips of walk estimated")]
    assert len(status) == 1 and "model default: non-commercial use only" in status[0] and "CC BY-NC 4.0" in status[0]
    assert "Traceback" not in session.stdout + session.stderr
    assert main(["estimate", str(walk), "-o", str(tmp_path / "cli.fbx")]) == 0
    np.testing.assert_allclose(in_blender, hips(rootmotion.load(tmp_path / "cli.fbx")), atol=0.01)
