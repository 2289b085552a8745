"""Resampling to another frame rate: slerp for rotations, linear for positions, and a
cubic spline for a path that is to be differentiated (an estimated root trajectory
brought back onto a clip's own frames).

Frame k of a clip sits at time k / fps. The resampled clip keeps the first frame's time
and covers the same duration, so 30 -> 60 -> 30 fps gives back the original frames.
"""

from __future__ import annotations

import numpy as np

from . import quaternions as quat


def sample_times(num_frames: int, fps: float, target_fps: float, target_frames: int | None = None) -> np.ndarray:
    """Fractional source frame indices at which the target frames fall."""
    if target_frames is None:
        duration = max(num_frames - 1, 0) / fps
        target_frames = int(np.floor(duration * target_fps + 1e-6)) + 1
    return np.clip(np.arange(target_frames) * (fps / target_fps), 0.0, max(num_frames - 1, 0))


def resample_arrays(
    rotations: np.ndarray,
    positions: np.ndarray,
    fps: float,
    target_fps: float,
    target_frames: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Resample time-major ``rotations`` (T, ..., 4) and ``positions`` (T, ..., 3).

    ``target_frames`` fixes the output length (to come back to a clip's own frames exactly).
    """
    return interpolate_arrays(rotations, positions, sample_times(len(rotations), fps, target_fps, target_frames))


def interpolate_arrays(rotations: np.ndarray, positions: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``rotations`` (T, ..., 4) and ``positions`` (T, ..., 3) at fractional frame indices
    ``times`` (in [0, T - 1]): slerp and linear between the two frames around each."""
    lower = np.minimum(np.floor(times).astype(np.int64), max(len(rotations) - 2, 0))
    upper = np.minimum(lower + 1, len(rotations) - 1)
    frac = times - lower
    frac_r = frac.reshape(-1, *([1] * (rotations.ndim - 2)))
    frac_p = frac.reshape(-1, *([1] * (positions.ndim - 1)))
    new_rotations = quat.slerp(rotations[lower], rotations[upper], np.broadcast_to(frac_r, rotations[lower].shape[:-1]))
    new_positions = positions[lower] * (1.0 - frac_p) + positions[upper] * frac_p
    return new_rotations, new_positions


def resample_path(positions: np.ndarray, fps: float, target_fps: float, target_frames: int | None = None) -> np.ndarray:
    """``positions`` (T, 3) at ``target_fps`` through a cubic spline (:func:`path_at`)."""
    return path_at(positions, sample_times(len(positions), fps, target_fps, target_frames))


def path_at(positions: np.ndarray, times: np.ndarray) -> np.ndarray:
    """``positions`` (T, 3) at fractional frame indices ``times`` (in [0, T - 1]) through a
    cubic spline: it passes through every source frame, and on a finer rate its third
    difference has no spike at each source frame, as linear interpolation's has (a
    vibration the motion does not have). Linear under four frames."""
    if len(positions) < 4:
        return interpolate_arrays(np.tile([1.0, 0.0, 0.0, 0.0], (len(positions), 1)), positions, times)[1]
    from scipy.interpolate import CubicSpline

    return CubicSpline(np.arange(len(positions)), positions, axis=0)(times)


def resample(motion, target_fps: float, target_frames: int | None = None):
    """A :class:`~rootmotion.Motion` at ``target_fps`` (animated offsets are resampled linearly too)."""
    if target_fps == motion.fps and target_frames in (None, motion.num_frames):
        return motion
    return resample_at(motion, sample_times(motion.num_frames, motion.fps, target_fps, target_frames), target_fps)


def resample_at(motion, times: np.ndarray, fps: float):
    """The :class:`~rootmotion.Motion` at fractional frame indices ``times`` (in
    [0, T - 1]), as a clip at ``fps``: a stretch of a longer clip can be resampled alone."""
    rotations, root_positions = interpolate_arrays(motion.rotations, motion.root_positions, times)
    offsets = motion.offsets
    if offsets.ndim == 3:
        _, offsets = interpolate_arrays(motion.rotations, offsets, times)
    return motion.replace(fps=float(fps), rotations=rotations, root_positions=root_positions, offsets=offsets)
