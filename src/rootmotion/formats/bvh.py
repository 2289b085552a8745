"""BVH (Biovision Hierarchy) reading and writing, plain or gzip-compressed.

What the reader accepts: any hierarchy; any number and order of channels per joint,
position channels on any joint, every Euler order (per joint: orders may differ inside one
file), End Sites, tabs, CRLF, CR alone (old Mac), a UTF-8 byte-order mark, odd spacing,
joint names with spaces or colons, and what Blender's importer also reads: blank lines
around the Frames and Frame Time lines, a top-level ``JOINT`` for ``ROOT``, and a Frames
count that disagrees with the complete frame lines, negative or zero included (the lines
are read, with an :class:`~rootmotion.errors.InputWarning`). Files are read within the
limits of :func:`~rootmotion.formats.read_text_file` (size, line length), the streamed
reader's too. Refused, with
the line named: anything that is not a number, NaN or infinity, and values beyond
:data:`MAX_VALUE` (no motion holds them; near float64's limit kinematics overflows). Rotation
channels are intrinsic, applied in channel order, in degrees. A joint's position channels
replace its OFFSET (as in the Bandai-Namco files, which repeat the bone offset in them).

The joint that carries the translation (the root) is the deepest joint with position
channels at or above the joint where the rotating body begins (the common ancestor of all
joints whose rotations move), preferring one whose position channels move. Bandai-Namco's
``joint_Root`` sits above the moving ``Hips`` and is static in most clips but slides along
Z in a few; either way ``Hips`` is the root and ``joint_Root``'s motion, if any, is kept as
an animated offset.

Writing keeps the hierarchy, channel layout and every channel value the motion did not
change; changed channels are recomputed from the motion. A root without position channels
gets them when the motion moves it (a rotation-only clip with an estimated root).

The frame block is parsed by numpy's C reader (``np.loadtxt``: values and every line's
count in one pass); a slower pass runs only to name the bad line.
"""

from __future__ import annotations

import dataclasses
import functools
import io
import math
import os
import re
import warnings
from typing import Iterator

import numpy as np

from ..errors import InputError, InputWarning
from ..kinematics import quaternions as quat
from ..motion import Motion
from ..files import BOM, MAX_LINE_BYTES, DecodedReader, atomic_file, atomic_write, check_finite, longest_line, read_text_file, text_bytes, too_long_line
from ..suffixes import names_gzip, strip_motion_suffix

_POSITION = {"xposition": 0, "yposition": 1, "zposition": 2}
_ROTATION = {"xrotation": "X", "yrotation": "Y", "zrotation": "Z"}
_CANONICAL = {
    **{k: k[0].upper() + "position" for k in _POSITION},
    **{k: k[0].upper() + "rotation" for k in _ROTATION},
}
_WHITESPACE = np.zeros(256, dtype=bool)
_WHITESPACE[[9, 10, 11, 12, 13, 32]] = True
# Position channels that move less than this (cm) are a bone offset written with float noise.
_STATIC_TOLERANCE = 1e-4
# No value in a motion file is larger: 100 km in cm, 10 km in mm, an angle of 10^7 degrees
# (still exact to 1e-9 degrees). Beyond it forward kinematics loses the millimetre, and
# near float64's limit it overflows into NaN.
MAX_VALUE = 1e7
_MOTION_LINE = re.compile(rb"^[ \t]*MOTION[ \t]*\r?$", flags=re.MULTILINE | re.IGNORECASE)
_MAX_HEADER_BYTES = 1 << 26  # 64 MiB of HIERARCHY: a 100,000-joint rig


@dataclasses.dataclass
class BVHLayout:
    """What a BVH file holds beyond the :class:`Motion`, to write it back as it was."""

    channels: list[list[str]]  # per joint, canonical channel names in file order
    file_offsets: np.ndarray  # (J, 3) the OFFSET lines
    end_sites: dict[int, list[np.ndarray]]  # joint -> End Site offsets
    values: np.ndarray  # (T, C) the frame block as read
    rotations: np.ndarray  # (T, J, 4) as read: a joint whose rotations differ gets new values
    root_positions: np.ndarray  # (T, 3) as read
    offsets: np.ndarray  # offsets as read
    frame_time: str  # the Frame Time text, kept when fps is unchanged
    fps: float
    text: bytes = b""  # the frame block as read: unchanged channels are copied from it verbatim
    # the OFFSET lines' text as read, ("joint", j) or ("end", j, k) -> 3 numbers: written back as they were
    offset_texts: dict = dataclasses.field(default_factory=dict)


def end_site_offsets(motion: Motion) -> dict[int, np.ndarray]:
    """Each joint's first End Site offset, in the motion's lengths (the file's, scaled as the
    motion's bones are), for a motion read from BVH ({} for any other): a rig whose legs end at
    the ankle keeps the tip of the foot there."""
    layout = motion.source
    if not isinstance(layout, BVHLayout) or len(layout.channels) != motion.num_joints:
        return {}
    rest, read = np.linalg.norm(motion.rest_offsets(), axis=-1), np.linalg.norm(np.asarray(layout.file_offsets), axis=-1)
    return {joint: sites[0] * (rest[joint] / read[joint]) for joint, sites in layout.end_sites.items()
            if sites and read[joint] > 1e-9}


# ---------------------------------------------------------------------------------------
# reading


