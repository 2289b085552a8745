"""Build the Blender extension: a zip that Blender 4.2+ installs (Edit > Preferences > Get
Extensions > Install from Disk, or ``blender --command extension install-file -r
user_default FILE``).

    python -m rootmotion.blender_addon.build [--out dist] [--no-dependencies]

The zip holds the add-on (``extension.py``, as its ``__init__.py``), its ``blender_manifest.toml`` and
the wheels Blender installs with it: rootmotion's own (built from this source tree, the
default model inside) and, unless ``--no-dependencies`` (for a Blender whose Python already
has them, as the ``bpy`` module in a virtual environment does), every package rootmotion
needs at run time, followed down through their own requirements (torch brings sympy,
jinja2, ...), for Blender's Python 3.11 on this platform, at the versions installed here.
Blender brings numpy, so it is left out. The wheels are stored, not deflated: they are zips
already.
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


PYTHON = "3.11"  # Blender 4.2 to 5.0's
BLENDER_BRINGS = {"numpy"}


def _requirement_types():
    try:
        from packaging.markers import default_environment
        from packaging.requirements import Requirement
        from packaging.utils import canonicalize_name
    except ImportError:  # pip vendors it
        from pip._vendor.packaging.markers import default_environment
        from pip._vendor.packaging.requirements import Requirement
        from pip._vendor.packaging.utils import canonicalize_name
    return default_environment, Requirement, canonicalize_name


def runtime_requirements(top: str = "rootmotion") -> list[str]:
    """Every package ``top`` needs at run time in Blender's Python, followed through their
    own requirements (extras left out, markers read for Python 3.11 on this platform), each
    pinned to the version installed here (a package not installed here: its requirement as
    written), without ``top`` itself and what Blender brings."""
    default_environment, Requirement, canonicalize_name = _requirement_types()
    environment = {**default_environment(), "python_version": PYTHON, "python_full_version": f"{PYTHON}.0", "extra": ""}
    seen, pins, pending = {canonicalize_name(top)}, {}, [top]
    while pending:
        for text in importlib.metadata.requires(pending.pop()) or []:
            requirement = Requirement(text)
            name = canonicalize_name(requirement.name)
            if name in seen or name in BLENDER_BRINGS or (requirement.marker and not requirement.marker.evaluate(environment)):
                continue
            seen.add(name)
            try:
                pins[name] = f"{name}=={importlib.metadata.version(name)}"
                pending.append(name)
            except importlib.metadata.PackageNotFoundError:
                pins[name] = f"{name}{requirement.specifier}"
    return sorted(pins.values())


def tagline(licence: str | None) -> str:
    """Blender's one-line description (64 characters at most, no end stop), with the terms of the
    model the sidebar uses unless told otherwise: the code's licence is the manifest's."""
    if licence and licence.startswith("non-commercial"):
        return "Estimate root motion; default model non-commercial" + (" (CC BY-NC)" if "CC BY-NC" in licence else "")
    return "Estimate root motion from an armature's rotations"


def default_licence() -> str | None:
    from ..models.estimator import load_estimator
    from ..pretrained import DEFAULT_CHECKPOINT

    return load_estimator(DEFAULT_CHECKPOINT).licence if DEFAULT_CHECKPOINT.is_file() else None


def manifest(version: str, wheels: list[str], platform_name: str | None, licence: str | None = None) -> str:
    lines = [
        'schema_version = "1.0.0"',
        'id = "rootmotion"',
        f'version = "{version}"',
        'name = "rootmotion"',
        f'tagline = "{tagline(licence)}"',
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
            here = (platform.system(), platform.machine())
            if here not in PLATFORMS:
                raise SystemExit(f"no Blender platform for {here[0]} {here[1]}: build with --no-dependencies "
                                 f"(for {', '.join(' '.join(p) for p in PLATFORMS)})")
            platform_name, tag = PLATFORMS[here]
            pins = runtime_requirements()
            subprocess.run([*pip, "download", "--no-deps", "--only-binary=:all:", "--python-version", PYTHON, "--platform", tag,
                            "-d", str(wheels), *pins], check=True)
        names = sorted(p.name for p in wheels.glob("*.whl"))
        target = out / f"rootmotion-{version}{'-' + platform_name if platform_name else ''}.zip"
        temporary = target.with_suffix(".zip.part")
        with zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.write(HERE / "extension.py", "__init__.py")  # the add-on, as Blender imports it
            archive.writestr("blender_manifest.toml", manifest(version, names, platform_name, default_licence()))
            archive.write(source / "LICENSE", "LICENSE")  # the code's; the default model's terms are in its card
            card = source / "src" / "rootmotion" / "pretrained" / "MODEL_CARD.md"
            if card.is_file():
                archive.write(card, "MODEL_CARD.md")
            for name in names:
                archive.write(wheels / name, f"wheels/{name}", compress_type=zipfile.ZIP_STORED)
        os.replace(temporary, target)
    return target


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="dist", help="folder for the zip (default dist)")
    parser.add_argument("--no-dependencies", action="store_true", help="bundle rootmotion's wheel only (for a Blender whose Python has "
                        "torch, scipy and tqdm)")
    args = parser.parse_args()
    target = build(pathlib.Path(args.out), not args.no_dependencies)
    print(f"{target} ({target.stat().st_size / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
