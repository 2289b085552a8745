"""Covering a clip of any length with overlapping windows and stitching their estimates.

A model answers per window, with the root's horizontal position relative to the window's
first frame. Laid end to end, windows would each jump back to the origin. Instead window
k+1 is placed where the trajectory so far already is: shifted horizontally by the mean
difference over the frames the two share, then cross-faded over that overlap. Heights are
absolute and are cross-faded as they are. The result is one continuous trajectory with
no seam larger than the motion's own frame-to-frame steps.

Windows are consumed one batch at a time, and ``features`` may compute its frames only
when sliced (:class:`rootmotion.estimation.estimate.ClipFeatures`), so memory stays flat in
the clip's length.
"""

from __future__ import annotations

import functools
import math
from typing import Callable, Iterator

import numpy as np

from ..features import HORIZONTAL, cut_windows, window_starts


def default_hop(length: int) -> int:
    """Frames between window starts: half a window, so every frame is seen by two windows.
    Larger hops cost the dance and karate capture most (``docs/measurements.md``, "Speed as ratios")."""
    return max(length // 2, 1)


def batches_of_windows(features, length: int, hop: int, batch_size: int) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Batches ``(starts, windows (B, length, C), masks (B, length))`` covering every frame.

    ``features`` is (T, C): an array, or anything with ``len`` whose slices are arrays.
    """
    starts = window_starts(len(features), length, hop)
    for first in range(0, len(starts), batch_size):
        chunk = starts[first : first + batch_size]
        block = np.asarray(features[int(chunk[0]) : int(chunk[-1]) + length])  # the frames these windows need
        windows, masks = cut_windows(block, chunk - chunk[0], length)
        yield chunk, windows, masks


def stitch_windows(
    predict: Callable[[np.ndarray, np.ndarray], np.ndarray],
    features,
    length: int,
    hop: int,
    batch_size: int = 64,
) -> np.ndarray:
    """Root positions (T, 3) for a whole clip from a per-window ``predict(windows, masks)``
    that returns (B, length, 3) with X and Z relative to each window's first frame; any
    further channels (contact probabilities) are cross-faded like the heights."""
    if not 0 < hop < length:
        raise ValueError(f"the hop between windows must be positive and shorter than the window ({length}), got {hop}")
    frames = len(features)
    roots = None
    covered = 0  # frames [0, covered) hold the trajectory so far
    for starts, windows, masks in batches_of_windows(features, length, hop, batch_size):
        estimates = predict(windows, masks)
        if roots is None:
            roots = np.zeros((frames, estimates.shape[-1]))
        for start, estimate in zip(starts.tolist(), estimates):
            end = min(start + length, frames)
            estimate = np.asarray(estimate[: end - start], dtype=np.float64)
            overlap = max(covered - start, 0)
            if overlap:
                shared = slice(start, start + overlap)
                shift = (roots[shared][:, HORIZONTAL] - estimate[:overlap, HORIZONTAL]).mean(axis=0)
                estimate[:, HORIZONTAL] += shift
                fade = (np.arange(1, overlap + 1) / (overlap + 1))[:, None]
                roots[shared] = (1.0 - fade) * roots[shared] + fade * estimate[:overlap]
            roots[start + overlap : end] = estimate[overlap:]
            covered = max(covered, end)
    return roots


def smooth_trajectory(positions: np.ndarray, sigma: float) -> np.ndarray:
    """``positions`` (T, 3) through a Gaussian of ``sigma`` frames, the ends held (not
    mirrored, so a clip's first and last positions do not bend).

    Why: a network's per-frame answers vibrate (the paper's complaint)."""
    if sigma <= 0 or len(positions) < 2:
        return positions
    reach = int(math.ceil(3 * sigma))
    kernel = np.exp(-0.5 * (np.arange(-reach, reach + 1) / sigma) ** 2)
    kernel /= kernel.sum()
    padded = np.concatenate([np.repeat(positions[:1], reach, axis=0), positions, np.repeat(positions[-1:], reach, axis=0)])
    return np.stack([np.convolve(padded[:, axis], kernel, mode="valid") for axis in range(positions.shape[1])], axis=1)


def smooth_steps(positions: np.ndarray, strength: float, stride: int = 1, held: np.ndarray | None = None) -> np.ndarray:
    """``positions`` (T, 3) rebuilt from the steps ``v`` that minimise ``|v - steps|²_W +
    strength |D v|²``, ``D v`` the fourth difference, at ``stride`` frames, of the path the
    steps build (:func:`penalty_bands`): Whittaker's smoother on the velocities, ``(W +
    strength D'D) v = W steps``, a banded solve. Penalised at the clip's own frames
    (``stride``, :func:`jitter_stride`), it smooths the vibration that the clip will carry and
    not the model's in-between frames; a fourth difference falls off more sharply than a
    third, so the travel's slow changes and the stance foot's steps keep their shape while
    the vibration goes. The path's start is kept exactly, and with ``W = I`` its whole
    displacement too (the constant step is in D's null space). The height is smoothed
    ``VERTICAL_STRENGTH`` times as strongly: that is where a network's answers vibrate,
    while the captured path's height changes slowly (the gait's bob).

    ``held`` (T-1,; None: none): each step's share of the planted foot's (0-1). On the ground
    ``W`` weighs each step by ``1 + HELD_WEIGHT held ** HELD_POWER``, so that the steps taken
    on a foot held down stay closer to what the foot gives and the vibration is taken out
    where the network steps: a held step carries the body's own vibration already, and smoothing it
    slides the foot. The height keeps ``W = I``: it stands on the stance foot's level, and
    weighted steps would drift from it."""
    steps = np.diff(positions, axis=0)
    count = len(steps)
    if strength <= 0 or count < 4 * stride:
        return positions
    from scipy.linalg import solveh_banded

    fidelity = np.ones(count) if held is None else 1.0 + HELD_WEIGHT * np.clip(held, 0.0, 1.0) ** HELD_POWER
    bands = strength * penalty_bands(count, stride)
    horizontal, vertical = bands.copy(), VERTICAL_STRENGTH * bands
    horizontal[-1] += fidelity
    vertical[-1] += 1.0
    smoothed = positions.copy()
    solve = lambda bands, right: solveh_banded(bands, right, overwrite_ab=True, check_finite=False)
    smoothed[1:, HORIZONTAL] = positions[0, HORIZONTAL] + np.cumsum(solve(horizontal, fidelity[:, None] * steps[:, HORIZONTAL]), axis=0)
    smoothed[1:, 1] = positions[0, 1] + np.cumsum(solve(vertical, steps[:, 1]))
    return smoothed


@functools.lru_cache(maxsize=4)
def penalty_bands(count: int, stride: int = 1) -> np.ndarray:
    """``D'D`` of :func:`smooth_steps` in :func:`scipy.linalg.solveh_banded`'s upper form,
    (4 ``stride``, ``count``): ``D`` takes ``count`` steps to the fourth difference, at
    ``stride`` frames, of the path they build (the third difference at ``stride`` of the
    steps summed over ``stride`` frames). Read-only: kept for the strengths a search tries."""
    third = np.zeros(3 * stride + 1)
    third[::stride] = [-1.0, 3.0, -3.0, 1.0]
    kernel = np.convolve(third, np.ones(stride))  # one row of D, on 4 stride consecutive steps
    width, rows = len(kernel), max(count - len(kernel) + 1, 0)
    bands = np.zeros((width, count))
    for offset in range(width):  # (D'D)[j, j + offset]: the rows over both steps, summed
        if rows:
            bands[width - 1 - offset, offset:] = np.convolve(np.ones(rows), kernel[: width - offset] * kernel[offset:])
    bands.flags.writeable = False
    return bands


# how much a root may vibrate against the joints hung from it, on the clip's own frames, by how far apart
# those are (jitter_stride: 1 for 60 fps or finer, 2 for 30): a tenth above the captured root's own
# ratio, which holds from studio to studio at one rate but is higher at a coarser one
ROOT_TO_BODY_JITTER = {1: 2.0, 2: 2.5}
# how much more a step on a fully held foot keeps its value than a network's in smooth_steps, and how sharply that
# falls off with the stance foot's share (docs/measurements.md, "Held steps kept through the smoothing")
HELD_WEIGHT, HELD_POWER = 30.0, 8.0
VERTICAL_STRENGTH = 100.0  # how much more strongly smooth_steps smooths the height than the path on the ground
# smooth_steps' strengths searched: from next to nothing to the most that capture asks for (under 10 on
# every validation set); a clean keyframed or procedural clip, whose hips barely shake, would ask for more
# and lose its steps' shape
STRENGTH_RANGE = (1e-3, 10.0)


def third_difference(positions: np.ndarray, stride: int = 1) -> np.ndarray:
    """``positions`` (T, ...) minus three times the one ``stride`` frames before, plus three
    times the one 2 ``stride`` before, minus the one 3 ``stride`` before: (T - 3 stride, ...).
    With ``stride`` the model's frames per source frame, it is the clip's own third
    difference on its own frames (and between them, the average of its neighbours')."""
    r = stride
    return positions[3 * r:] - 3 * positions[2 * r:len(positions) - r] + 3 * positions[r:len(positions) - 2 * r] - positions[:len(positions) - 3 * r]


def body_jitter(relative: np.ndarray, stride: int = 1) -> np.ndarray:
    """(T,) per frame, the mean norm of the third difference (:func:`third_difference`, cm per
    source frame³) of the joints' positions relative to the root, ``relative`` (T, J, 3);
    NaN on the first 3 ``stride`` frames."""
    third = np.linalg.norm(third_difference(relative, stride), axis=-1).mean(axis=-1)
    return np.concatenate([np.full(min(3 * stride, len(relative)), np.nan), third])


def jitter_stride(fps: float, clip_fps: float | None) -> int:
    """The model's frames per frame of the clip, where the clip's are coarser (a 30 fps clip
    at 60: 2; 1 for a clip as fine or finer, or of unknown rate): the stride at which the
    smoothing measures vibration, so that it is the clip's own rate's and not the
    interpolation's spikes at every source frame."""
    return max(1, int(round(fps / clip_fps))) if clip_fps else 1


def root_to_body_jitter(stride: int) -> float:
    """:data:`ROOT_TO_BODY_JITTER` at ``stride`` (:func:`jitter_stride`; coarser rates take the coarsest's)."""
    return ROOT_TO_BODY_JITTER[min(max(stride, 1), max(ROOT_TO_BODY_JITTER))]


def smooth_like_body(positions: np.ndarray, jitter: float, tolerance: float = 0.02, stride: int = 1,
                     held: np.ndarray | None = None) -> np.ndarray:
    """``positions`` (T, 3) through the :func:`smooth_steps` whose strength brings their
    vibration to :func:`root_to_body_jitter` times ``jitter``, the body's own (:func:`body_jitter`
    of the joints hung from the root, averaged over the clip), or just under it (by at most
    ``tolerance``, relative); left as they are where they are calmer already. ``stride``
    (:func:`jitter_stride`): vibration is measured, and smoothed, on the clip's own frames, as
    ``jitter`` was measured (:func:`body_jitter` at the same stride). ``held``: as :func:`smooth_steps` takes it.

    Why: capture vibrates by studio, one fixed amount cannot match them all, and the body
    tells how much: the root's markers shake its translation and its turning alike, and its
    turning shows in the joints hung from it (the hips and spine), whose third difference is a
    steady fraction of the captured root's from studio to studio, where the limbs' depends on
    the dance. How the bound was chosen: ``docs/measurements.md``, "Jitter on the frames both
    have".
    """
    if not np.isfinite(jitter) or jitter <= 0 or len(positions) < 3 * stride + 1:
        return positions
    target = np.log(root_to_body_jitter(stride) * jitter)
    excess = lambda path: np.log(np.linalg.norm(third_difference(path, stride), axis=-1).mean() + 1e-12) - target
    calm_at, too_rough_at = np.log(STRENGTH_RANGE[1]), np.log(STRENGTH_RANGE[0])
    too_rough = excess(positions)  # as good as the weakest strength's
    if too_rough <= 0:
        return positions
    best = smooth_steps(positions, STRENGTH_RANGE[1], stride, held)
    calm = best_excess = excess(best)
    kept = 0  # which end the last step moved: the other end's value is halved if it moves again (Illinois)
    while best_excess < -tolerance and calm_at - too_rough_at > 1e-3:
        middle = (too_rough_at * calm - calm_at * too_rough) / (calm - too_rough)
        smoothed = smooth_steps(positions, float(np.exp(middle)), stride, held)
        value = excess(smoothed)
        if value <= 0:
            calm_at, calm, best, best_excess = middle, value, smoothed, value
            too_rough, kept = (too_rough / 2 if kept < 0 else too_rough), -1
        else:
            too_rough_at, too_rough = middle, value
            calm, kept = (calm / 2 if kept > 0 else calm), 1
    return best