def read_bvh(path: str | os.PathLike) -> Motion:
    """Read a ``.bvh`` or gzip-compressed ``.bvh.gz`` file (gzip is detected by content),
    within the limits of :func:`~rootmotion.formats.read_text_file`."""
    path = os.fspath(path)
    data = read_text_file(path, "a BVH")
    try:
        motion = parse_bvh(data, path)
    except InputError as error:
        raise error.at(path) from None
    motion.name = strip_motion_suffix(os.path.basename(path))
    return motion


def parse_bvh(data: bytes | str, path: str | None = None) -> Motion:
    """Parse BVH text (bytes or str). Errors are :class:`InputError` naming the line;
    ``path`` names the file in warnings."""
    data = text_bytes(data, "a BVH")
    match = _MOTION_LINE.search(data)
    if match is None:
        if not data.lstrip().upper().startswith(b"HIERARCHY"):
            raise InputError("not a BVH file: it does not start with HIERARCHY", line=1)
        raise InputError("no MOTION section (truncated file?)", line=data.count(b"\n") + 1)
    header = _decode(data[: match.start()])
    skeleton = _parse_hierarchy(header)
    motion_line = header.count("\n") + 1
    frames, frame_time, fps, frames_line, first_data_line, block = _parse_motion_header(data[match.end():], motion_line)
    num_channels = sum(len(c) for c in skeleton["channels"])
    values = _parse_frames(block, frames, num_channels, first_data_line)
    _check_count(frames, len(values), frames_line, first_data_line, path)
    motion = _build_motion(skeleton, values, frame_time, fps)
    motion.source.text = block
    return motion


class BVHFrames:
    """A BVH file read a block of frame lines at a time, so that a long clip is never in
    memory whole (``rootmotion estimate`` streams BVH to BVH through it).

    ``header`` is the file's text up to its first frame line, as read; ``blocks()`` yields
    the text of whole frame lines; ``motions()`` the same blocks as :class:`Motion`.
    """

    def __init__(self, path: str | os.PathLike, block_bytes: int = 1 << 23):
        self.path, self.block_bytes = os.fspath(path), block_bytes
        self._reader = DecodedReader(self.path)  # the size limit holds here too
        self._raw, self._carried, self._lines, self.old_mac = self._reader.raw, 0, 1, False
        try:
            self._header()
        except BaseException:
            self.close()
            raise

    def _read(self, size: int) -> bytes:
        """Decoded bytes, refused at the first line longer than MAX_LINE_BYTES; CR line ends
        read as LF in a file that has no LF (old Mac)."""
        chunk = self._reader.read(size)
        if b"\x00" in chunk:
            raise InputError("binary data, not a BVH text file", self.path)
        longest, start, self._carried = longest_line(chunk, self._carried)
        if longest > MAX_LINE_BYTES:
            raise too_long_line(self._lines + chunk.count(b"\n", 0, start)).at(self.path)
        if self.old_mac:
            chunk = chunk.replace(b"\r", b"\n")
        self._lines += chunk.count(b"\n")
        return chunk

    def _header(self) -> None:
        """Read up to the MOTION line and the two lines after it (Frames, Frame Time), each
        byte looked at once."""
        data, searched, match = bytearray(), 0, None
        while True:
            chunk = self._read(1 << 16)
            if not data and b"\r" in chunk and b"\n" not in chunk:
                self.old_mac, chunk = True, chunk.replace(b"\r", b"\n")
            data += chunk
            if match is None:
                complete = len(data) if not chunk else data.rfind(b"\n") + 1
                match = _MOTION_LINE.search(data, searched, complete)
                searched = max(searched, complete)
            if match is not None and (not chunk or _lines_after(data, match.end(), 2)):
                break
            if not chunk:
                break
            if match is None and len(data) > _MAX_HEADER_BYTES:
                raise InputError(f"no MOTION line in the first {_MAX_HEADER_BYTES >> 20} MiB: not a BVH file", self.path)
        data = bytes(data)
        skip = len(BOM) if data.startswith(BOM) else 0
        try:
            if b"\x00" in data or match is None:
                parse_bvh(data)  # names the problem
            header = _decode(data[skip: match.start()])
            self.skeleton = _parse_hierarchy(header)
            self.frames, self.frame_time, self.fps, self.frames_line, self.first_line, rest = _parse_motion_header(
                data[match.end():], header.count("\n") + 1)
        except InputError as error:
            raise error.at(self.path) from None
        self.header = data[: len(data) - len(rest)]
        self._rest = rest
        self.root: int | None = None
        self.channels = sum(len(c) for c in self.skeleton["channels"])

    def __enter__(self) -> "BVHFrames":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._reader.close()

    def blocks(self) -> Iterator[tuple[int, bytes, bool]]:
        """``(first line number, text of whole frame lines, whether it is the last)``; one
        chunk is read ahead, so that the last block is known as such (a short last line is
        a truncated file, not a bad frame)."""
        line, pending = self.first_line, self._rest
        chunk = self._read_chunk()
        while True:
            following = self._read_chunk() if chunk else b""
            pending += chunk
            last = not following
            cut = len(pending) if last else pending.rfind(b"\n") + 1
            block, pending = pending[:cut], pending[cut:]
            if block or last:
                yield line, block, last
            line += block.count(b"\n")
            if last:
                return
            chunk = following

    def _read_chunk(self) -> bytes:
        return self._read(self.block_bytes)

    def most_frames(self) -> int:
        """The most frame lines the file's size leaves room for (each value takes at least
        two bytes; deflate packs at most 1032 bytes into one): a Frames count above it is
        a header that lies, not a clip to make room for."""
        size = os.fstat(self._raw.fileno()).st_size * (1032 if self._reader.compressed else 1)
        return size // (2 * max(self.channels, 1)) + 1

    def motions(self) -> Iterator[Motion]:
        """The motion of every block, in file order; ``frames_read`` counts them (the
        caller compares it with the header's ``frames``). The root is decided on the first
        block (``root``); :meth:`root_holds` says, once all are read, whether the whole
        file decides the same one."""
        self.frames_read, self.block_frames = 0, []  # frames per block, to rewrite the blocks in a second pass
        for line, block, last in self.blocks():
            try:
                values = _parse_frames(block, self.frames if last else None, self.channels, line, self.frames_read)
            except InputError as error:
                raise error.at(self.path) from None
            self.frames_read += len(values)
            self.block_frames.append(len(values))
            if not len(values):
                continue
            activity = _activity(_columns(tuple(map(tuple, self.skeleton["channels"]))), values)
            if self.root is None:
                self.root, self._activity = _find_root(self.skeleton["parents"], *activity), activity
            else:
                self._activity = tuple(sorted(set(a) | set(b)) for a, b in zip(self._activity, activity))
            motion = _build_motion(self.skeleton, values, self.frame_time, self.fps, self.root, activity)
            motion.name = strip_motion_suffix(os.path.basename(self.path))
            yield motion

    def root_holds(self) -> bool:
        return self.root == _find_root(self.skeleton["parents"], *self._activity)

    def root_has_position_channels(self) -> bool:
        return bool(_position_channels(self.skeleton["channels"][self.root]))

    def write_with_root(self, target: str | os.PathLike, root_positions: np.ndarray) -> None:
        """Copy the file (read again, block by block, after :meth:`motions` has read it all)
        to ``target`` with only the root's position channels rewritten from
        ``root_positions`` (T, 3), the root's translation in its parent's frame; written
        atomically, gzip-compressed if ``target`` ends in ``.gz``."""
        check_finite(root_positions, "the root positions", target)
        names = self.skeleton["channels"][self.root]
        first = sum(len(c) for c in self.skeleton["channels"][: self.root])
        channels = _position_channels(names)
        columns = np.array([first + i for i, _ in channels])
        values = np.round(root_positions[:, [axis for _, axis in channels]], 6)
        with BVHFrames(self.path, self.block_bytes) as copy, atomic_file(target, compress=names_gzip(os.fspath(target))) as out:
            out.write(copy.header)
            done = 0
            for (_, block, _), count in zip(copy.blocks(), self.block_frames):
                out.write(_splice(block, copy.channels, columns, values[done : done + count]))
                done += count


