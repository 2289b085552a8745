"""Cutting clips into fixed-length windows, and padding clips that are shorter.

The paper takes windows of N = 256 frames every 16 frames at 60 fps. A clip shorter than N
becomes one window padded at the end, with a mask saying which frames are real: short
clips are common (about half of Bandai-Namco's at 60 fps) and must not be dropped. When
the stride does not reach the end of a clip, one more window is aligned to its last frame,
so every frame is covered.
"""

from __future__ import annotations

import numpy as np


def window_starts(num_frames: int, length: int, stride: int) -> np.ndarray:
    """First frame of every window over a clip of ``num_frames`` frames."""
    if length <= 0 or stride <= 0:
        raise ValueError(f"window length and stride must be positive, got {length} and {stride}")
    if num_frames <= length:
        return np.zeros(1, dtype=np.int64)
    starts = np.arange(0, num_frames - length + 1, stride, dtype=np.int64)
    if starts[-1] != num_frames - length:
        starts = np.append(starts, num_frames - length)
    return starts


def cut_windows(array: np.ndarray, starts: np.ndarray, length: int) -> tuple[np.ndarray, np.ndarray]:
    """Windows (W, length, ...) of the time-major ``array`` and their masks (W, length).

    Frames past the end of the clip are zeros with mask False.
    """
    frames = np.arange(length)[None, :] + np.asarray(starts)[:, None]
    mask = frames < len(array)
    windows = array[np.minimum(frames, len(array) - 1)]  # gathers only the windows' frames
    windows[~mask] = 0
    return windows, mask
