"""Skeleton videos: stick figures walking on a checkered floor, seen by a camera that follows
them, so a person sees an estimate float, sink, drift or skate against the reference.

The camera is a pinhole at a fixed oblique angle, a three-quarter view from the side and
above (mostly from the reference's right, a little from the front, 20 degrees up, so a
clip that walks forward crosses the picture from left to right), looking at the mean root
of the clips. It keeps its angle for the whole video and backs away, smoothly, whenever
that is what it takes to keep every body whole in the picture. Each frame is projected
with numpy and drawn as 2-D matplotlib artists (Agg) that are updated in place; the RGB
buffer goes straight to the encoder: ffmpeg (the one bundled with imageio-ffmpeg) for
.mp4, Pillow for .gif. The first motion is the reference: a foot of another motion that
moves while the reference plants it (slower than 20 cm/s) gets a red marker.

Writes are atomic (:func:`rootmotion.formats.atomic_files`): the video is made in a temporary
folder next to ``out`` and moved over it only when complete; an error or Ctrl-C removes it.
"""

from __future__ import annotations

import dataclasses
import io
import math
import os
import pathlib
import sys

import numpy as np

from ..errors import InputError
from ..motion import Motion
from ..features.contacts import CONTACT_SPEED
from .plot import COLOURS, colour, foot_joints, joint_speeds, leg_length_of, planted

FORMATS = (".mp4", ".gif")
MAX_FPS = 30.0
SLIDE_COLOUR = "#e41a1c"
BACKGROUND = (0.93, 0.94, 0.95)
TILE_COLOURS = ((0.80, 0.82, 0.84), (0.62, 0.65, 0.68))
AZIMUTH_DEG = 40.0  # from the reference's right side towards its front
ELEVATION_DEG = 20.0
FIELD_OF_VIEW_DEG = 35.0  # vertical
BODY_FRACTION = 0.62  # of the picture's height that a standing body fills, at the least
MARGIN = 0.9  # every joint stays within this fraction of the picture's half-size


def joint_differences(reference: Motion, other: Motion) -> str:
    """"" when both have the same joints, otherwise which differ (for an error message)."""
    if reference.joint_names == other.joint_names:
        return ""
    ours, theirs = set(reference.joint_names), set(other.joint_names)

    def some(names: list[str]) -> str:
        return ", ".join(names[:6]) + (f" and {len(names) - 6} more" if len(names) > 6 else "")

    missing = [n for n in reference.joint_names if n not in theirs]
    extra = [n for n in other.joint_names if n not in ours]
    parts = ([f"lacks {some(missing)}"] if missing else []) + ([f"has extra {some(extra)}"] if extra else [])
    return "; ".join(parts) or "same joints in another order"


def output_fps(motions: list[Motion], fps: float | None = None) -> float:
    """The video's frame rate: ``fps`` if given, else the first motion's, divided by the
    smallest whole number that brings it to at most 30 (every n-th frame, evenly)."""
    if fps is not None:
        return float(fps)
    step = max(1, math.ceil(motions[0].fps / MAX_FPS - 1e-9))
    return motions[0].fps / step


def _smooth_upper(values: np.ndarray, reach: int) -> np.ndarray:
    """A smooth curve at or above ``values``: a moving maximum over 2 * reach + 1 frames,
    then two moving means whose combined reach is at most ``reach``."""
    if reach < 1 or len(values) < 2:
        return values.copy()
    high = np.lib.stride_tricks.sliding_window_view(np.pad(values, reach, mode="edge"), 2 * reach + 1).max(axis=-1)
    half = reach // 2
    if half:
        kernel = np.full(2 * half + 1, 1.0 / (2 * half + 1))
        for _ in range(2):
            high = np.convolve(np.pad(high, half, mode="edge"), kernel, mode="valid")
    return high


