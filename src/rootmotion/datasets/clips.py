"""Preprocessed clips: features and root trajectories of many files, cached, and windows over them.

Preprocessing (read, resample to the model's frame rate, forward kinematics, features) is
the slow part of every run, so its result is cached in ``$ROOTMOTION_CACHE`` (default
``~/.cache/rootmotion``) under a key made of the files (path, size, modification time), the
settings and the feature version: a repeated run loads one .npz instead of parsing again.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import pathlib
import sys
import zipfile
from typing import Sequence

import numpy as np

from ..errors import InputError, RootmotionError
from ..features import cut_windows, motion_features, window_starts, window_targets
from ..features.rigs import Rig, rig_features
from ..formats import atomic_write, load
from ..kinematics import resample
from ..motion import Motion
from ..units import scaled
from .sources import contents_of, labels_of

# Bump when anything that shapes cached clips changes (readers, resampling, features).
CACHE_VERSION = 8


@dataclasses.dataclass
class Clips:
    """Frames of many clips laid end to end; clip ``i`` is ``frames[starts[i]:starts[i+1]]``."""

    files: list[str]
    contents: list[str]
    joint_names: list[str]  # the root and the joints below it: the features' skeleton
    parents: np.ndarray  # (J,) their parents, as indices into joint_names (-1 for the root)
    offsets: np.ndarray  # (J, 3) their offsets in the first clip (cm): the rig's rest pose
    fps: float
    features: np.ndarray  # (F, 4J + 3(J-1)) float32
    root_positions: np.ndarray  # (F, 3) float32, world, cm
    starts: np.ndarray  # (clips + 1,) int64
    # the same roots on each clip's own frames, at its own rate: where derivatives are measured
    native_fps: np.ndarray  # (clips,) float64
    native_root_positions: np.ndarray  # (F', 3) float32, world, cm
    native_starts: np.ndarray  # (clips + 1,) int64

    def __len__(self) -> int:
        return len(self.files)

    def clip(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """Features and root positions of one clip."""
        frames = slice(self.starts[index], self.starts[index + 1])
        return self.features[frames], self.root_positions[frames]

    def native_roots(self, index: int) -> np.ndarray:
        """Root positions (T', 3) of one clip on its own frames, at ``native_fps[index]``."""
        return self.native_root_positions[self.native_starts[index] : self.native_starts[index + 1]]

    def lengths(self) -> np.ndarray:
        return np.diff(self.starts)


def cache_folder() -> pathlib.Path:
    return pathlib.Path(os.environ.get("ROOTMOTION_CACHE", pathlib.Path.home() / ".cache" / "rootmotion"))


def _cache_key(files: Sequence[pathlib.Path], fps: float, rows: list[dict[str, str]], rig: dict | None) -> str:
    entries = []
    for file in files:
        stat = file.stat()
        entries.append([str(file.resolve()), stat.st_size, stat.st_mtime_ns])
    blob = json.dumps({"version": CACHE_VERSION, "fps": fps, "files": entries, "labels": rows, "rig": rig}).encode()
    return hashlib.sha256(blob).hexdigest()[:24]


def as_labelled(motion: Motion, row: dict[str, str]) -> Motion:
    """The clip as its ``labels.csv`` row says it is (:mod:`.sources`): its true frame rate,
    without the leading frames that are not motion, in centimetres (the unit factor the
    reader has not applied already: an ASF reader converts its own units, BVH is read as
    it is)."""
    if row.get("fps"):
        motion = motion.replace(fps=float(row["fps"]))
    if row.get("drop_first") and int(row["drop_first"]) > 0:
        motion = motion.frames(int(row["drop_first"]), motion.num_frames)
    if row.get("cm_per_unit"):
        scale = float(row["cm_per_unit"]) / getattr(motion.source, "cm_per_unit", 1.0)
        if abs(scale - 1.0) > 1e-9:
            motion = scaled(motion, scale)
    return motion


def first_rig(files: Sequence[pathlib.Path], fps: float) -> Rig | None:
    """The rig of the first readable clip of ``files`` (None if there is none): what a new
    positions-only model reads, the clips on other rigs put onto it."""
    for file, row in zip(files, labels_of(files)):
        try:
            motion = as_labelled(load(file), row)
        except RootmotionError:
            continue
        subtree, names, parents = motion.skeleton_below_root()
        offsets = motion.rest_offsets()[subtree]
        return Rig(names, [int(p) for p in parents], np.linalg.norm(offsets, axis=-1).tolist(), offsets.tolist())
    return None


def preprocess(
    files: Sequence[str | os.PathLike],
    fps: float = 60.0,
    cache: bool = True,
    progress: bool = True,
    rig: Rig | None = None,
) -> Clips:
    """Features and root trajectories of ``files`` at ``fps``, each clip as its
    ``labels.csv`` row says it is (:func:`as_labelled`).

    A bad file is reported on stderr and skipped. Without ``rig`` every clip must share one
    skeleton (the joints from the root down): a file that differs raises an InputError
    naming the joints. With ``rig``, clips on other skeletons are put onto it by
    :func:`rootmotion.features.rigs.rig_features` (joint positions only: for models that
    read no rotations), so that capture from several studios trains and scores one model.
    """
    files = [pathlib.Path(f) for f in files]
    missing = [f for f in files if not f.is_file()]
    if missing:
        raise InputError("no such file", missing[0])
    if not files:
        raise InputError("no motion files to preprocess")
    rows = labels_of(files)
    key = _cache_key(files, fps, rows, None if rig is None else rig.description())
    cached = cache_folder() / f"clips-{key}.npz"
    if cache and cached.is_file():
        try:
            return _load_cache(cached)
        except (OSError, ValueError, KeyError, zipfile.BadZipFile):
            pass  # unreadable cache: rebuild it
    features, roots, native_roots, native_fps, kept, joint_names, reference = [], [], [], [], [], None, None
    from tqdm import tqdm

    for file, row in tqdm(list(zip(files, rows)), desc="preprocessing", unit="clip", disable=not progress, file=sys.stderr):
        try:
            native = as_labelled(load(file), row)
            motion = resample(native, fps)
            subtree, names, clip_parents = motion.skeleton_below_root()
            if rig is not None and names != rig.joint_names:
                clip_features, clip_roots = rig_features(motion, rig)
                clip_native_roots = rig_features(native, rig)[1] if native is not motion else clip_roots
            else:
                clip_features, clip_roots = motion_features(motion)
                clip_native_roots = native.global_positions()[:, native.root] if native is not motion else clip_roots
        except RootmotionError as error:
            print(f"skipped: {error}", file=sys.stderr)
            continue
        if rig is not None:
            names, clip_parents = rig.joint_names, np.array(rig.parents)
        if joint_names is None:
            joint_names, reference, parents = names, file, clip_parents
            offsets = motion.rest_offsets()[subtree] if rig is None or rig.offsets is None else np.asarray(rig.offsets)
        elif names != joint_names:
            differ = sorted(set(names) ^ set(joint_names)) or ["(same names, other order)"]
            raise InputError(f"skeleton differs from {reference}: joints {', '.join(differ)}", file)
        features.append(clip_features.astype(np.float32))
        roots.append(clip_roots.astype(np.float32))
        native_roots.append(clip_native_roots.astype(np.float32))
        native_fps.append(native.fps)
        kept.append(file)
    if not kept:
        raise InputError("every file was unreadable", files[0])
    clips = Clips(
        files=[str(f) for f in kept],
        contents=contents_of(kept),
        joint_names=joint_names,
        parents=parents,
        offsets=offsets,
        fps=float(fps),
        features=np.concatenate(features),
        root_positions=np.concatenate(roots),
        starts=np.cumsum([0] + [len(f) for f in features]).astype(np.int64),
        native_fps=np.array(native_fps, dtype=np.float64),
        native_root_positions=np.concatenate(native_roots),
        native_starts=np.cumsum([0] + [len(r) for r in native_roots]).astype(np.int64),
    )
    if cache:
        try:
            _save_cache(clips, cached)
        except OSError as error:
            print(f"warning: cannot write the preprocessing cache {cached} ({error.strerror or error})", file=sys.stderr)
    return clips


def _save_cache(clips: Clips, path: pathlib.Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    arrays = {f.name: getattr(clips, f.name) for f in dataclasses.fields(Clips)}
    arrays = {k: (np.array(v) if isinstance(v, list) else v) for k, v in arrays.items()}
    np.savez(buffer, **arrays)
    atomic_write(path, buffer.getvalue())


def _load_cache(path: pathlib.Path) -> Clips:
    with np.load(path, allow_pickle=False) as data:
        return Clips(
            files=data["files"].tolist(),
            contents=data["contents"].tolist(),
            joint_names=data["joint_names"].tolist(),
            parents=data["parents"],
            offsets=data["offsets"],
            fps=float(data["fps"]),
            features=data["features"],
            root_positions=data["root_positions"],
            starts=data["starts"],
            native_fps=data["native_fps"],
            native_root_positions=data["native_root_positions"],
            native_starts=data["native_starts"],
        )


class WindowDataset:
    """Windows of ``length`` frames every ``stride`` frames over :class:`Clips`, as a
    map-style torch dataset: item ``i`` is ``(features (N, C), target (N, 3), mask (N,))``
    float32, float32, bool tensors, the target made relative to the window's first frame."""

    def __init__(self, clips: Clips, length: int = 256, stride: int = 16):
        self.clips, self.length, self.stride = clips, length, stride
        index = [
            np.stack([np.full(len(starts), clip), starts], axis=1)
            for clip, starts in ((c, window_starts(n, length, stride)) for c, n in enumerate(clips.lengths()))
        ]
        self.index = np.concatenate(index)  # (W, 2): clip, first frame

    def __len__(self) -> int:
        return len(self.index)

    def window(self, item: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The numpy arrays of window ``item``."""
        clip, start = self.index[item]
        features, roots = self.clips.clip(clip)
        (window_features,), mask = cut_windows(features, np.array([start]), self.length)
        (window_roots,), _ = cut_windows(roots, np.array([start]), self.length)
        target = window_targets(window_roots) * mask[0, :, None]
        return window_features, target.astype(np.float32), mask[0]

    def __getitem__(self, item: int):
        import torch

        features, target, mask = self.window(item)
        return torch.from_numpy(features), torch.from_numpy(target), torch.from_numpy(mask)

    def content(self, item: int) -> str:
        return self.clips.contents[self.index[item, 0]]
