"""Where clips come from: the user's files and folders, or the Bandai-Namco data and its split.

A data spec is one of:

- ``bandai-namco`` (the default): the Bandai-Namco capture data, found through
  ``$ROOTMOTION_BANDAI`` or a ``shared/data/bandai-namco`` folder at or above the working
  directory, read with its standard split (``splits/{train,val,test}.txt``);
- a folder with a ``splits/`` subfolder laid out the same way, paths relative to the
  folder (the split applies);
- motion files, folders (searched recursively) or ``.txt`` lists of paths (one a line,
  relative to the list), in which case every clip is used whatever the split.
"""

from __future__ import annotations

import csv
import os
import pathlib
from typing import Iterable, Sequence

from ..errors import InputError
from ..formats import MOTION_SUFFIXES

BANDAI = "bandai-namco"
SPLITS = ("train", "val", "test")


def is_motion_file(path: str | os.PathLike) -> bool:
    return os.fspath(path).lower().endswith(MOTION_SUFFIXES)


def collect_files(paths: Iterable[str | os.PathLike]) -> list[pathlib.Path]:
    """Motion files named by ``paths``: files as given, folders searched, ``.txt`` lists read."""
    found: list[pathlib.Path] = []
    for item in map(pathlib.Path, paths):
        if item.is_dir():
            found += sorted(p for p in item.rglob("*") if p.is_file() and is_motion_file(p))
        elif item.suffix.lower() == ".txt":
            found += _read_list(item)
        elif item.exists() or is_motion_file(item):
            found.append(item)
        else:
            raise InputError("no such file or folder", item)
    return found


def _read_list(path: pathlib.Path, base: pathlib.Path | None = None) -> list[pathlib.Path]:
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"cannot read file list ({error})", path) from None
    base = path.parent if base is None else base
    return [base / line.strip() for line in lines if line.strip() and not line.startswith("#")]


def find_bandai() -> pathlib.Path | None:
    """The Bandai-Namco data folder, or None when this machine has none."""
    override = os.environ.get("ROOTMOTION_BANDAI")
    if override:
        return pathlib.Path(override) if pathlib.Path(override).is_dir() else None
    here = pathlib.Path.cwd().resolve()
    for folder in (here, *here.parents):
        for candidate in (folder / "shared" / "data" / BANDAI, folder / "data" / BANDAI):
            if (candidate / "splits").is_dir():
                return candidate
    return None


def _specs(spec: Sequence[str] | str | None) -> list[str]:
    specs = [spec] if isinstance(spec, (str, os.PathLike)) else list(spec or [BANDAI])
    if specs == [BANDAI]:
        root = find_bandai()
        if root is None:
            raise InputError(f"the {BANDAI} data was not found: set ROOTMOTION_BANDAI or pass --data FOLDER", BANDAI)
        specs = [str(root)]
    return specs


def has_splits(spec: Sequence[str] | str | None = None) -> bool:
    """Whether the data spec names one folder with a standard split (else every split is all of it)."""
    specs = _specs(spec)
    return len(specs) == 1 and (pathlib.Path(specs[0]) / "splits").is_dir()


def resolve(spec: Sequence[str] | str | None = None, split: str | None = None) -> list[pathlib.Path]:
    """The motion files a data spec names, for one split (None: every clip)."""
    if split is not None and split not in SPLITS:
        raise ValueError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    specs = _specs(spec)
    if len(specs) == 1 and (pathlib.Path(specs[0]) / "splits").is_dir():
        root = pathlib.Path(specs[0])
        splits = [split] if split else list(SPLITS)
        return [f for name in splits for f in _read_list(root / "splits" / f"{name}.txt", root)]
    return collect_files(specs)


def contents_of(files: Sequence[pathlib.Path]) -> list[str]:
    """A content label per file (walk, run, ...): from a ``labels.csv`` beside the data when
    there is one, else the second ``_`` field of Bandai-style names, else ``"all"``."""
    labels: dict[str, str] = {}
    for folder in {f.resolve().parent.parent for f in files}:
        table = folder / "labels.csv"
        if table.is_file():
            with open(table, newline="") as handle:
                for row in csv.DictReader(handle):
                    labels[str((folder / row["file"]).resolve())] = row["content"]
    result = []
    for file in files:
        label = labels.get(str(file.resolve()))
        if label is None:
            parts = file.name.split("_")
            label = parts[1] if len(parts) >= 4 and parts[0].startswith("dataset-") else "all"
        result.append(label)
    return result
