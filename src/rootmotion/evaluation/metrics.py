"""Per-window metrics of an estimated root trajectory, on arrays (W, N, ...) with masks (W, N).

Units: positions in cm; MSE in cm^2 over the 3 coordinates (the paper's metric); jitter in
m/s^3; foot sliding in cm per frame at the evaluation frame rate. Every metric is averaged
over a window's valid frames first, then over windows.

Jitter is a third derivative, so it is taken on the frames that the clip and the model both
have (:func:`native_jitter`, :func:`jitter_step`): on a 30 fps clip its own, for a 30 fps
clip resampled to 60 by linear interpolation has a spike in its third difference at every
source frame, in the truth and an estimate alike, and at 60 fps that artefact is most of what
is measured; on a 120 fps clip every second one, for an estimate made at 60 fps says nothing
between its own frames (the truth itself, through 60 fps and back, keeps under half its
jitter at 120: docs/measurements.md, "Jitter on the frames both have").

Foot contact (for sliding) is judged on the ground truth by the one rule of
:mod:`rootmotion.features.contacts` (in leg lengths and seconds). Sliding is then how far
the estimate moves a planted point horizontally per frame.
"""

from __future__ import annotations

import numpy as np

from ..features.contacts import foot_contacts


def _mean_over(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Mean of ``values`` (W, N) over the True frames of ``mask`` (W, N); NaN for none."""
    counts = mask.sum(axis=1)
    sums = np.where(mask, values, 0.0).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)


def position_errors(estimate: np.ndarray, target: np.ndarray, mask: np.ndarray) -> dict[str, np.ndarray]:
    error = estimate - target
    return {
        "mse_cm2": _mean_over((error**2).mean(axis=-1), mask),
        "horizontal_error_cm": _mean_over(np.linalg.norm(error[..., [0, 2]], axis=-1), mask),
        "vertical_error_cm": _mean_over(np.abs(error[..., 1]), mask),
    }


def jitter(roots: np.ndarray, mask: np.ndarray, fps: float) -> np.ndarray:
    """Mean norm of the third finite difference times fps^3, in m/s^3 (cm -> m)."""
    third = np.diff(roots, n=3, axis=1)
    valid = mask[:, 3:] & mask[:, :-3]
    return _mean_over(np.linalg.norm(third, axis=-1) * fps**3 / 100.0, valid)


def native_jitter(path: np.ndarray, native_fps: float, step: int = 1) -> float:
    """Mean norm of the third difference times fps^3 (m/s^3) of a path (T, 3) in cm on a
    clip's own frames at its own rate ``native_fps``, every ``step``-th of them
    (:func:`jitter_step`); NaN under four such frames."""
    path = path[::step]
    if len(path) < 4:
        return float("nan")
    return float(np.linalg.norm(np.diff(path, n=3, axis=0), axis=-1).mean() * (native_fps / step) ** 3 / 100.0)


def jitter_step(native_fps: float, model_fps: float) -> int:
    """Every how many of a clip's frames its jitter is taken: each one where the clip is as
    coarse as the model's rate or coarser, else those nearest the model's rate (120 fps at
    60: every second)."""
    return max(1, int(round(native_fps / model_fps)))


def native_span(start: int, frames: int, fps: float, native_fps: float) -> slice:
    """The clip's own frames (at ``native_fps``) that fall within ``frames`` frames from
    ``start`` at ``fps``: where a window's derivatives are measured."""
    first = int(np.ceil(start * native_fps / fps - 1e-6))
    last = int(np.floor((start + frames - 1) * native_fps / fps + 1e-6))
    return slice(first, max(last + 1, first))


def foot_sliding(feet: np.ndarray, planted: np.ndarray) -> np.ndarray:
    """Mean horizontal displacement per frame (cm) of foot points (W, N, F, 3) while planted."""
    steps = np.linalg.norm(np.diff(feet[..., [0, 2]], axis=1), axis=-1)  # (W, N-1, F)
    counts = planted.sum(axis=(1, 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, np.where(planted, steps, 0).sum(axis=(1, 2)) / np.maximum(counts, 1), np.nan)


def window_metrics(
    estimate: np.ndarray, target: np.ndarray, mask: np.ndarray, feet_relative: np.ndarray, fps: float, leg: np.ndarray | float
) -> dict[str, np.ndarray]:
    """Every metric per window. ``feet_relative`` (W, N, F, 3): foot points relative to the root,
    which with a root trajectory gives the feet in the world; ``leg``: the leg length (W,) in cm."""
    true_feet = target[:, :, None, :] + feet_relative
    estimated_feet = estimate[:, :, None, :] + feet_relative
    planted = foot_contacts(true_feet, fps, leg, mask)
    return {
        **position_errors(estimate, target, mask),
        "jitter_m_s3": jitter(estimate, mask, fps),
        "jitter_true_m_s3": jitter(target, mask, fps),
        "foot_sliding_cm": foot_sliding(estimated_feet, planted),
        "foot_sliding_true_cm": foot_sliding(true_feet, planted),
    }
