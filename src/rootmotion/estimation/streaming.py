"""A BVH file estimated into a BVH file a block of frames at a time: memory stays flat in
the clip's length (an hour of capture costs what a minute does).

Two passes over the file. The first parses blocks of frames as the windows reach them and
runs the same windows, stitching, foot planting and smoothing as
:func:`.estimate.stitched_trajectory`, keeping of every frame only the root's own track (a
few numbers). The second copies the file again with only the root's position channels
rewritten, into a temporary file renamed at the end. The result is the one
:func:`.estimate.estimate` gives on the whole clip.

Files this does not cover go through the whole clip in memory (:func:`estimate_file`
decides): a root without position channels (the header changes), and the rare file
whose root the first block would decide differently from the whole file.
"""

from __future__ import annotations

import os
from typing import Any, NamedTuple

import numpy as np

from ..errors import InputError
from ..formats import BLENDER_SUFFIXES, load, load_motion
from ..formats.bvh import BVHFrames
from ..kinematics.resample import resample_at, sample_times
from ..motion import Motion
from ..units import cm_per_unit, scaled
from .estimate import (estimated_and_reported, feature_function, on_clip_frames, place_root, report_implausible, resolve_estimator,
                       root_track, stitched_and_checked)
from .options import EstimateOptions, options_from

BLOCK_BYTES = 1 << 23  # frame text parsed at a time: 8 MB, about 7,000 frames of a 22-joint rig


class Estimated(NamedTuple):
    """What :func:`estimate_file` wrote: the root's world positions (T, 3) in cm (the file
    holds them in its own unit)."""

    root_positions: np.ndarray
    fps: float
    root: str
    unfamiliar: bool = False  # read as unfamiliar content (EstimateOptions.unfamiliar): contacts from the feet alone


class _NotStreamable(Exception):
    """A file to estimate in memory: its root has no position channels (the header must
    change), the whole file decides another root than its first block, or its Frames count
    is not its number of frame lines (the in-memory reader reads the lines and warns)."""


def estimate_file(source: str | os.PathLike, target: str | os.PathLike, model: Any = None, options: EstimateOptions | None = None,
                  block_bytes: int = BLOCK_BYTES, **changes) -> Estimated:
    """Estimate the root of the motion file ``source`` and write the result to ``target``
    (atomically); BVH to BVH streams. ``options``: an :class:`~.options.EstimateOptions`, or
    keyword ``changes`` to its defaults; with ``fps`` (a header that lies) the file written
    keeps its own header."""
    options = options_from(options, changes)
    estimator = resolve_estimator(model)
    source, target = os.fspath(source), os.fspath(target)
    try:
        return _estimate_file(source, target, estimator, block_bytes, options)
    except InputError as error:
        raise error.about_file(source) from None


def _estimate_file(source: str, target: str, estimator, block_bytes: int, options: EstimateOptions) -> Estimated:
    bvh = lambda path: path.lower().endswith((".bvh", ".bvh.gz"))
    if bvh(source) and bvh(target) and options.root_bone is None:  # a root bone changes the hierarchy: in memory
        try:
            return _estimate_bvh(source, target, estimator, block_bytes, options)
        except _NotStreamable:
            pass
    if options.root_bone is not None and target.lower().endswith(BLENDER_SUFFIXES):
        return _estimate_root_bone(source, target, estimator, options)
    if options.action is not None and source.lower().endswith(BLENDER_SUFFIXES):
        return _estimate_takes(source, target, estimator, options)
    motion = load_motion(source, options.asf)
    scale = cm_per_unit(motion, options.units)  # told once, for the estimate and what it reports
    estimated, checked = estimated_and_reported(motion, estimator, options.replace(units=scale), source)
    estimated.save(target)
    clip_fps = motion.fps if options.fps is None else options.fps
    _, root = scaled(estimated, scale).forward_kinematics([estimated.root])
    return Estimated(root[:, 0], clip_fps, estimated.joint_names[estimated.root], checked.unfamiliar)


def _estimate_root_bone(source: str, target: str, estimator, options: EstimateOptions) -> Estimated:
    """An FBX or glTF take estimated, its travel and facing written on a new root bone above the hips."""
    from ..formats.blender import write_root_bone

    if options.action == "all":
        raise InputError("--root-bone takes one --action at a time", source)
    motion = load(source, action=options.action)
    scale = cm_per_unit(motion, options.units)
    estimated, checked = estimated_and_reported(motion, estimator, options.replace(units=scale, root_bone=None), source)
    write_root_bone(estimated, target, options.root_bone, options.keep_sway)
    _, root = scaled(estimated, scale).forward_kinematics([estimated.root])
    return Estimated(root[:, 0], motion.fps if options.fps is None else options.fps, options.root_bone, checked.unfamiliar)


