"""Where clips come from: the user's files and folders, or the Bandai-Namco data and its split.

A data spec is one of:

- a named set: ``bandai-namco`` (the default), ``hdm05``, ``cmu`` or ``cmu-train``, found as
  a ``shared/data/NAME`` or ``data/NAME`` folder at or above the working directory
  (``$ROOTMOTION_BANDAI`` points at the Bandai-Namco one), read with its split; or a set
  picked by subject from one of them (:data:`BY_SUBJECT`: ``cmu-dance-fight`` for
  validation, ``cmu-salsa`` for training), every clip in the one split it is for;
- a folder with a ``splits/`` subfolder (``splits/{train,val,test}.txt``, paths relative
  to the folder): the split applies;
- motion files, folders (searched recursively) or ``.txt`` lists of paths (one a line,
  relative to the list), in which case every clip is used whatever the split.

Several specs may be given; when every one has a split, each contributes its own.

A ``labels.csv`` in a folder above a clip, with a ``file`` column relative to that folder,
describes the clip: ``content`` (walk, run, ...), and where the file cannot be trusted,
``fps`` (the true frame rate, over a header that lies), ``drop_first`` (leading frames
that are not motion, such as a synthetic rest pose) and ``cm_per_unit`` (the file's unit).
"""

from __future__ import annotations

import csv
import os
import pathlib
from typing import Iterable, Sequence

from ..errors import InputError
from ..suffixes import MOTION_SUFFIXES

BANDAI = "bandai-namco"
# sets picked from a named set's clips by their labels.csv ``subject``, each wholly in one split:
# CMU's Indian dance (94) and karate (135), non-locomotion from another studio than
# Bandai-Namco, held out for validation; the rest of cmu-train (the salsa of 60 and 61) for
# training. The default is trained on cmu-salsa, so cmu-dance-fight is a hold-out for it; the
# open model was trained on the whole of cmu-train, which has seen them.
BY_SUBJECT = {"cmu-dance-fight": ("cmu-train", ("94", "135"), "val"),
              "cmu-salsa": ("cmu-train", ("60", "61"), "train")}
NAMED = (BANDAI, "hdm05", "cmu", "cmu-train", *BY_SUBJECT)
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
    from ..files import read_small_file

    try:
        lines = read_small_file(path, "a file list", 64 << 20).decode().splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"cannot read file list ({error})", path) from None
    base = path.parent if base is None else base
    return [base / line.strip() for line in lines if line.strip() and not line.startswith("#")]


def find_named(name: str) -> pathlib.Path | None:
    """The folder of a named data set (:data:`NAMED`; for a set picked by subject, the
    folder of the set it is picked from), or None when this machine has none."""
    name = BY_SUBJECT[name][0] if name in BY_SUBJECT else name
    override = os.environ.get("ROOTMOTION_BANDAI") if name == BANDAI else None
    if override:
        return pathlib.Path(override) if pathlib.Path(override).is_dir() else None
    here = pathlib.Path.cwd().resolve()
    for folder in (here, *here.parents):
        for candidate in (folder / "shared" / "data" / name, folder / "data" / name):
            if (candidate / "splits").is_dir():
                return candidate
    return None


def find_bandai() -> pathlib.Path | None:
    """The Bandai-Namco data folder, or None when this machine has none."""
    return find_named(BANDAI)


def _specs(spec: Sequence[str] | str | None) -> list[str]:
    specs = [spec] if isinstance(spec, (str, os.PathLike)) else list(spec or [BANDAI])
    found = []
    for item in map(str, specs):
        if item in BY_SUBJECT:
            if find_named(item) is None:
                raise InputError(f"the {BY_SUBJECT[item][0]} data that {item} is picked from was not found: pass --data FOLDER", item)
        elif item in NAMED:
            root = find_named(item)
            if root is None:
                hint = "set ROOTMOTION_BANDAI or " if item == BANDAI else ""
                raise InputError(f"the {item} data was not found: {hint}pass --data FOLDER", item)
            item = str(root)
        found.append(item)
    return found


def has_splits(spec: Sequence[str] | str | None = None) -> bool:
    """Whether every folder the data spec names has a standard split (else every split is all of it)."""
    return all(s in BY_SUBJECT or (pathlib.Path(s) / "splits").is_dir() for s in _specs(spec))


def _by_subject(name: str, split: str | None) -> list[pathlib.Path]:
    """The clips of a set picked by subject (:data:`BY_SUBJECT`) in ``split``: all of them in
    the split the set is for (and in every split, None), none in the others."""
    source, subjects, own_split = BY_SUBJECT[name]
    if split not in (None, own_split):
        return []
    files = _split_files(find_named(source), SPLITS)  # found: _specs checked it
    return [f for f, row in zip(files, labels_of(files)) if row.get("subject") in subjects]


def _split_files(root: pathlib.Path, splits: Sequence[str]) -> list[pathlib.Path]:
    return [f for name in splits for f in _read_list(root / "splits" / f"{name}.txt", root)]


def resolve(spec: Sequence[str] | str | None = None, split: str | None = None) -> list[pathlib.Path]:
    """The motion files a data spec names, for one split (None: every clip)."""
    if split is not None and split not in SPLITS:
        raise ValueError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    specs = _specs(spec)
    if not has_splits(specs):
        return collect_files(specs)
    splits = [split] if split else list(SPLITS)
    return [f for root in specs for f in (_by_subject(root, split) if root in BY_SUBJECT else _split_files(pathlib.Path(root), splits))]


def labels_of(files: Sequence[pathlib.Path]) -> list[dict[str, str]]:
    """The ``labels.csv`` row of each file (empty where none describes it): the nearest
    such table in a folder above the file whose ``file`` column names it."""
    tables: dict[pathlib.Path, dict[str, dict[str, str]]] = {}
    result = []
    for file in files:
        resolved = file.resolve()
        row: dict[str, str] = {}
        for folder in resolved.parents:
            if folder not in tables:
                table = folder / "labels.csv"
                rows: dict[str, dict[str, str]] = {}
                if table.is_file():
                    with open(table, newline="") as handle:
                        rows = {str((folder / r["file"]).resolve()): r for r in csv.DictReader(handle) if r.get("file")}
                tables[folder] = rows
            if str(resolved) in tables[folder]:
                row = tables[folder][str(resolved)]
                break
        result.append(row)
    return result


def contents_of(files: Sequence[pathlib.Path]) -> list[str]:
    """A content label per file (walk, run, ...): from a ``labels.csv`` above the data when
    one names it, else the second ``_`` field of Bandai-style names, else ``"all"``."""
    result = []
    for file, row in zip(files, labels_of(files)):
        label = row.get("content")
        if not label:
            parts = file.name.split("_")
            label = parts[1] if len(parts) >= 4 and parts[0].startswith("dataset-") else "all"
        result.append(label)
    return result
