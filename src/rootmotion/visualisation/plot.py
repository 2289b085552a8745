"""One clip against others, as a still picture a person reads at a glance: where the root
of an estimate drifts from the reference and where its feet slide.

Three panels: the root's path seen from above (ground plane X-Z, equal aspect, with the
feet drawn as faint dots on the frames where the reference plants them, so a foot that
slides shows as a smear instead of a tight footprint), the root's height over time, and
the horizontal distance of each clip's root from the reference's, frame by frame.

The look follows :func:`rootmotion.visualisation.trajectories.plot_trajectories` (the
reference in black, thicker; the others in matplotlib's colour cycle), with one change:
the top-down view is drawn as seen from above (X increases to the left, so a clip that
faces +Z walks up the page with its left side on the left, and a left turn bends left).
A path that runs mostly along Z is turned a quarter (Z to the right, X up, still seen from
above), and a long thin one takes the whole top row, so the picture is the path rather
than the empty space beside it.
"""

from __future__ import annotations

import os
import pathlib

import numpy as np

from .. import features
from ..errors import InputError
from ..features.contacts import foot_contacts, leg_chains, leg_length
from ..motion import Motion
from . import save_figure

# Reference first, then matplotlib's cycle without red, which the videos keep for sliding feet.
COLOURS = ("black", "C0", "C1", "C2", "C4", "C5", "C6", "C8", "C9", "C7")


def colour(index: int) -> str:
    """The colour of clip ``index`` (0: the reference)."""
    return COLOURS[0] if index == 0 else COLOURS[1 + (index - 1) % (len(COLOURS) - 1)]


def foot_joints(motion: Motion) -> list[int]:
    """Indices (into the motion's joints) of the feet below the root; none when it has no foot names."""
    below = motion.descendants()
    try:
        return [int(below[i]) for i in features.foot_joints([motion.joint_names[j] for j in below])]
    except ValueError:
        return []


def joint_speeds(positions: np.ndarray, fps: float) -> np.ndarray:
    """(T, ...) speed in cm/s: each frame's displacement from the previous one times fps
    (frame 0 takes frame 1's); zero for a single frame."""
    if len(positions) < 2:
        return np.zeros(positions.shape[:-1])
    speed = np.linalg.norm(np.diff(positions, axis=0), axis=-1) * fps
    return np.concatenate([speed[:1], speed], axis=0)


def leg_length_of(motion: Motion, positions: np.ndarray) -> float:
    """The clip's hip-to-ankle length (:mod:`rootmotion.features.contacts`); for a rig whose
    legs cannot be told apart, 0.46 of its standing height (80 of 175 cm)."""
    below, names, parents = motion.skeleton_below_root()
    try:
        legs = leg_chains(names, parents)
    except ValueError:
        return 0.46 * motion.skeleton_height()
    relative = positions[:, below[1:]] - positions[:, below[:1]]
    return float(leg_length(relative[None], legs)[0])


def planted(motion: Motion, positions: np.ndarray, feet: list[int]) -> np.ndarray:
    """(T, F) bool: where the foot joints ``feet`` of ``motion`` (world ``positions`` (T, J, 3))
    are planted by the one contact rule, over the step into each frame as
    :func:`joint_speeds` measures it (frame 0 takes frame 1's)."""
    if len(positions) < 2 or not feet:
        return np.zeros((len(positions), len(feet)), dtype=bool)
    contacts = foot_contacts(positions[None][:, :, feet], motion.fps, leg_length_of(motion, positions))[0]
    return np.concatenate([contacts[:1], contacts])


def align(reference: Motion, other: Motion) -> tuple[Motion, str]:
    """``other`` on the reference's frames (same fps and frame count), and a note for a
    legend saying what was done ("" when nothing was). Frames past the end of a shorter
    clip hold its last frame."""
    if other.fps == reference.fps and other.num_frames == reference.num_frames:
        return other, ""
    from ..kinematics import resample

    note = f"resampled from {other.num_frames} frames at {other.fps:g} fps"
    return resample(other, reference.fps, reference.num_frames), note


def check_image_path(out: str | os.PathLike, figure=None) -> tuple[pathlib.Path, str]:
    """The output path and its image format; InputError for an unknown extension or a missing folder."""
    out = pathlib.Path(out)
    if figure is None:
        from matplotlib.figure import Figure

        figure = Figure()
    supported = figure.canvas.get_supported_filetypes()
    extension = out.suffix.lower().lstrip(".")
    if extension not in supported:
        raise InputError(f"unknown image format {out.suffix or '(none)'!r} (expected one of: .{', .'.join(sorted(supported))})", out)
    if not out.parent.resolve().is_dir():
        raise InputError(f"folder {out.parent} does not exist", out)
    return out, extension