def _moving_mean(values: np.ndarray, reach: int) -> np.ndarray:
    if reach < 1 or len(values) < 2:
        return values.copy()
    kernel = np.full(2 * reach + 1, 1.0 / (2 * reach + 1))
    padded = np.pad(values, [(reach, reach)] + [(0, 0)] * (values.ndim - 1), mode="edge")
    return np.stack([np.convolve(padded[:, i], kernel, mode="valid") for i in range(values.shape[1])], axis=1)


@dataclasses.dataclass
class _Clip:
    label: str
    motion: Motion
    positions: np.ndarray  # (T, J, 3)
    frames: np.ndarray  # (N,) source frame of each video frame
    bones: np.ndarray  # (B, 2) joint pairs
    head: int  # -1: none
    sliding: list[np.ndarray]  # per video frame: (S, 3) feet that slide


@dataclasses.dataclass
class _Camera:
    targets: np.ndarray  # (N, 3)
    distances: np.ndarray  # (N,)
    right: np.ndarray
    up: np.ndarray
    forward: np.ndarray  # from the eye towards the target
    focal: float

    def project(self, points: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(..., 2) picture coordinates (y in [-1, 1] is the picture's height) and (...,) depth."""
        relative = points - self.targets[k]
        depth = relative @ self.forward + self.distances[k]
        safe = np.maximum(depth, 1e-6)
        xy = np.stack([relative @ self.right, relative @ self.up], axis=-1) * (self.focal / safe)[..., None]
        return xy, depth


def _prepare_clips(labels: list[str], motions: list[Motion], times: np.ndarray) -> list[_Clip]:
    reference = motions[0]
    ref_positions = reference.global_positions()
    ref_feet = foot_joints(reference)
    ref_names = [reference.joint_names[j] for j in ref_feet]
    ref_planted = planted(reference, ref_positions, ref_feet) if ref_feet else None
    ref_frames = np.minimum(np.round(times * reference.fps).astype(np.int64), reference.num_frames - 1)
    clips = []
    for index, (label, motion) in enumerate(zip(labels, motions)):
        positions = ref_positions if index == 0 else motion.global_positions()
        frames = np.minimum(np.round(times * motion.fps).astype(np.int64), motion.num_frames - 1)
        below = motion.descendants()
        inside = np.zeros(motion.num_joints, dtype=bool)
        inside[below] = True
        bones = np.array([(motion.parents[j], j) for j in below if motion.parents[j] >= 0 and inside[motion.parents[j]]],
                         dtype=np.int64).reshape(-1, 2)  # fmt: skip
        heads = [j for j in below if "head" in motion.joint_names[j].lower() and "end" not in motion.joint_names[j].lower()
                 and motion.parents[j] >= 0]  # fmt: skip
        sliding: list[np.ndarray] = [np.zeros((0, 3))] * len(times)
        common = [(column, motion.joint_names.index(n)) for column, n in enumerate(ref_names) if n in motion.joint_names]
        if index > 0 and common:
            columns = [c for c, _ in common]
            joints = [j for _, j in common]
            moving = joint_speeds(positions[:, joints], motion.fps) >= CONTACT_SPEED * leg_length_of(motion, positions)
            slides = ref_planted[ref_frames][:, columns] & moving[frames]
            sliding = [positions[f, joints][s] for f, s in zip(frames, slides)]
        clips.append(_Clip(label, motion, positions, frames, bones, heads[0] if heads else -1, sliding))
    return clips


def _body_size(clip: _Clip) -> float:
    """The reference's typical size: median over frames of its joints' bounding-box diagonal."""
    body = clip.positions[:, clip.motion.descendants()]
    diagonal = np.linalg.norm(body.max(axis=1) - body.min(axis=1), axis=-1)
    return max(float(np.median(diagonal)), 1.0)


def _make_camera(clips: list[_Clip], out_fps: float, aspect: float) -> _Camera:
    reference = clips[0]
    size = _body_size(reference)
    roots = np.stack([c.positions[c.frames, c.motion.root] for c in clips])  # (M, N, 3)
    targets = _moving_mean(roots.mean(axis=0), int(round(0.3 * out_fps)))
    ref_body = reference.positions[:, reference.motion.descendants(), 1]
    targets[:, 1] = float(np.median((ref_body.max(axis=1) + ref_body.min(axis=1)) / 2))

    path = reference.positions[:, reference.motion.root]
    travel = path[-1, [0, 2]] - path[0, [0, 2]]
    heading = travel / np.linalg.norm(travel) if np.linalg.norm(travel) > 0.5 * size else np.array([0.0, 1.0])
    facing = np.array([heading[0], 0.0, heading[1]])
    up = np.array([0.0, 1.0, 0.0])
    right_of_body = np.cross(facing, up)  # facing +Z: the right is -X
    azimuth, elevation = math.radians(AZIMUTH_DEG), math.radians(ELEVATION_DEG)
    ground = math.cos(azimuth) * right_of_body + math.sin(azimuth) * facing
    towards_eye = math.cos(elevation) * ground + math.sin(elevation) * up
    forward = -towards_eye
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    focal = 1.0 / math.tan(math.radians(FIELD_OF_VIEW_DEG) / 2)

    # the nearest distance at which every joint of every clip is in the picture
    needed = np.full(len(targets), focal * size / (2 * BODY_FRACTION))
    for clip in clips:
        body = clip.positions[clip.frames][:, clip.motion.descendants()] - targets[:, None]  # (N, J, 3)
        x, y, z = np.abs(body @ right), np.abs(body @ true_up), body @ forward
        fit = np.maximum(focal * x / (aspect * MARGIN), focal * y / MARGIN) - z
        needed = np.maximum(needed, fit.max(axis=1))
    distances = _smooth_upper(needed, int(round(1.0 * out_fps)))
    return _Camera(targets, distances, right, true_up, forward, focal)


class _Scene:
    """The figure and the artists that each frame updates."""

    def __init__(self, clips: list[_Clip], camera: _Camera, layout: str, size: tuple[int, int], times: np.ndarray):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.collections import LineCollection, PolyCollection
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D

        width, height = size
        dpi = 100
        self.figure = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor=BACKGROUND)
        self.canvas = FigureCanvasAgg(self.figure)
        self.clips, self.camera, self.times = clips, camera, times
        self.size = size
        self.body = _body_size(clips[0])
        self.tile = 50.0 if self.body > 50 else 10.0
        panels = len(clips) if layout == "side" else 1
        self.aspect = (width / panels) / height
        self.panel_height_px = height
        self.axes = []
        self.floors, self.actors = [], []
        for panel in range(panels):
            axis = self.figure.add_axes((panel / panels, 0.0, 1.0 / panels, 1.0))
            axis.set_xlim(-self.aspect, self.aspect)
            axis.set_ylim(-1.0, 1.0)
            axis.set_axis_off()
            axis.set_facecolor(BACKGROUND)
            floor = PolyCollection([], edgecolors="none", antialiaseds=False, zorder=0)
            axis.add_collection(floor)
            self.floors.append(floor)
            self.axes.append(axis)
        for index in range(len(clips)):
            axis = self.axes[index if layout == "side" else 0]
            reference = index == 0
            actor = {
                "axis": axis,
                "shadow": LineCollection([], colors=[(0, 0, 0, 0.12)], linewidths=4, capstyle="round", zorder=1),
                "trail": Line2D([], [], color=colour(index), alpha=0.6, linewidth=2, zorder=2),
                "bones": LineCollection([], colors=colour(index), linewidths=4.5 if reference else 3.0,
                                        alpha=0.95 if reference else 0.9, capstyle="round", zorder=4 if reference else 5),
                "head": Line2D([], [], marker="o", color=colour(index), linestyle="none", zorder=4 if reference else 5),
                "slide": Line2D([], [], marker="o", markersize=9, linestyle="none", color=SLIDE_COLOUR,
                                markeredgecolor="darkred", zorder=7),
                "ghost": None,
            }  # fmt: skip
            for name in ("shadow", "bones"):
                axis.add_collection(actor[name])
            for name in ("trail", "head", "slide"):
                axis.add_line(actor[name])
            if layout == "side" and index > 0:  # the reference, faintly, where it is at the same instant
                actor["ghost"] = LineCollection([], colors=[(0, 0, 0, 0.22)], linewidths=3, capstyle="round", zorder=3)
                axis.add_collection(actor["ghost"])
            self.actors.append(actor)

        if layout == "side":
            for index, (axis, clip) in enumerate(zip(self.axes, clips)):
                axis.text(0.5, 0.97, clip.label, transform=axis.transAxes, ha="center", va="top", fontsize=12,
                          color=colour(index), fontweight="bold")  # fmt: skip
            for axis in self.axes[1:]:
                axis.plot([-self.aspect, -self.aspect], [-1, 1], color="white", linewidth=3, zorder=10)
            notes = [f"grey: {clips[0].label}"] if len(clips) > 1 else []
            if len(clips) > 1:
                notes.append(f"red: foot sliding where {clips[0].label}'s is planted")
            if notes:
                self.figure.text(0.01, 0.015, "    ".join(notes), fontsize=9, color="0.25")
        else:
            handles = [Line2D([], [], color=colour(i), linewidth=3) for i in range(len(clips))]
            names = [clip.label for clip in clips]
            if len(clips) > 1:
                handles.append(Line2D([], [], marker="o", markersize=8, linestyle="none", color=SLIDE_COLOUR, markeredgecolor="darkred"))
                names.append(f"foot sliding (planted in {clips[0].label})")
            self.axes[0].legend(handles, names, loc="upper left", fontsize=10, framealpha=0.85)
        self.clock = self.figure.text(0.99, 0.015, "", ha="right", fontsize=10, color="0.25", family="monospace")

    def _floor(self, k: int) -> tuple[list[np.ndarray], list[tuple[float, float, float]]]:
        camera, tile = self.camera, self.tile
        distance = camera.distances[k]
        target = camera.targets[k]
        radius = 2.0 * distance
        n = int(math.ceil(radius / tile))
        i0, j0 = np.floor(target[0] / tile), np.floor(target[2] / tile)
        i, j = np.meshgrid(np.arange(-n, n + 1) + i0, np.arange(-n, n + 1) + j0, indexing="ij")
        i, j = i.ravel(), j.ravel()
        corners = np.stack(
            [np.stack([i + di, np.zeros_like(i), j + dj], axis=-1) * tile for di, dj in ((0, 0), (1, 0), (1, 1), (0, 1))],
            axis=1,
        )  # (K, 4, 3)
        xy, depth = camera.project(corners, k)
        centre = corners.mean(axis=1)
        away = np.linalg.norm(centre[:, [0, 2]] - target[[0, 2]], axis=-1) / radius
        keep = (depth.min(axis=1) > 0.1 * distance) & (away < 1.0)
        low, high = xy.min(axis=1), xy.max(axis=1)
        keep &= (high[:, 0] > -self.aspect) & (low[:, 0] < self.aspect) & (high[:, 1] > -1) & (low[:, 1] < 1)
        parity = ((i + j) % 2).astype(np.int64)
        fog = np.clip((away - 0.45) / 0.55, 0.0, 1.0)[:, None] ** 1.5
        base = np.array(TILE_COLOURS)[parity]
        colours = base * (1 - fog) + np.array(BACKGROUND) * fog
        return list(xy[keep]), [tuple(c) for c in colours[keep]]

    def head_size(self, depth: float, body: float) -> float:
        """Marker size in points of a head about 0.13 body sizes across at ``depth``."""
        pixels = self.camera.focal * 0.13 * body / max(depth, 1e-6) * self.panel_height_px / 2
        return pixels * 72.0 / self.figure.dpi

    def rgb(self) -> np.ndarray:
        self.canvas.draw()
        frame = np.asarray(self.canvas.buffer_rgba())[..., :3]
        return np.ascontiguousarray(frame)


def _draw_frame(scene: _Scene, k: int, trail_seconds: float) -> None:
    """Update every artist of ``scene`` to video frame ``k``."""
    camera = scene.camera
    verts, colours = scene._floor(k)
    for floor in scene.floors:
        floor.set_verts(verts)
        floor.set_facecolor(colours)
    reference = scene.clips[0]
    ref_bones = None
    body = scene.body
    for clip, actor in zip(scene.clips, scene.actors):
        f = clip.frames[k]
        joints = clip.positions[f]
        xy, depth = camera.project(joints, k)
        segments = xy[clip.bones]
        actor["bones"].set_segments(segments)
        if clip is reference:
            ref_bones = segments
        flat = joints.copy()
        flat[:, 1] = 0.0
        shadow_xy, _ = camera.project(flat, k)
        actor["shadow"].set_segments(shadow_xy[clip.bones])
        if clip.head >= 0:  # the skull's centre: a little above the head joint, along the neck
            head = joints[clip.head]
            neck = head - joints[clip.motion.parents[clip.head]]
            length = np.linalg.norm(neck)
            centre = head + (neck / length if length > 1e-6 else np.array([0.0, 1.0, 0.0])) * 0.055 * body
            centre_xy, centre_depth = camera.project(centre, k)
            actor["head"].set_data([centre_xy[0]], [centre_xy[1]])
            actor["head"].set_markersize(scene.head_size(float(centre_depth), body))
        start = max(0, f - int(round(trail_seconds * clip.motion.fps)))
        trail = clip.positions[start : f + 1, clip.motion.root].copy()
        trail[:, 1] = 0.0
        trail_xy, trail_depth = camera.project(trail, k)
        trail_xy = trail_xy[trail_depth > 0.1 * camera.distances[k]]
        actor["trail"].set_data(trail_xy[:, 0], trail_xy[:, 1])
        sliding = clip.sliding[k]
        if len(sliding):
            slide_xy, _ = camera.project(sliding, k)
            actor["slide"].set_data(slide_xy[:, 0], slide_xy[:, 1])
        else:
            actor["slide"].set_data([], [])
    for actor in scene.actors:
        if actor["ghost"] is not None:
            actor["ghost"].set_segments(ref_bones)
    total = len(scene.times)
    scene.clock.set_text(f"t = {scene.times[k]:5.2f} s   frame {k + 1}/{total}")


def _check_out(out: str | os.PathLike) -> tuple[pathlib.Path, str]:
    out = pathlib.Path(out)
    extension = out.suffix.lower()
    if extension not in FORMATS:
        raise InputError(f"unknown video format {out.suffix or '(none)'!r} (expected .mp4 or .gif)", out)
    if not out.parent.resolve().is_dir():
        raise InputError(f"folder {out.parent} does not exist", out)
    return out, extension


def render_clips(
    motions: dict[str, Motion],
    out: str | os.PathLike,
    fps: float | None = None,
    layout: str = "overlay",
    trail_seconds: float = 2.0,
    progress: bool = True,
    size: tuple[int, int] = (960, 540),
) -> pathlib.Path:
    """Render ``motions`` ({label: motion}, the first is the reference) to ``out`` (.mp4 or
    .gif, by extension), ``size`` pixels (width, height), at ``fps`` (default: the first
    motion's, at most 30). ``layout`` "overlay" draws all in one scene, "side" one panel
    each with the same camera. Shorter motions hold their last frame. Returns ``out``."""
    if not motions:
        raise ValueError("no motions to render")
    if layout not in ("overlay", "side"):
        raise ValueError(f"layout must be 'overlay' or 'side', got {layout!r}")
    if fps is not None and not (fps > 0 and math.isfinite(fps)):
        raise ValueError(f"fps must be positive, got {fps}")
    width, height = (int(v) // 2 * 2 for v in size)  # H.264 in yuv420p wants even sizes
    if width < 16 or height < 16:
        raise ValueError(f"size {size} is too small")
    out, extension = _check_out(out)
    labels, clips_in = list(motions), list(motions.values())

    out_fps = output_fps(clips_in, fps)
    longest = max(m.duration for m in clips_in)
    times = np.arange(int(math.floor(longest * out_fps + 1e-6)) + 1) / out_fps
    clips = _prepare_clips(labels, clips_in, times)
    panels = len(clips) if layout == "side" else 1
    camera = _make_camera(clips, out_fps, (width / panels) / height)
    scene = _Scene(clips, camera, layout, (width, height), times)

    from tqdm import tqdm

    bar = tqdm(total=len(times), desc=out.name, unit="frame", file=sys.stderr, disable=not progress, leave=False)
    try:
        frames = _frames(scene, trail_seconds, bar)
        if extension == ".mp4":
            _write_mp4(frames, out, (width, height), out_fps)
        else:
            _write_gif(frames, out, out_fps)
    finally:
        bar.close()
        scene.figure.clear()
    return out


def _frames(scene: _Scene, trail_seconds: float, bar):
    for k in range(len(scene.times)):
        _draw_frame(scene, k, trail_seconds)
        yield scene.rgb()
        bar.update(1)


def _write_mp4(frames, out: pathlib.Path, size: tuple[int, int], fps: float) -> None:
    import imageio_ffmpeg

    from ..formats import atomic_files

    with atomic_files(out) as temporary:  # ffmpeg writes by name; the file moves to ``out`` when done
        writer = imageio_ffmpeg.write_frames(
            temporary, size, fps=fps, quality=7, macro_block_size=2, ffmpeg_log_level="error",
            output_params=["-movflags", "+faststart"],
        )  # fmt: skip
        try:
            writer.send(None)
            for frame in frames:
                writer.send(frame)
        finally:
            writer.close()  # waits for ffmpeg to finish the file (or stops it)


def _write_gif(frames, out: pathlib.Path, fps: float) -> None:
    from PIL import Image

    from ..formats import atomic_write

    palette = None
    images = []
    for frame in frames:
        image = Image.fromarray(frame)
        if palette is None:  # one palette for the video, from the first frame and every colour it may show
            palette = _gif_palette(image)
        images.append(image.quantize(palette=palette, dither=Image.Dither.NONE))
    # GIF delays are whole centiseconds: spread the rounding so that the video keeps its pace
    ticks = np.round(np.arange(len(images) + 1) * 100.0 / fps).astype(np.int64)
    durations = [int(max(d, 1)) * 10 for d in np.diff(ticks)]
    buffer = io.BytesIO()
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:], duration=durations, loop=0,
                   optimize=False, disposal=1)  # fmt: skip
    atomic_write(out, buffer.getvalue())


def _gif_palette(first):
    """A palette image: the exact colours the artists use, and the first frame's most
    common others (its shading and antialiased edges)."""
    from matplotlib.colors import to_rgb
    from PIL import Image

    exact = [to_rgb(colour(i)) for i in range(len(COLOURS))] + [to_rgb(SLIDE_COLOUR), to_rgb("darkred"), BACKGROUND]
    exact += list(TILE_COLOURS) + [(1.0, 1.0, 1.0)]
    exact_bytes = [int(round(c * 255)) for rgb in exact for c in rgb]
    rest = first.quantize(colors=256 - len(exact), method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    entries = (rest.getpalette() or [])[: 3 * (256 - len(exact))]
    palette = Image.new("P", (1, 1))
    palette.putpalette(exact_bytes + entries + [0] * (768 - len(exact_bytes) - len(entries)))
    return palette
