"""Motion I/O: ``load`` and ``save`` pick the format from the file name.

BVH (``.bvh``, ``.bvh.gz``), Acclaim AMC with its ASF skeleton (``.amc``, ``.amc.gz``; see
:mod:`.asf`), AMASS (``.npz``), and FBX and glTF through Blender (``.fbx``, ``.glb``,
``.gltf``; :mod:`.blender`, the ``blender`` extra). Writes are atomic: the data goes to a
temporary file in the target folder, which is renamed over the target only when complete,
so an interrupted or failed write never leaves a partial file.
"""

from __future__ import annotations

import contextlib
import gzip
import os
import shutil
import tempfile
from typing import BinaryIO, Iterator

from ..errors import InputError
from ..motion import Motion

BLENDER_SUFFIXES = (".fbx", ".glb", ".gltf")  # read and written through Blender (:mod:`.blender`)
MOTION_SUFFIXES = (".bvh.gz", ".bvh", ".amc.gz", ".amc", ".npz", *BLENDER_SUFFIXES)


def strip_motion_suffix(path: str) -> str:
    """``path`` without its motion-file extension (``walk.bvh.gz`` -> ``walk``)."""
    for suffix in MOTION_SUFFIXES:
        if path.lower().endswith(suffix):
            return path[: -len(suffix)]
    return path


def text_bytes(data: bytes | str, kind: str) -> bytes:
    """``data`` as bytes, refused in one line when it cannot be a ``kind`` text file (empty,
    or binary)."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    if not data.strip():
        raise InputError("empty file")
    if b"\x00" in data:
        raise InputError(f"binary data, not {kind} text file")
    return data


def _format_of(path: str) -> str:
    lowered = path.lower()
    if lowered.endswith((".bvh", ".bvh.gz")):
        return "bvh"
    if lowered.endswith((".amc", ".amc.gz")):
        return "amc"
    if lowered.endswith(".npz"):
        return "amass"
    if lowered.endswith(BLENDER_SUFFIXES):
        return "blender"
    if lowered.endswith((".asf", ".asf.gz")):
        raise InputError("an ASF file holds only a skeleton: load its .amc motion file (the ASF is found beside it)", path)
    raise InputError("unknown motion format (expected .bvh, .bvh.gz, .amc, .amc.gz, .npz, .fbx, .glb or .gltf)", path)


def load(path: str | os.PathLike, **options) -> Motion:
    """Read a motion file. Bad input raises :class:`~rootmotion.errors.InputError`.

    AMC files take ``asf=`` (the skeleton file, else it is looked for beside the AMC) and
    ``fps=`` (AMC files do not say; 120 unless given); FBX and glTF files take ``action=``
    (the take to read, by name; default the file's first)."""
    path = os.fspath(path)
    kind = _format_of(path)
    if kind == "amc":
        from .asf import read_amc

        return read_amc(path, **options)
    if kind == "blender":
        from .blender import read_blender

        return read_blender(path, **options)
    if options:
        raise TypeError(f"options {', '.join(sorted(options))} apply to AMC, FBX and glTF files only")
    if kind == "bvh":
        from .bvh import read_bvh

        return read_bvh(path)
    from .amass import read_amass

    return read_amass(path)


def load_motion(path: str | os.PathLike, asf: str | os.PathLike | None = None) -> Motion:
    """:func:`load`, an AMC file with the skeleton file ``asf`` where given (``--asf``); other
    formats hold their skeleton and ignore it, so that one option serves a folder of any."""
    return load(path, asf=asf) if asf is not None and _format_of(os.fspath(path)) == "amc" else load(path)


def save(motion: Motion, path: str | os.PathLike, **options) -> None:
    """Write ``motion`` to ``path`` in the format its name says (``.bvh``, ``.bvh.gz``,
    ``.amc``, ``.amc.gz`` for a motion read from ASF/AMC, ``.npz``)."""
    path = os.fspath(path)
    kind = _format_of(path)
    if kind == "bvh":
        from .bvh import write_bvh

        write_bvh(motion, path, **options)
    elif kind == "amc":
        from .asf import write_amc

        write_amc(motion, path, **options)
    elif kind == "blender":
        from .blender import write_blender

        write_blender(motion, path, **options)
    else:
        from .amass import write_amass

        write_amass(motion, path, **options)


def check_finite(values, what: str, path: str | os.PathLike) -> None:
    """Refuse to write a non-finite number: a file with NaN in it is garbage that looks done."""
    import numpy as np

    if not np.isfinite(values).all():
        raise InputError(f"{what} has non-finite values (NaN or infinity); nothing written", path)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write(path, text.encode("utf-8"))


def atomic_write(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    with atomic_file(path) as file:
        file.write(data)


@contextlib.contextmanager
def atomic_files(path: str | os.PathLike) -> Iterator[str]:
    """A path to hand a tool that writes ``path`` by name, and maybe files beside it that the
    first names (glTF's ``.bin``): in a temporary folder beside ``path``. When the block ends
    without an error everything written there moves beside ``path``, ``path`` itself last;
    the folder goes either way (Ctrl-C too)."""
    path = os.fspath(path)
    folder, name = os.path.dirname(os.path.abspath(path)), os.path.basename(path)
    staging = tempfile.mkdtemp(prefix=".rootmotion-", dir=folder)
    try:
        yield os.path.join(staging, name)
        for written in sorted(os.listdir(staging), key=lambda other: other == name):
            os.replace(os.path.join(staging, written), os.path.join(folder, written))
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike, compress: bool = False) -> Iterator[BinaryIO]:
    """A binary file to write ``path`` through: a temporary file in the same folder, renamed
    over ``path`` when the block ends without an error, removed otherwise (Ctrl-C too).
    ``compress``: gzip what is written."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    descriptor, temporary = tempfile.mkstemp(prefix=".rootmotion-", suffix=".part", dir=folder)
    try:
        os.chmod(temporary, 0o666 & ~_umask())  # mkstemp's 0600 would hide the output from everyone else
        with os.fdopen(descriptor, "wb") as file:
            if compress:
                with gzip.GzipFile(fileobj=file, mode="wb", compresslevel=6, mtime=0) as packed:
                    yield packed  # type: ignore[misc]
            else:
                yield file
        os.replace(temporary, path)
    except BaseException:  # KeyboardInterrupt included: never leave the part file behind
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise
