"""Bodies that cannot be: checks of an estimate, on arrays, that name the frames where it fails.

An estimate that is wrong is still a path, and nothing downstream tells it from a right one;
these catch the ways a wrong one shows in the body it puts on the ground (Y up, cm; the
ground is the height ``ground``, 0 where the estimate stood the feet on the floor the model's
training data stood on):

- *under the floor*: the lowest joint more than :data:`UNDER_FLOOR_CM` below the ground
  (a performer lying down, put under it);
- *floating*: the lowest joint more than :data:`OFF_GROUND_CM` above the ground higher or
  longer than a flight: a body thrown up is above a level ``L`` below its peak ``H`` for
  ``D = 2 sqrt(2 (H - L) / g)``, so a time ``D`` above ``L`` allows ``H - L`` up to ``g D^2 / 8``
  (and :data:`FLIGHT_SLACK_CM` more: legs tuck), a rise ``H - L`` allows ``D`` up to that of
  :data:`FLIGHT_SLACK_CM` more and :data:`FLIGHT_SLACK_S` (legs hang);
- *sliding*: the stillest foot joint moving faster than :data:`SLIDE_CM_S` over the ground
  in every frame of a :data:`SLIDE_WINDOW_S` window, no foot still at any moment of it (a
  clip stepping in place sent walking, a treadmill). Captured runs come near: in a quarter
  hour of Bandai-Namco clips the stillest foot's slowest moment in a second was at most 32
  cm/s (their flights keep the feet low and fast; a share of such frames would not do);
- *left and right crossed*: the left thigh on the body's right, as the toes point, in most
  frames (a joint map with the sides swapped): ``((left - right) x up) . facing < 0``, which
  no pose makes (the hip joints are fixed on the pelvis; feet turn out 90 degrees at most).

Each is a :class:`Implausible` naming its frames; :func:`describe` makes it one line.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..motion import GRAVITY_CM_S2

UNDER_FLOOR_CM = 10.0
OFF_GROUND_CM = 20.0
FLIGHT_SLACK_CM = 5.0
FLIGHT_SLACK_S = 0.1
SLIDE_CM_S = 60.0
SLIDE_WINDOW_S = 1.0
SLIDE_LAG_S = 0.1  # foot speeds over this time, so that a joint's jitter is not speed
CROSSED_SHARE = 0.5  # of the frames that tell a facing
CROSSED_SPAN_S = 0.25  # crossed spans shorter than this are not named


@dataclasses.dataclass(frozen=True)
class Implausible:
    """One thing the body does that it cannot: ``what`` (a short phrase), ``spans`` (first,
    last) frames, inclusive, and ``detail`` (how far, how fast)."""

    what: str
    spans: tuple[tuple[int, int], ...]
    detail: str

    @property
    def frames(self) -> int:
        return sum(last - first + 1 for first, last in self.spans)


def spans_of(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) of each run of True in ``mask`` (T,)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(mask, dtype=np.int8), [0]])))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def implausible(roots: np.ndarray, lowest: np.ndarray, feet: np.ndarray, fps: float, ground: float | None = 0.0,
                thighs: np.ndarray | None = None, ankles: np.ndarray | None = None, toes: np.ndarray | None = None) -> list[Implausible]:
    """What the estimated body does that it cannot (the module docstring). ``roots`` (T, 3)
    world positions; ``lowest`` (T,) the lowest joint's height relative to the root; ``feet``
    (T, F, 3) the foot joints relative to the root; ``ground`` the floor's height (None: the
    heights are the clip's own, not checked); ``thighs``, ``ankles``, ``toes`` (T, 2, 3; left,
    right) relative to the root, for the sides (None: not checked)."""
    found = []
    lowest_world = roots[:, 1] + lowest
    if ground is not None:
        under = lowest_world < ground - UNDER_FLOOR_CM
        if under.any():
            found.append(Implausible("under the floor", tuple(spans_of(under)),
                                     f"the lowest joint down to {ground - lowest_world[under].min():.0f} cm below it"))
        found += _floating(lowest_world - ground, fps)
    found += _sliding(roots, feet, fps, None if ground is None else roots[:, 1] + feet[..., 1].min(axis=-1) - ground)
    if thighs is not None and ankles is not None and toes is not None:
        found += _crossed(thighs, toes - ankles, fps)
    return found


def _floating(height: np.ndarray, fps: float) -> list[Implausible]:
    spans, worst = [], 0.0
    for first, last in spans_of(height > OFF_GROUND_CM):
        duration = (last - first + 1) / fps
        rise = height[first: last + 1].max() - OFF_GROUND_CM
        too_high = rise > GRAVITY_CM_S2 * duration**2 / 8 + FLIGHT_SLACK_CM
        too_long = duration > 2 * np.sqrt(2 * (rise + FLIGHT_SLACK_CM) / GRAVITY_CM_S2) + FLIGHT_SLACK_S
        if too_high or too_long:
            spans.append((first, last))
            worst = max(worst, rise + OFF_GROUND_CM)
    if not spans:
        return []
    return [Implausible("floating above the ground", tuple(spans), f"the lowest joint up to {worst:.0f} cm above it, longer than a flight lasts")]


def _sliding(roots: np.ndarray, feet: np.ndarray, fps: float, feet_height: np.ndarray | None) -> list[Implausible]:
    lag = max(1, int(round(SLIDE_LAG_S * fps)))
    frames = len(roots)
    if frames <= lag or feet.shape[1] == 0:
        return []
    world = roots[:, None, [0, 2]] + feet[..., [0, 2]]
    speed = np.linalg.norm(world[lag:] - world[:-lag], axis=-1).min(axis=-1) * fps / lag  # (T - lag,) the stillest foot joint
    speed = np.concatenate([speed, np.full(lag, speed[-1])])
    sliding = speed > SLIDE_CM_S
    if feet_height is not None:
        sliding &= feet_height < OFF_GROUND_CM  # on the ground, not in a flight
    window = max(1, int(round(SLIDE_WINDOW_S * fps)))
    if frames < window:
        return []
    share = np.convolve(sliding.astype(float), np.ones(window) / window, mode="valid")  # (T - window + 1,)
    flagged = np.zeros(frames, dtype=bool)
    for start in np.flatnonzero(share >= 1.0 - 1e-9):
        flagged[start: start + window] |= sliding[start: start + window]
    if not flagged.any():
        return []
    travel = np.linalg.norm(np.diff(roots[:, [0, 2]], axis=0), axis=-1)[flagged[:-1]].sum()
    return [Implausible("sliding over the ground, as on a treadmill", tuple(_merged(spans_of(flagged), window // 2)),
                        f"the stillest foot joint at {np.median(speed[flagged]):.0f} cm/s, the root travelling {travel / 100:.1f} m")]


def _crossed(thighs: np.ndarray, toes_from_ankles: np.ndarray, fps: float) -> list[Implausible]:
    across = (thighs[:, 0] - thighs[:, 1]) * [1.0, 0.0, 1.0]
    facing = toes_from_ankles.sum(axis=1) * [1.0, 0.0, 1.0]
    leftward = np.stack([-across[:, 2], np.zeros(len(across)), across[:, 0]], axis=-1)  # (left - right) x up
    norms = np.linalg.norm(leftward, axis=-1) * np.linalg.norm(facing, axis=-1)
    told = norms > 1e-6
    if not told.any():
        return []
    agreement = np.where(told, np.einsum("ti,ti->t", leftward, facing) / np.where(told, norms, 1.0), 0.0)
    crossed = told & (agreement < -0.5)
    if crossed.sum() < CROSSED_SHARE * told.sum():
        return []
    shortest = CROSSED_SPAN_S * fps
    spans = tuple(s for s in spans_of(crossed) if s[1] - s[0] + 1 >= shortest) or tuple(spans_of(crossed))
    return [Implausible("left and right crossed", spans,
                        "the left thigh on the body's right as the toes point: the joint map or the names may swap the sides")]


def _merged(spans: list[tuple[int, int]], gap: int) -> list[tuple[int, int]]:
    merged: list[tuple[int, int]] = []
    for first, last in spans:
        if merged and first - merged[-1][1] <= gap:
            merged[-1] = (merged[-1][0], last)
        else:
            merged.append((first, last))
    return merged


def on_frames(found: Implausible, scale: float, frames: int) -> Implausible:
    """``found`` with its frames at another rate (``scale`` clip frames per checked frame)."""
    spans = tuple((min(int(round(a * scale)), frames - 1), min(int(round((b + 1) * scale)) - 1, frames - 1)) for a, b in found.spans)
    return dataclasses.replace(found, spans=tuple((a, max(a, b)) for a, b in spans))


def describe(found: Implausible, most: int = 4) -> str:
    """One line: what, in which frames, how far."""
    shown = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in found.spans[:most])
    more = f" and {len(found.spans) - most} more" if len(found.spans) > most else ""
    frames = found.frames
    return f"implausible estimate: {found.what} in frame{'s' if frames > 1 else ''} {shown}{more} ({frames} frame{'s' if frames > 1 else ''}; {found.detail})"
