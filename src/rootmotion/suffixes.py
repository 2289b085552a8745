"""Motion-file names: the suffixes rootmotion reads and writes and the format each one names.
Imports nothing, so that errors, files and every format can know them."""

from __future__ import annotations

BLENDER_SUFFIXES = (".fbx", ".glb", ".gltf")  # read and written through Blender (:mod:`rootmotion.formats.blender`)
MOTION_SUFFIXES = (".bvh.gz", ".bvh", ".amc.gz", ".amc", ".npz", *BLENDER_SUFFIXES)
_FORMATS = {".bvh": "bvh", ".bvh.gz": "bvh", ".amc": "amc", ".amc.gz": "amc", ".npz": "amass",
            **{suffix: "blender" for suffix in BLENDER_SUFFIXES}}


def strip_motion_suffix(path: str) -> str:
    """``path`` without its motion-file extension (``walk.bvh.gz`` -> ``walk``)."""
    for suffix in MOTION_SUFFIXES:
        if path.lower().endswith(suffix):
            return path[: -len(suffix)]
    return path


def format_name(path: str) -> str | None:
    """The format a motion file's name says (``bvh``, ``amc``, ``amass`` or ``blender``), None
    for any other name."""
    lowered = path.lower()
    return next((_FORMATS[suffix] for suffix in MOTION_SUFFIXES if lowered.endswith(suffix)), None)


def names_gzip(path: str) -> bool:
    """Whether ``path`` names a gzip-compressed file (``.gz``): what is written there is
    compressed. (Reading never trusts the name: gzip is detected by content.)"""
    return path.lower().endswith(".gz")
