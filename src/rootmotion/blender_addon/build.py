"""Build the Blender extension: a zip that Blender 4.2+ installs (Edit > Preferences > Get
Extensions > Install from Disk, or ``blender --command extension install-file -r
user_default FILE``).

    python -m rootmotion.blender_addon.build [--out dist] [--no-dependencies]

The zip holds the add-on (``extension.py``, as its ``__init__.py``), its ``blender_manifest.toml`` and
the wheels Blender installs with it: rootmotion's own (built from this source tree, the
default model inside) and, unless ``--no-dependencies`` (for a Blender whose Python already
has them, as the ``bpy`` module in a virtual environment does), torch and scipy for
Blender's Python 3.11 on this platform, at the versions installed here. Blender brings numpy.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import os
import pathlib
import platform
import subprocess
import sys
import tempfile
import zipfile

HERE = pathlib.Path(__file__).parent
PLATFORMS = {("Linux", "x86_64"): ("linux-x64", "manylinux_2_28_x86_64"), ("Darwin", "arm64"): ("macos-arm64", "macosx_11_0_arm64"),
             ("Windows", "AMD64"): ("windows-x64", "win_amd64")}


def manifest(version: str, wheels: list[str], platform_name: str | None) -> str:
    lines = [
        'schema_version = "1.0.0"',
        'id = "rootmotion"',
        f'version = "{version}"',
        'name = "rootmotion"',
        'tagline = "Estimate the root trajectory of an armature from its rotations"',
        'maintainer = "rootmotion developers"',
        'type = "add-on"',
        'blender_version_min = "4.2.0"',
        'license = ["SPDX:MIT"]',
        'tags = ["Animation"]',
        "wheels = [" + ", ".join(f'"./wheels/{name}"' for name in wheels) + "]",
    ]
    if platform_name:
        lines.append(f'platforms = ["{platform_name}"]')
    lines += ["", "[permissions]", 'files = "Read the model that estimates the root"']
    return "\n".join(lines) + "\n"


def build(out: pathlib.Path, dependencies: bool = True) -> pathlib.Path:
    source = HERE.parents[2]
    if not (source / "pyproject.toml").exists():
        raise SystemExit(f"build from a source checkout of rootmotion (no pyproject.toml above {HERE})")
    version = importlib.metadata.version("rootmotion")
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as folder:
        wheels = pathlib.Path(folder) / "wheels"
        pip = [sys.executable, "-m", "pip", "-q"]
        subprocess.run([*pip, "wheel", "--no-deps", "-w", str(wheels), str(source)], check=True)
        platform_name = None
        if dependencies:
            platform_name, tag = PLATFORMS[(platform.system(), platform.machine())]
            pins = [f"{name}=={importlib.metadata.version(name)}" for name in ("torch", "scipy")]
            subprocess.run([*pip, "download", "--no-deps", "--only-binary=:all:", "--python-version", "3.11", "--platform", tag,
                            "-d", str(wheels), *pins], check=True)
        names = sorted(p.name for p in wheels.glob("*.whl"))
        target = out / f"rootmotion-{version}{'-' + platform_name if platform_name else ''}.zip"
        temporary = target.with_suffix(".zip.part")
        with zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.write(HERE / "extension.py", "__init__.py")  # the add-on, as Blender imports it
            archive.writestr("blender_manifest.toml", manifest(version, names, platform_name))
            for name in names:
                archive.write(wheels / name, f"wheels/{name}")
        os.replace(temporary, target)
    return target


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="dist", help="folder for the zip (default dist)")
    parser.add_argument("--no-dependencies", action="store_true", help="bundle rootmotion's wheel only")
    args = parser.parse_args()
    target = build(pathlib.Path(args.out), not args.no_dependencies)
    print(f"{target} ({target.stat().st_size / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
