"""Motion I/O: ``load`` and ``save`` pick the format from the file name.

BVH (``.bvh``, ``.bvh.gz``), Acclaim AMC with its ASF skeleton (``.amc``, ``.amc.gz``; see
:mod:`.asf`), AMASS (``.npz``), and FBX and glTF through Blender (``.fbx``, ``.glb``,
``.gltf``; :mod:`.blender`, the ``blender`` extra). Reads are bounded and writes atomic
(:mod:`rootmotion.files`, whose names are also importable from here).
"""

from __future__ import annotations

import os

from .. import motion as _motion
from ..errors import InputError
from ..files import (  # noqa: F401  (the package's names before the files had a module of their own)
    BOM, DEFAULT_MAX_FILE_MB, MAX_LINE_BYTES, DecodedReader, atomic_file, atomic_files, atomic_write, atomic_write_text,
    check_finite, check_regular_file, longest_line, max_file_bytes, open_regular, read_small_file, read_text_file, text_bytes,
    too_large, too_long_line,
)
from ..motion import Motion
from ..suffixes import BLENDER_SUFFIXES, MOTION_SUFFIXES, format_name, strip_motion_suffix  # noqa: F401


def _format_of(path: str) -> str:
    kind = format_name(path)
    if kind is not None:
        return kind
    if path.lower().endswith((".asf", ".asf.gz")):
        raise InputError("an ASF file holds only a skeleton: load its .amc motion file (the ASF is found beside it)", path)
    raise InputError("unknown motion format (expected .bvh, .bvh.gz, .amc, .amc.gz, .npz, .fbx, .glb or .gltf)", path)


def load(path: str | os.PathLike, **options) -> Motion:
    """Read a motion file. Bad input raises :class:`~rootmotion.errors.InputError`.

    AMC files take ``asf=`` (the skeleton file, else it is looked for beside the AMC) and
    ``fps=`` (AMC files do not say; 120 unless given); FBX and glTF files take ``action=``
    (the take to read, by name; default the file's first)."""
    path = os.fspath(path)
    kind = _format_of(path)
    check_regular_file(path)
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


_motion.use_writer(save)  # Motion.save writes through save, which the core type cannot import