def plot_clips(
    reference: Motion,
    others: dict[str, Motion],
    out: str | os.PathLike,
    title: str | None = None,
    reference_label: str | None = None,
) -> pathlib.Path:
    """Draw ``reference`` (black, labelled ``reference_label``, default its name) against
    each of ``others`` ({label: motion}) into the image ``out`` (any format matplotlib
    writes, by extension), atomically. Clips on other frames than the reference's are
    resampled to them (the legend says so). Returns ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D


    figure = Figure(figsize=(13, 7.5), dpi=100)
    out, extension = check_image_path(out, figure)
    reference_label = reference_label or reference.name or "reference"
    fps = reference.fps
    time = np.arange(reference.num_frames) / fps

    clips = [(reference_label, reference, "")]
    for label, motion in others.items():
        aligned, note = align(reference, motion)
        clips.append((label, aligned, note))

    positions = [motion.global_positions() for _, motion, _ in clips]
    roots = [p[:, motion.root] for p, (_, motion, _) in zip(positions, clips)]
    feet = foot_joints(reference)
    feet_names = [reference.joint_names[j] for j in feet]
    plants = planted(reference, positions[0], feet)

    # a path that runs along Z is drawn turned a quarter (Z to the right, X up: still seen
    # from above), and a long thin path gets the whole top row instead of a tall thin panel
    extent = np.ptp(np.concatenate([r[:, [0, 2]] for r in roots]), axis=0)
    along_z = extent[1] > extent[0]
    ground = (lambda p: (p[..., 2], p[..., 0])) if along_z else (lambda p: (p[..., 0], p[..., 2]))
    wide = max(extent) > 2.5 * max(min(extent), 1e-9)
    if wide:
        grid = figure.add_gridspec(2, 2, height_ratios=(1.0, 1.0))
        top = figure.add_subplot(grid[0, :])
        height = figure.add_subplot(grid[1, 0])
        drift = figure.add_subplot(grid[1, 1], sharex=height)
    else:
        grid = figure.add_gridspec(2, 2, width_ratios=(1.15, 1.0))
        top = figure.add_subplot(grid[:, 0])
        height = figure.add_subplot(grid[0, 1])
        drift = figure.add_subplot(grid[1, 1], sharex=height)

    # feet first, underneath the paths: faint dots where the reference plants each foot
    for index, ((_, motion, _), p) in reversed(list(enumerate(zip(clips, positions)))):  # the reference's on top
        ours = [motion.joint_names.index(n) if n in motion.joint_names else -1 for n in feet_names]
        for column, joint in enumerate(ours):
            if joint < 0:
                continue
            points = p[plants[:, column], joint]
            top.scatter(*ground(points), s=5, color=colour(index), alpha=0.25 if index else 0.35,
                        linewidths=0, zorder=1)  # fmt: skip

    # correspondence ticks: every half second, a faint line from the reference's root to each clip's
    step = max(1, int(round(fps / 2)))
    for index, root in enumerate(roots[1:], start=1):
        for k in range(0, len(root), step):
            top.plot(*ground(np.stack([roots[0][k], root[k]])), color=colour(index), alpha=0.35,
                     linewidth=0.7, zorder=2)  # fmt: skip

    for index, ((label, motion, note), root) in enumerate(zip(clips, roots)):
        width = 2.5 if index == 0 else 1.3
        legend = f"{label} ({note})" if note else label
        top.plot(*ground(root), color=colour(index), linewidth=width, label=legend, zorder=3 + (index == 0))
        top.plot(*ground(root[0]), "o", color=colour(index), markersize=7, zorder=5)
        top.plot(*ground(root[-1]), "s", color=colour(index), markersize=5, markerfacecolor="white", zorder=5)
        height.plot(time, root[:, 1], color=colour(index), linewidth=width, label=legend)
        if index:
            distance = np.linalg.norm(root[:, [0, 2]] - roots[0][:, [0, 2]], axis=-1)
            summary = f"{label}\nmean {distance.mean():.1f} cm, max {distance.max():.1f} cm at {time[distance.argmax()]:.2f} s"
            if feet:
                ours = [motion.joint_names.index(n) for n in feet_names if n in motion.joint_names]
                if len(ours) == len(feet):
                    speed = joint_speeds(positions[index][:, ours], fps)[plants]
                    if speed.size:
                        summary += f"; planted feet move {speed.mean():.0f} cm/s"
            drift.plot(time, distance, color=colour(index), linewidth=1.3, label=summary)

    top.set_aspect("equal", adjustable="datalim")
    if not along_z:
        top.invert_xaxis()  # seen from above: with Y up and Z up the page, +X is on the left
    top.set_title("root path seen from above")
    top.set_xlabel("Z (cm)" if along_z else "X (cm)")
    top.set_ylabel("X (cm)" if along_z else "Z (cm)")
    handles, labels = top.get_legend_handles_labels()
    handles += [
        Line2D([], [], marker="o", color="grey", linestyle="none", markersize=7),
        Line2D([], [], marker="s", color="grey", markerfacecolor="white", linestyle="none", markersize=5),
    ]
    labels += ["start", "end"]
    if feet:
        handles.append(Line2D([], [], marker=".", color="grey", alpha=0.5, linestyle="none"))
        labels.append("feet where the reference's are planted")
    if len(roots) > 1:
        handles.append(Line2D([], [], color="grey", alpha=0.5, linewidth=0.7))
        labels.append("same instant, every 0.5 s")
    top.legend(handles, labels, fontsize=8, loc="upper left" if wide else "best", ncol=2 if wide else 1)

    height.set_title("root height")
    height.set_ylabel("Y (cm)")
    height.legend(fontsize=8, loc="best")
    drift.set_title("horizontal distance of the root from the reference")
    drift.set_xlabel("time (s)")
    drift.set_ylabel("distance (cm)")
    drift.set_ylim(bottom=0)
    if len(roots) > 1:
        drift.legend(fontsize=8, loc="upper left")
    else:
        drift.text(0.5, 0.5, "nothing to compare", transform=drift.transAxes, ha="center", va="center", color="grey")
    for axis in (top, height, drift):
        axis.grid(True, alpha=0.3)
    if title:
        figure.suptitle(title)
    figure.tight_layout()

    return save_figure(figure, out, extension)