def _lines_after(data: bytearray, start: int, count: int) -> bool:
    """Whether ``data`` holds ``count`` complete non-blank lines after the line ``start`` is on
    (or a megabyte of blank ones: the header reader then says what is missing)."""
    if len(data) - start > 1 << 20:
        return True
    return sum(1 for line in bytes(data[start:]).split(b"\n")[1:-1] if line.strip()) >= count


def _decode(data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")  # joint names from old tools; every byte decodes


def _numbers(tokens: list[str], count: int, what: str, line: int) -> list[float]:
    if len(tokens) != count:
        raise InputError(f"{what} needs {count} numbers, found {len(tokens)}", line=line)
    try:
        numbers = [float(t) for t in tokens]
    except ValueError:
        raise InputError(f"{what} has a value that is not a number: {' '.join(tokens)!r}", line=line) from None
    if not all(math.isfinite(n) for n in numbers):
        raise InputError(f"{what} has a NaN or infinite value", line=line)
    if not all(abs(n) <= MAX_VALUE for n in numbers):
        raise InputError(f"{what} has a value beyond ±{MAX_VALUE:g}, which no motion holds", line=line)
    return numbers


def _parse_hierarchy(header: str) -> dict:
    """Joints (names, parents, offsets, channels) and End Sites from the HIERARCHY text.

    A folder's files share their header (one rig, one exporter), so each header is parsed
    once (:func:`_hierarchy_of`) and copied: 3 ms a file, more than parsing a second of frames."""
    parsed = _hierarchy_of(header)
    return {**parsed, "names": list(parsed["names"]), "parents": list(parsed["parents"]), "offsets": parsed["offsets"].copy(),
            "channels": [list(c) for c in parsed["channels"]], "end_sites": {j: [e.copy() for e in ends] for j, ends in parsed["end_sites"].items()},
            "offset_texts": dict(parsed["offset_texts"])}


@functools.lru_cache(maxsize=32)
def _hierarchy_of(header: str) -> dict:
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[list[str]] = []
    end_sites: dict[int, list[np.ndarray]] = {}
    offset_texts: dict[tuple, tuple[str, str, str]] = {}
    stack: list[int | str] = []  # open braces: joint index, or "end" for an End Site
    pending: int | str | None = None  # declared joint or End Site awaiting its "{"
    seen_hierarchy = False
    line_number = 0
    for line_number, raw in enumerate(header.splitlines(), start=1):
        tokens = raw.replace("{", " { ").replace("}", " } ").split()
        while tokens:
            keyword = tokens[0].upper()
            if pending is not None and keyword != "{":
                raise InputError(f"expected '{{' after the joint or End Site, found {tokens[0]!r}", line=line_number)
            if keyword == "HIERARCHY":
                seen_hierarchy = True
                tokens = tokens[1:]
            elif keyword in ("ROOT", "JOINT"):
                if keyword == "ROOT" and stack:
                    raise InputError("ROOT inside another joint (unbalanced braces?)", line=line_number)
                if stack and stack[-1] == "end":
                    raise InputError(f"{keyword} inside an End Site (End Sites have no joints below them)", line=line_number)
                # a JOINT at the top is a root, as Blender's importer reads it
                rest = tokens[1:]
                name_tokens = rest[: rest.index("{")] if "{" in rest else rest
                if not name_tokens:
                    raise InputError(f"{keyword} without a name", line=line_number)
                names.append(" ".join(name_tokens))
                parents.append(stack[-1] if stack else -1)  # type: ignore[arg-type]
                offsets.append([0.0, 0.0, 0.0])
                channels.append([])
                pending = len(names) - 1
                tokens = rest[len(name_tokens):]
            elif keyword == "END":
                if not stack or stack[-1] == "end":
                    raise InputError("End Site outside a joint's braces", line=line_number)
                pending = "end"
                tokens = tokens[2:] if len(tokens) > 1 and tokens[1].upper() == "SITE" else tokens[1:]
            elif keyword == "{":
                if pending is None:
                    raise InputError("'{' without a joint before it", line=line_number)
                if pending == "end":
                    end_sites.setdefault(_last_joint(stack), []).append(np.zeros(3))
                stack.append(pending)
                pending = None
                tokens = tokens[1:]
            elif keyword == "}":
                if not stack:
                    raise InputError("unbalanced braces: '}' closes nothing", line=line_number)
                stack.pop()
                tokens = tokens[1:]
            elif keyword == "OFFSET":
                if not stack:
                    raise InputError("OFFSET outside a joint", line=line_number)
                values = _numbers(tokens[1:4], 3, "OFFSET", line_number)
                if stack[-1] == "end":
                    end_sites[_last_joint(stack)][-1] = np.array(values)
                    offset_texts[("end", _last_joint(stack), len(end_sites[_last_joint(stack)]) - 1)] = tuple(tokens[1:4])
                else:
                    offsets[stack[-1]] = values  # type: ignore[index]
                    offset_texts[("joint", stack[-1])] = tuple(tokens[1:4])
                tokens = tokens[4:]
            elif keyword == "CHANNELS":
                if not stack or stack[-1] == "end":
                    raise InputError("CHANNELS outside a joint", line=line_number)
                try:
                    count = int(tokens[1])
                except (IndexError, ValueError):
                    raise InputError("CHANNELS needs a count", line=line_number) from None
                given = tokens[2 : 2 + count]
                if len(given) != count:
                    raise InputError(f"CHANNELS says {count} but names {len(given)}", line=line_number)
                unknown = [c for c in given if c.lower() not in _CANONICAL]
                if unknown:
                    raise InputError(f"unknown channel name {unknown[0]!r}", line=line_number)
                canonical = [_CANONICAL[c.lower()] for c in given]
                if len(set(canonical)) != len(canonical):
                    raise InputError("a channel is named twice", line=line_number)
                channels[stack[-1]] = canonical  # type: ignore[index]
                tokens = tokens[2 + count :]
            else:
                raise InputError(f"unexpected {tokens[0]!r} in HIERARCHY", line=line_number)
    if not seen_hierarchy:
        raise InputError("not a BVH file: no HIERARCHY", line=1)
    if stack:
        raise InputError("unbalanced braces: a joint is not closed before MOTION", line=line_number)
    if not names:
        raise InputError("no joints in HIERARCHY", line=line_number)
    return {"names": names, "parents": parents, "offsets": np.array(offsets), "channels": channels, "end_sites": end_sites,
            "offset_texts": offset_texts}


def _last_joint(stack: list) -> int:
    return next(item for item in reversed(stack) if item != "end")


def _parse_motion_header(data: bytes, motion_line: int):
    """Frames and Frame Time lines (blank lines around them skipped, as Blender's importer
    does); returns them with the raw frame block and its first line."""
    fields = {}
    line_number, position = motion_line, data.find(b"\n") + 1  # past the rest of the MOTION line
    for key in ("frames", "frame time"):
        while True:
            end = data.find(b"\n", position)
            end = len(data) if end < 0 else end
            text = _decode(data[position:end]).strip() if position < len(data) else ""
            line_number += 1
            position = end + 1
            if text or position > len(data):
                break
        label, _, value = text.partition(":")
        if label.strip().lower() != key:
            raise InputError(f"expected '{key.title()}:' after MOTION", line=line_number)
        fields[key] = (value.strip(), line_number)
    frames_text, frames_line = fields["frames"]
    try:
        frames = int(frames_text)
    except ValueError:
        raise InputError(f"Frames is not a whole number: {frames_text!r}", line=frames_line) from None
    time_text, time_line = fields["frame time"]
    try:
        frame_time = float(time_text)
    except ValueError:
        raise InputError(f"Frame Time is not a number: {time_text!r}", line=time_line) from None
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise InputError(f"Frame Time must be positive, got {time_text!r}", line=time_line)
    fps = 1.0 / frame_time
    if not 1e-3 <= fps <= 1e5:
        raise InputError(f"Frame Time {time_text} is not a plausible frame interval (gives {fps:.3g} fps)", line=time_line)
    if round(fps) >= 1 and abs(fps - round(fps)) < 1e-3:  # "0.0333333" means 30 fps
        fps = float(round(fps))
    block = data[min(position, len(data)):]
    return frames, time_text, fps, frames_line, line_number + 1, block


def _parse_frames(block: bytes, frames: int | None, channels: int, first_line: int, frames_before: int = 0) -> np.ndarray:
    """(frames, channels) float64 from the frame block, or an InputError naming the bad line.

    ``frames`` is the file's announced count, used only to tell a last line cut off while
    being written (None while more blocks follow); ``frames_before`` the frames of the
    blocks before this one. A count that disagrees with the complete lines is the caller's
    to report (:func:`_check_count`): the lines are what is read.

    numpy's C reader (``loadtxt``) parses and checks every line's count at once, 1.9 times
    as fast as ``np.fromstring`` of the same bytes; anything it refuses goes to
    :func:`_name_bad_line`, which finds the line and says what is wrong with it."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data": no frame lines, said below
            values = np.loadtxt(io.BytesIO(block), dtype=np.float64, comments=None, ndmin=2)
    except ValueError:
        values = None
    if values is not None and not values.size:
        return np.empty((0, channels))
    if values is None or values.shape[1] != channels or not (np.abs(values) <= MAX_VALUE).all():
        _name_bad_line(block, frames, channels, first_line, frames_before)
    return values


def _name_bad_line(block: bytes, frames: int | None, channels: int, first_line: int, frames_before: int) -> None:
    """Raise the InputError for a frame block :func:`_parse_frames` could not read: a line
    with the wrong number of values (a short last one: truncated), or a bad value."""
    raw = np.frombuffer(block, dtype=np.uint8)
    space = _WHITESPACE[raw]
    token_start = ~space
    token_start[1:] &= space[:-1]
    newlines = np.flatnonzero(raw == 10)
    line_starts = np.concatenate([[0], newlines + 1])
    line_starts = line_starts[line_starts < len(raw)]
    # tokens per line: token starts before each line's end minus those before its start
    before = np.searchsorted(np.flatnonzero(token_start), np.append(line_starts, len(raw)))
    counts = np.diff(before)
    filled = np.flatnonzero(counts)
    wrong = filled[counts[filled] != channels]
    if wrong.size:
        line = int(wrong[0])
        found = frames_before + len(filled) - 1
        if frames is not None and line == filled[-1] and found < frames:  # a short last line: cut off while being written
            raise InputError(f"truncated MOTION: {frames} frames announced, {found} complete", line=first_line + line)
        raise InputError(f"frame has {int(counts[line])} values, expected {channels}", line=first_line + line)
    _raise_bad_value(block, first_line)


def _check_count(announced: int, found: int, frames_line: int, first_line: int, path: str | None) -> None:
    """No frame lines is an error; a Frames count that disagrees with the complete frame
    lines is a warning (Blender's importer reads the lines too)."""
    said = f"{announced}, a negative count," if announced < 0 else f"{announced}"
    if not found:
        announced_text = (f"{announced} announced" if announced > 0 else "Frames says 0: the file has zero frames" if announced == 0
                          else f"Frames says {announced}, a negative count")
        raise InputError(f"no frame lines after Frame Time ({announced_text})", path, first_line)
    if found != announced:
        warnings.warn(InputWarning(f"Frames says {said} but the file has {found} frame lines; read {found}", path, frames_line),
                      stacklevel=2)


def _raise_bad_value(block: bytes, first_line: int) -> None:
    for number, line in enumerate(block.split(b"\n")):
        for token in line.split():
            try:
                value = float(token)
            except ValueError:
                raise InputError(f"not a number: {_decode(token)[:40]!r}", line=first_line + number) from None
            if not math.isfinite(value):
                raise InputError(f"NaN or infinite value {_decode(token)!r}", line=first_line + number)
            if abs(value) > MAX_VALUE:
                raise InputError(f"value {_decode(token)[:40]} is beyond ±{MAX_VALUE:g}, which no motion holds", line=first_line + number)
    raise InputError("unreadable frame data", line=first_line)


def _position_channels(names: list[str]) -> list[tuple[int, int]]:
    """``(index among the joint's channels, axis)`` of a joint's position channels."""
    return [(i, _POSITION[n.lower()]) for i, n in enumerate(names) if n.lower() in _POSITION]


@dataclasses.dataclass(frozen=True)
class _Columns:
    """Where each joint's channels are among a frame's values: made once per channel layout."""

    rotations: dict[str, tuple[list[int], np.ndarray]]  # Euler order -> joints, columns (joints, 3; -1: none, angle 0)
    positions: dict[int, list[tuple[int, int]]]  # joint -> (column, axis) of its position channels
    rotating: tuple[np.ndarray, np.ndarray, np.ndarray]  # joints with rotation channels, their columns, each one's first
    positioned: tuple[np.ndarray, np.ndarray, np.ndarray]  # the same for position channels


def _segments(columns: dict[int, list[int]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    joints = [j for j, found in columns.items() if found]
    flat = [c for j in joints for c in columns[j]]
    firsts = np.cumsum([0] + [len(columns[j]) for j in joints])[:-1]
    return np.array(joints, dtype=int), np.array(flat, dtype=int), firsts


@functools.lru_cache(maxsize=32)
def _columns(channels: tuple[tuple[str, ...], ...]) -> _Columns:
    rotations: dict[str, tuple[list[int], list[list[int]]]] = {}
    positions, rotation_columns = {}, []
    start = 0
    for joint, names in enumerate(channels):
        lowered = [n.lower() for n in names]
        if any(n in _POSITION for n in lowered):
            positions[joint] = [(start + i, axis) for i, axis in _position_channels(list(names))]
        rotating = [i for i, n in enumerate(lowered) if n in _ROTATION]
        rotation_columns.append([start + i for i in rotating])
        if rotating:
            joints, columns = rotations.setdefault(_euler_order(lowered, rotating), ([], []))
            joints.append(joint)
            columns.append([start + i for i in rotating] + [-1] * (3 - len(rotating)))
        start += len(names)
    return _Columns({order: (joints, np.array(columns)) for order, (joints, columns) in rotations.items()}, positions,
                    _segments(dict(enumerate(rotation_columns))), _segments({j: [c for c, _ in found] for j, found in positions.items()}))


def _activity(columns: _Columns, values: np.ndarray) -> tuple[list[int], list[int], list[int]]:
    """Joints whose position channels move, joints with position channels, joints whose
    rotations move: what decides the root (:func:`_find_root`)."""
    spread = np.ptp(values, axis=0) if len(values) else np.zeros(values.shape[1])

    def beyond(segments: tuple[np.ndarray, np.ndarray, np.ndarray], tolerance: float) -> list[int]:
        joints, flat, firsts = segments
        return joints[np.maximum.reduceat(spread[flat], firsts) > tolerance].tolist() if len(joints) else []

    return beyond(columns.positioned, _STATIC_TOLERANCE), list(columns.positions), beyond(columns.rotating, 0.0)


def _build_motion(skeleton: dict, values: np.ndarray, frame_time: str, fps: float, root: int | None = None,
                  activity: tuple[list[int], list[int], list[int]] | None = None) -> Motion:
    """The motion of the frames ``values``; ``root`` and their :func:`_activity` as given, or
    decided from them."""
    channels = skeleton["channels"]
    columns = _columns(tuple(map(tuple, channels)))
    frames = len(values)
    rotations = np.zeros((frames, len(channels), 4))
    rotations[..., 0] = 1.0
    for order, (joints, found) in columns.rotations.items():
        angles = values[:, found] if (found >= 0).all() else np.where(found >= 0, values[:, found], 0.0)  # (T, joints, 3)
        rotations[:, joints] = quat.from_euler(np.deg2rad(angles), order)
    activity = _activity(columns, values) if activity is None else activity
    root = _find_root(skeleton["parents"], *activity) if root is None else root
    # position channels replace a joint's OFFSET: the first frame's, or per frame where they move
    offsets = np.array(skeleton["offsets"], dtype=np.float64)
    root_positions = np.repeat(offsets[root][None], frames, axis=0)
    for column, axis in columns.positions.get(root, []):
        root_positions[:, axis] = values[:, column]
    if frames:
        for joint, found in columns.positions.items():
            for column, axis in found:
                offsets[joint, axis] = values[0, column]
        animated = [joint for joint in activity[0] if joint != root]
        if animated:  # another joint moves: offsets per frame
            offsets = np.repeat(offsets[None], frames, axis=0)
            for joint in animated:
                for column, axis in columns.positions[joint]:
                    offsets[:, joint, axis] = values[:, column]
    layout = BVHLayout(
        channels=channels,
        file_offsets=skeleton["offsets"],
        end_sites=skeleton["end_sites"],
        values=values,
        rotations=rotations.copy(),
        root_positions=root_positions.copy(),
        offsets=np.array(offsets),
        frame_time=frame_time,
        fps=fps,
        offset_texts=skeleton.get("offset_texts", {}),
    )
    return Motion(
        fps=fps,
        joint_names=skeleton["names"],
        parents=np.array(skeleton["parents"]),
        offsets=offsets,
        rotations=rotations,
        root_positions=root_positions,
        root=root,
        source=layout,
    )


def _euler_order(channels: list[str], rotation_columns: list[int]) -> str:
    """The joint's Euler order from its rotation channels; with one or two rotation channels
    the missing axes follow, at angle zero."""
    order = "".join(_ROTATION[channels[i]] for i in rotation_columns)
    return order + "".join(a for a in "XYZ" if a not in order)


def _find_root(parents: list[int], moving: list[int], has_position: list[int], rotating: list[int]) -> int:
    def chain(joint: int) -> list[int]:  # joint and its ancestors, top first
        path = []
        while joint >= 0:
            path.append(joint)
            joint = parents[joint]
        return path[::-1]

    body = chain(rotating[0]) if rotating else [0]
    for joint in rotating[1:]:
        other = chain(joint)
        common = 0
        while common < min(len(body), len(other)) and body[common] == other[common]:
            common += 1
        body = body[:common]
    for candidates in (moving, has_position):
        above = [j for j in body if j in candidates]
        if above:
            return above[-1]
    return moving[0] if moving else (has_position[0] if has_position else 0)


# ---------------------------------------------------------------------------------------
# writing


def default_layout(motion: Motion) -> BVHLayout:
    """A conventional layout for a motion that did not come from BVH: 6 channels on the
    root, ZXY rotations everywhere, position channels on every joint whose offset is
    animated (the OFFSET line holds one frame only), a zero End Site under every leaf."""
    rotation_channels = ["Zrotation", "Xrotation", "Yrotation"]
    animated = np.zeros(motion.num_joints, dtype=bool)
    if motion.offsets.ndim == 3:
        animated = np.ptp(motion.offsets, axis=0).max(axis=-1) > 0
    channels = [
        (["Xposition", "Yposition", "Zposition"] if j == motion.root or animated[j] else []) + rotation_channels
        for j in range(motion.num_joints)
    ]
    has_child = np.zeros(motion.num_joints, dtype=bool)
    has_child[motion.parents[motion.parents >= 0]] = True
    offsets = motion.offsets if motion.offsets.ndim == 2 else motion.offsets[0]
    return BVHLayout(
        channels=channels,
        file_offsets=offsets,
        end_sites={j: [np.zeros(3)] for j in np.flatnonzero(~has_child)},
        values=np.zeros((0, 0)),
        rotations=np.zeros((0, motion.num_joints, 4)),
        root_positions=np.zeros((0, 3)),
        offsets=np.zeros(0),
        frame_time="",
        fps=motion.fps,
    )


def frame_values(motion: Motion, layout: BVHLayout) -> tuple[np.ndarray, np.ndarray]:
    """(T, C) channel values for ``motion`` in ``layout``, reusing the layout's own values
    for every joint whose rotations and translation are unchanged, and (C,) which columns
    were recomputed (all of them when the layout's values do not fit the motion)."""
    frames = motion.num_frames
    reuse = layout.values.shape[0] == frames and layout.values.shape[1] == sum(len(c) for c in layout.channels)
    values = layout.values.copy() if reuse else np.zeros((frames, sum(len(c) for c in layout.channels)))
    changed = np.full(values.shape[1], not reuse)
    translations = motion.local_translations()
    same_offsets = reuse and layout.offsets.shape == motion.offsets.shape and np.array_equal(layout.offsets, motion.offsets)
    start = 0
    for joint, names in enumerate(layout.channels):
        lowered = [n.lower() for n in names]
        position_columns = [(start + i, axis) for i, axis in _position_channels(names)]
        if joint == motion.root:
            positions_changed = not (reuse and np.array_equal(layout.root_positions, motion.root_positions))
        else:
            positions_changed = not same_offsets
        if position_columns and positions_changed:
            for column, axis in position_columns:
                values[:, column] = np.round(translations[:, joint, axis], 6)
                changed[column] = True
        rotation_columns = [i for i, n in enumerate(lowered) if n in _ROTATION]
        rotation_changed = not (reuse and np.array_equal(layout.rotations[:, joint], motion.rotations[:, joint]))
        if rotation_columns and rotation_changed:
            order = _euler_order(lowered, rotation_columns)
            angles = np.rad2deg(quat.to_euler(motion.rotations[:, joint], order))
            for i, column in enumerate(rotation_columns):
                values[:, start + column] = np.round(angles[:, i], 6)
                changed[start + column] = True
        start += len(names)
    return values, changed


def format_bvh(motion: Motion) -> str:
    """The BVH text for ``motion`` (its own layout when it was read from BVH)."""
    return bvh_bytes(motion).decode("utf-8", errors="surrogateescape")


def _in_depth_first_order(motion: Motion) -> Motion:
    """``motion`` with its joints in the order a BVH hierarchy lists them (each joint followed
    by its whole subtree), as the frame lines must list their channels; a motion read from BVH
    already is. A breadth-first one (parents first, but siblings' subtrees interleaved) is
    reordered, keeping every joint's data with its name."""
    children: dict[int, list[int]] = {}
    for joint, parent in enumerate(motion.parents):
        children.setdefault(int(parent), []).append(joint)
    order: list[int] = []
    stack = list(reversed(children.get(-1, [])))
    while stack:
        joint = stack.pop()
        order.append(joint)
        stack.extend(reversed(children.get(joint, [])))
    if order == list(range(motion.num_joints)):
        return motion
    index = np.array(order)
    position = np.empty_like(index)
    position[index] = np.arange(len(index))
    old_parents = motion.parents[index]
    parents = np.where(old_parents >= 0, position[np.maximum(old_parents, 0)], -1)
    return motion.replace(joint_names=[motion.joint_names[j] for j in order], parents=parents,
                          offsets=motion.offsets[..., index, :], rotations=motion.rotations[:, index],
                          root=int(position[motion.root]), source=None)


def bvh_bytes(motion: Motion) -> bytes:
    """The BVH file for ``motion`` as bytes."""
    motion = _in_depth_first_order(motion)
    layout = motion.source if isinstance(motion.source, BVHLayout) and len(motion.source.channels) == motion.num_joints else default_layout(motion)
    layout = _with_root_translation(layout, motion)
    offsets = motion.offsets if motion.offsets.ndim == 2 else motion.offsets[0]
    lines = ["HIERARCHY"]
    children: dict[int, list[int]] = {}
    for joint, parent in enumerate(motion.parents):
        children.setdefault(int(parent), []).append(joint)

    def emit(joint: int, depth: int) -> None:
        pad = "\t" * depth
        keyword = "ROOT" if motion.parents[joint] < 0 else "JOINT"
        lines.append(f"{pad}{keyword} {motion.joint_names[joint]}")
        lines.append(pad + "{")
        # a joint with position channels gets them as its offset; keep the file's own OFFSET
        # line where the motion did not change that joint's offset
        file_offset = layout.file_offsets[joint] if joint < len(layout.file_offsets) else offsets[joint]
        kept = joint == motion.root or np.array_equal(layout.offsets, motion.offsets) or _has_position(layout, joint)
        offset = file_offset if kept else offsets[joint]
        lines.append(f"{pad}\tOFFSET {_offset_text(layout, ('joint', joint), offset) if kept else _numbers_text(offset)}")
        names = layout.channels[joint]
        if names:
            lines.append(f"{pad}\tCHANNELS {len(names)} {' '.join(names)}")
        for child in children.get(joint, []):
            emit(child, depth + 1)
        for k, site in enumerate(layout.end_sites.get(joint, [])):
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET {_offset_text(layout, ('end', joint, k), site)}", f"{pad}\t}}"])
        lines.append(pad + "}")

    for top in children.get(-1, []):
        emit(top, 0)
    frame_time = layout.frame_time if (layout.frame_time and layout.fps == motion.fps) else f"{1.0 / motion.fps:.7g}"
    lines += ["MOTION", f"Frames: {motion.num_frames}", f"Frame Time: {frame_time}"]
    header = ("\n".join(lines) + "\n").encode("utf-8")
    values, changed = frame_values(motion, layout)
    if layout.text and not changed.all():
        columns = np.flatnonzero(changed)
        return header + _splice(layout.text, values.shape[1], columns, values[:, columns])
    row = " ".join(["%.10g"] * values.shape[1])
    return header + ("\n".join([row % tuple(frame) for frame in values.tolist()]) + "\n").encode("utf-8")


def _splice(block: bytes, channels: int, columns: np.ndarray, values: np.ndarray) -> bytes:
    """The frame block (of ``channels`` values per frame) with only ``columns`` rewritten
    from ``values`` (frames, len(columns)): every other value keeps the exact text it was
    read with, and writing costs little more than copying (an estimated root changes 3 of
    a file's columns)."""
    if not len(columns):
        return block
    raw = np.frombuffer(block, dtype=np.uint8)
    body = np.concatenate([[False], ~_WHITESPACE[raw], [False]])
    edges = np.flatnonzero(body[1:] != body[:-1])  # where tokens start and end, alternately
    starts, ends = edges[0::2], edges[1::2]
    if len(starts) != len(values) * channels:
        raise InputError(f"the frames changed while being read ({len(starts)} values where {len(values) * channels} were)")
    breaks = np.flatnonzero(np.diff(columns) > 1) + 1
    runs = np.split(np.arange(len(columns)), breaks)  # consecutive changed columns, as positions in ``columns``
    rows = np.arange(len(values))[:, None] * channels
    span_starts = starts[rows + np.array([columns[run[0]] for run in runs])].ravel().tolist()
    span_ends = ends[rows + np.array([columns[run[-1]] for run in runs])].ravel().tolist()
    texts = [[(" ".join(["%.10g"] * len(run)) % tuple(row)).encode() for row in values[:, run].tolist()] for run in runs]
    texts = [text for row in zip(*texts) for text in row]  # row by row, runs in column order
    view = memoryview(block)  # slices of it are not copies
    pieces = [view[:span_starts[0]] if span_starts else view]
    for text, end, next_start in zip(texts, span_ends, span_starts[1:] + [len(block)]):
        pieces += (text, view[end:next_start])
    return b"".join(pieces)


def _with_root_translation(layout: BVHLayout, motion: Motion) -> BVHLayout:
    """The layout with position channels added to the root when the file had none but the
    motion now moves it (a rotation-only clip that got an estimated root)."""
    root = motion.root
    if _has_position(layout, root):
        return layout
    rest = layout.file_offsets[root]
    if np.allclose(motion.root_positions, rest, atol=_STATIC_TOLERANCE, rtol=0):
        return layout
    channels = [list(c) for c in layout.channels]
    channels[root] = ["Xposition", "Yposition", "Zposition"] + channels[root]
    values = layout.values
    if len(values):
        column = sum(len(c) for c in layout.channels[:root])
        values = np.insert(values, [column] * 3, np.broadcast_to(rest, (len(values), 3)), axis=1)
    return dataclasses.replace(layout, channels=channels, values=values, text=b"")


def _has_position(layout: BVHLayout, joint: int) -> bool:
    return bool(_position_channels(layout.channels[joint]))


def _num(value: float) -> str:
    return f"{float(value):.10g}"


def _numbers_text(values) -> str:
    return " ".join(_num(v) for v in values)


def _offset_text(layout: BVHLayout, key: tuple, values) -> str:
    """An OFFSET line's numbers: the text the file had where it still says them (``2.59720``
    stays ``2.59720``), else written anew."""
    text = layout.offset_texts.get(key)
    if text is not None and len(text) == 3:
        try:
            if np.array_equal(np.array([float(t) for t in text]), np.asarray(values, dtype=float)):
                return " ".join(text)
        except ValueError:
            pass
    return _numbers_text(values)


def write_bvh(motion: Motion, path: str | os.PathLike, compresslevel: int = 6) -> None:
    """Write ``motion`` as BVH; a path ending in ``.gz`` is gzip-compressed.

    The file appears complete or not at all: it is written beside the target and renamed.
    """
    for what, values in (("the rotations", motion.rotations), ("the root positions", motion.root_positions), ("the offsets", motion.offsets)):
        check_finite(values, what, path)
    atomic_write(path, bvh_bytes(motion), names_gzip(os.fspath(path)), compresslevel)
