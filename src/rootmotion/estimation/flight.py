"""Flight as physics (ours): between take-off and landing nothing pushes the body, so the
root falls under g and keeps its horizontal velocity.

A flight is a run of frames where no foot point is down by the network's contact
probabilities, a few frames to ``LONGEST_S`` long, over which the network's own heights
follow a fall under g better than a straight line (:func:`flights`): on another studio's
capture the network's contacts drop under 0.5 in standing dance steps as often as in a
run's flights, and its heights tell them apart. Over it the root's height is
the parabola under g through its heights at take-off and landing, and its horizontal path
a straight line at constant speed (:func:`ballistic`): from take-off to landing
(``horizontal="through"``) or at the take-off velocity, the path after landing moved with
it (``"take-off"``). Lengths in cm, as :mod:`rootmotion.motion` states.
"""

from __future__ import annotations

import numpy as np

from ..motion import GRAVITY_CM_S2

UP_BELOW = 0.5  # every foot point's contact probability under this: in the air
SHORTEST_FRAMES = 2  # frames in the air
LONGEST_S = 0.3  # a run's flight lasts 0.1-0.25 s; longer runs of low contacts were mostly not flights
HORIZONTAL = ("through", "take-off", "network")
USED = "through"  # the horizontal path the estimate gives a flight


def falls(heights: np.ndarray, fps: float) -> bool:
    """Whether ``heights`` (N,) in cm follow a parabola under g more closely than a straight
    line (least squares, each with its own start and slope)."""
    t = np.arange(len(heights), dtype=np.float64)
    basis = np.stack([np.ones_like(t), t], axis=1)
    residual = lambda y: float(np.sum((y - basis @ np.linalg.lstsq(basis, y, rcond=None)[0]) ** 2))
    return residual(heights + 0.5 * GRAVITY_CM_S2 / fps ** 2 * t ** 2) < residual(heights)


def flights(contacts: np.ndarray, fps: float, heights: np.ndarray | None = None) -> list[tuple[int, int]]:
    """(take-off, landing) frames of each flight in contact probabilities ``contacts`` (T, P):
    the last frame down before a run of frames in the air and the first after it, where
    the network's root ``heights`` (T,; None: not asked) over it :func:`falls`; runs at
    a clip's ends (no take-off or no landing seen) are left out."""
    up = np.concatenate([[False], contacts.max(axis=1) < UP_BELOW, [False]])
    edges = np.flatnonzero(np.diff(up.astype(np.int8)))
    longest = LONGEST_S * fps
    found = []
    for first, stop in zip(edges[::2], edges[1::2]):  # frames first .. stop - 1 are in the air
        if first >= 1 and stop <= len(contacts) - 1 and SHORTEST_FRAMES <= stop - first <= longest and (
                heights is None or falls(heights[first - 1:stop + 1], fps)):
            found.append((int(first) - 1, int(stop)))
    return found


def ballistic(roots: np.ndarray, spans: list[tuple[int, int]], fps: float, horizontal: str | None = None) -> np.ndarray:
    """Root positions (T, 3) with each flight of ``spans`` (:func:`flights`) on the parabola
    under g through its take-off and landing heights, and on the straight horizontal path
    that ``horizontal`` (:data:`HORIZONTAL`; None: :data:`USED`) says ("network": the root's own, unchanged)."""
    horizontal = USED if horizontal is None else horizontal
    if horizontal not in HORIZONTAL:
        raise ValueError(f"horizontal must be one of {', '.join(HORIZONTAL)}, got {horizontal!r}")
    result = roots.copy()
    g = GRAVITY_CM_S2 / fps ** 2  # cm per frame²
    for takeoff, landing in spans:
        t = np.arange(takeoff, landing + 1) - takeoff
        duration = landing - takeoff
        start, end = result[takeoff], result[landing]
        result[takeoff:landing + 1, 1] = start[1] + (end[1] - start[1]) * t / duration + 0.5 * g * t * (duration - t)
        if horizontal == "through":
            result[takeoff:landing + 1, [0, 2]] = start[[0, 2]] + (end[[0, 2]] - start[[0, 2]]) * (t / duration)[:, None]
        elif horizontal == "take-off":
            before = min(takeoff, 3)  # frames pushing off: the take-off velocity their mean
            velocity = (start[[0, 2]] - result[takeoff - before, [0, 2]]) / max(before, 1)
            path = start[[0, 2]] + velocity * t[:, None]
            result[landing + 1:, [0, 2]] += path[-1] - end[[0, 2]]
            result[takeoff:landing + 1, [0, 2]] = path
    return result