def _estimate_takes(source: str, target: str, estimator, options: EstimateOptions) -> Estimated:
    """An FBX or glTF file's take ``options.action``, or every take ("all"), estimated and
    written into one file (each take's root keys replaced)."""
    from ..formats.blender import file_takes, write_blender

    takes = file_takes(source) if options.action == "all" else [options.action]
    motions = [load(source, action=take) for take in takes]
    if options.action == "all":
        motions = [m for m in motions if m.source.take is not None and m.num_frames > 1]
    if not motions:
        raise InputError("no action with more than one frame to estimate", source)
    scale = cm_per_unit(motions[0], options.units)
    estimated, checked = zip(*(estimated_and_reported(m, estimator, options.replace(units=scale), source) for m in motions))
    write_blender(list(estimated), target)
    _, root = scaled(estimated[0], scale).forward_kinematics([estimated[0].root])
    return Estimated(root[:, 0], motions[0].fps if options.fps is None else options.fps, estimated[0].joint_names[estimated[0].root],
                     any(c.unfamiliar for c in checked))


def _estimate_bvh(source: str, target: str, estimator, block_bytes: int, options: EstimateOptions) -> Estimated:
    with BVHFrames(source, block_bytes) as frames:
        frames.fps = frames.fps if options.fps is None else float(options.fps)
        if not 0 < frames.frames <= frames.most_frames():
            raise _NotStreamable  # a header that lies: no room made for its count
        features = _StreamedFeatures(frames, estimator, options.joint_map, options.units)
        if not frames.root_has_position_channels():
            raise _NotStreamable  # the root gets position channels: the header changes
        roots, found, unfamiliar = stitched_and_checked(features, estimator, options, frames.fps)
        features.read_to_end()
        if not frames.root_holds() or frames.frames_read != frames.frames:
            raise _NotStreamable
    report_implausible(found, estimator.fps, frames.fps, frames.frames, options, source)
    track = features.track()
    roots = on_clip_frames(roots, estimator.fps, frames.fps, frames.frames)
    world, local = place_root(roots, track, options.keep_start, options.keep_height)
    frames.write_with_root(target, local / features.scale)
    return Estimated(world, frames.fps, features.template.joint_names[frames.root], unfamiliar)


class _StreamedFeatures:
    """A BVH file's features at the estimator's rate, computed from blocks of frames read
    forward as the windows ask for them (``features[a:b]``, never going back before an
    earlier request's start); blocks no window needs again are dropped. Blocks are read in
    centimetres (``scale`` per unit of the file: ``units``, or told from the skeleton)."""

    def __init__(self, frames: BVHFrames, estimator, joint_map=None, units=None):
        self.frames, self.fps = frames, estimator.fps
        self.motions = frames.motions()
        self.buffer: list[Motion] = []  # the blocks read and still needed, from frame self.start on
        self.start = 0
        self.tracks: list[tuple] = []
        self.template = next(self.motions, None)
        if self.template is None:
            raise _NotStreamable  # no frame lines: the whole-file reader says so
        self.scale = cm_per_unit(self.template, units)
        self.template = scaled(self.template, self.scale)
        self.compute, self.joint = feature_function(self.template, estimator, joint_map)
        self._read(self.template)
        self.times = sample_times(frames.frames, frames.fps, estimator.fps)  # clip frame of every model frame

    def __len__(self) -> int:
        return len(self.times)

    def _read(self, motion: Motion | None = None) -> bool:
        if motion is None:
            motion = next(self.motions, None)
            if motion is None:
                return False
            motion = scaled(motion, self.scale)
        if self.frames.frames_read > self.frames.frames:
            raise _NotStreamable  # more frame lines than the header says: read whole (up to the size limit), with a warning
        self.buffer.append(motion)
        self.tracks.append(root_track(motion, self.joint))
        return True

    def read_to_end(self) -> None:
        while self._read():
            self.buffer = self.buffer[-1:]

    def track(self) -> tuple:
        """:func:`.estimate.root_track` of the whole file."""
        original, *others = zip(*self.tracks)
        return np.concatenate(original), *(None if r[0] is None else np.concatenate(r) for r in others)

    def __getitem__(self, frames: slice) -> np.ndarray:
        first, stop, _ = frames.indices(len(self))
        times = self.times[first:stop]
        lowest, highest = int(np.floor(times[0])), min(int(np.ceil(times[-1])) + 1, self.frames.frames - 1)
        while self.start + sum(m.num_frames for m in self.buffer) <= highest and self._read():
            pass
        if self.start + sum(m.num_frames for m in self.buffer) <= highest:
            raise _NotStreamable  # fewer frame lines than the header says
        while self.buffer and self.start + self.buffer[0].num_frames <= lowest:
            self.start += self.buffer.pop(0).num_frames
        block = self._joined()
        if self.fps == self.frames.fps:
            block = block.frames(first - self.start, stop - self.start)
        else:
            block = resample_at(block, times - self.start, self.fps)
        return self.compute(block)

    def _joined(self) -> Motion:
        if len(self.buffer) == 1:
            return self.buffer[0]
        animated = any(m.offsets.ndim == 3 for m in self.buffer)
        offsets = (np.concatenate([np.broadcast_to(m.offsets, (m.num_frames, *m.offsets.shape[-2:])) for m in self.buffer])
                   if animated else self.buffer[0].offsets)
        return self.buffer[0].replace(rotations=np.concatenate([m.rotations for m in self.buffer]),
                                      root_positions=np.concatenate([m.root_positions for m in self.buffer]),
                                      offsets=offsets, source=None)
