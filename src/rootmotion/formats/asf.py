"""Acclaim ASF/AMC reading and writing (CMU, HDM05 and other Vicon-era captures), plain or gzip.

An ASF file holds the skeleton, an AMC file the motion of one clip on it. ``load("x.amc")``
reads both into one :class:`Motion`.

**Skeleton.** One joint per bone, placed at the bone's *start*, plus ``root`` (joint 0,
parent -1, which carries the translation). An ASF bone's ``direction * length`` is where the
bone *ends*, and its children start there: a joint's offset is its *parent bone's*
``direction * length`` (zero for the bones hanging from the root, which start at the root
position). A leaf bone (``ltoes``, ``head``, ``lfingers``, ...) gets one more joint,
``<bone>_end``, at its end, without rotation: the tip CMU's BVH conversions keep as an End Site,
here a joint, so that toe tips and the top of the head are in the motion. Joints are in
depth-first order of the ``:hierarchy`` section, children in the order it lists them.

**Units.** Lengths become centimetres: ``:units length L`` means one file unit is ``1/L``
inch, ``2.54 / L`` cm (``length 0.45`` in CMU and HDM05: 5.6444 cm; no length line: 1 inch).
The factor is kept in the layout (``source.cm_per_unit``) so the writer writes file units. The
ASF's angles (``axis``, ``orientation``, ``limits``) follow its ``:units angle deg|rad``; the
AMC's follow ``:DEGREES`` / ``:RADIANS``, else the ASF's. Y is up in these files, as in
:class:`Motion`: nothing is turned.

**Rotations.** A bone's local rotation (in its parent's frame) is ``C · M · C⁻¹``: ``C`` from
the bone's ``axis ax ay az XYZ`` line (angle ``ax`` about X etc., applied in the order the
letters give, so ``XYZ`` is ``Rz · Ry · Rx``) and ``M`` from the AMC values, one rotation per
``dof`` entry, applied in the order the ``dof`` line lists them (``dof rx ry rz``:
``M = Rz · Ry · Rx``); missing axes are zero. This is the Acclaim rule as CMU's own code,
``amc2bvh`` and ``AMCParser`` compute it (the ASF's directions and axes are in the world frame
of the rest pose, where every ``C · M · C⁻¹`` is the identity). The root is treated the same,
``C`` from ``orientation`` in the ``axis`` order and ``M`` from the rotation entries of
``order`` (``TX TY TZ RX RY RZ``: ``Rz · Ry · Rx``). The AMC's root ``TX TY TZ`` is the root's
position (absolute; the ASF root ``position`` is used only where ``order`` has no translation).
Bones may only have rotation dofs (``rx ry rz``); bone translation and length dofs are refused.

**Frames.** An AMC has no frame rate: 120 fps unless ``fps=`` says otherwise (CMU and HDM05
capture at 120). Frame-number lines must count up by one; each is followed by one line per bone
with dofs (``bone values...``), in any order; bones without dofs (``lhipjoint``) may be absent.
The frame block is parsed in one vectorised pass: token boundaries from the raw bytes, bone
names matched as fixed-width byte strings, every number converted at once (C ``float`` over the
tokens that are not names), values placed by their bone's columns; a slower pass runs only to
name a bad line. Values must be finite and at most :data:`.bvh.MAX_VALUE` (1e7) in magnitude in file units.

**Finding the ASF.** ``asf=`` if given; else the first ASF (``.asf`` or ``.asf.gz``, any case)
named by the AMC's subject prefix (its name up to an underscore, longest first:
``HDM_mm_hop_001_120.amc`` -> ``HDM_mm.asf``, ``02_01.amc`` -> ``02.asf``) in the AMC's folder,
then in ``../asf/``, then in an ``asf/`` folder beside any folder further up; else the only ASF
in the AMC's folder (see :func:`find_asf`).

**Writing** (``save(motion, "x.amc")``) needs a motion read from ASF/AMC: it writes the AMC, in
the file's own units and angle unit, and never rewrites the ASF (where the AMC would not find
it, a byte-for-byte copy goes beside it: :func:`write_amc`). Every value whose joint the motion did
not change keeps its exact text (a moved root rewrites only the root's ``TX TY TZ``); changed
rotations are solved back to the bone's own dofs and angles unwrapped to lie nearest the values
read (a root turned 1080 degrees stays there). A motion with another frame count (resampled) is
written whole, in the file's bone order. A motion from another format is refused: writing an ASF
is not supported (save it as BVH). The write is atomic; ``.gz`` names are gzip-compressed.
"""

from __future__ import annotations

import dataclasses
import math
import operator
import os
import re

import numpy as np

from ..errors import InputError
from ..kinematics import quaternions as quat
from ..motion import Motion
from ..files import atomic_write, read_text_file, text_bytes
from ..suffixes import names_gzip, strip_motion_suffix
from .bvh import MAX_VALUE, _WHITESPACE, _decode

DEFAULT_FPS = 120.0
INCH_CM = 2.54
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_NOT_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_ROTATION_DOF = ("rx", "ry", "rz")
_ROOT_CHANNELS = ("tx", "ty", "tz", "rx", "ry", "rz")
_END = "_end"
_DIGIT = np.zeros(256, dtype=bool)
_DIGIT[list(b"0123456789")] = True


@dataclasses.dataclass
class Bone:
    name: str
    direction: np.ndarray  # (3,) as written (file frame)
    length: float  # file units
    axis: np.ndarray  # (3,) radians, angle about each letter of axis_order
    axis_order: str  # e.g. "XYZ"
    dof: list[str]  # rotation dofs in file order: "rx", "ry", "rz"
    line: int


@dataclasses.dataclass
class ASFSkeleton:
    """What an ASF file says, in its own units."""

    bones: list[Bone]  # in :bonedata order
    children: dict[str, list[str]]  # "root" or bone name -> child bone names
    root_order: list[str]  # lower case: "tx", ..., "rz"
    root_axis: str
    root_position: np.ndarray  # file units
    root_orientation: np.ndarray  # radians
    length: float = 1.0  # the :units length value
    angle: str = "deg"
    mass: float = 1.0
    name: str = ""
    encoding: str = "utf-8"

    @property
    def cm_per_unit(self) -> float:
        return INCH_CM / self.length

    def bone(self, name: str) -> Bone:
        return self._by_name[name]

    def __post_init__(self) -> None:
        self._by_name = {b.name: b for b in self.bones}
        self._axes: dict[str, np.ndarray] = {}
        self._joints = None

    def axis_quaternion(self, name: str) -> np.ndarray:
        """C of a bone (or of ``root``: from its orientation) as a quaternion."""
        if name not in self._axes:
            if name == "root":
                self._axes[name] = _axis_quaternion(self.root_orientation, self.root_axis)
            else:
                bone = self.bone(name)
                self._axes[name] = _axis_quaternion(bone.axis, bone.axis_order)
        return self._axes[name]


@dataclasses.dataclass
class AMCLayout:
    """What an AMC file holds beyond the :class:`Motion`, to write it back as it was."""

    skeleton: ASFSkeleton
    asf_path: str | None
    header: bytes  # the text before the first frame number, as read
    body: bytes  # the frame block, as read: unchanged values are copied from it verbatim
    columns: list[tuple[str, str]]  # (bone or "root", channel) of each value column
    values: np.ndarray  # (T, C) as read, in file units and angles
    degrees: bool  # the AMC's angle unit
    first_frame: int
    bone_order: list[str]  # the bone lines of the first frame, in file order
    joint_bones: list[str | None]  # the bone (or "root") of each joint; None for end joints
    rotations: np.ndarray  # (T, J, 4) as read
    root_positions: np.ndarray  # (T, 3) as read, cm
    offsets: np.ndarray  # (J, 3) as read, cm
    newline: bytes = b"\n"

    @property
    def cm_per_unit(self) -> float:
        return self.skeleton.cm_per_unit


# ---------------------------------------------------------------------------------------
# reading


def _read_bytes(path: str, what: str) -> bytes:
    """The decoded file, within the limits of :func:`~rootmotion.formats.read_text_file`."""
    return read_text_file(path, f"an {what}")


_ASF_CACHE: dict[tuple, ASFSkeleton] = {}  # a dataset reads each skeleton once, not once per clip


def read_asf(path: str | os.PathLike) -> ASFSkeleton:
    """Read an ``.asf`` or gzip-compressed ``.asf.gz`` file (gzip is detected by content).
    The result is shared between calls on an unchanged file: treat it as read-only."""
    path = os.fspath(path)
    try:
        info = os.stat(path)
        key = (os.path.abspath(path), info.st_mtime_ns, info.st_size)
    except OSError:
        key = None
    if key in _ASF_CACHE:
        return _ASF_CACHE[key]
    data = _read_bytes(path, "ASF")
    try:
        skeleton = parse_asf(data)
    except InputError as error:
        raise error.at(path) from None
    if key is not None:
        if len(_ASF_CACHE) > 64:
            _ASF_CACHE.clear()
        _ASF_CACHE[key] = skeleton
    return skeleton


def read_amc(path: str | os.PathLike, asf: str | os.PathLike | ASFSkeleton | None = None, fps: float | None = None) -> Motion:
    """Read an ``.amc`` or ``.amc.gz`` file with its skeleton: ``asf`` (a path or a parsed
    :class:`ASFSkeleton`), else the ASF :func:`find_asf` finds. ``fps`` defaults to 120."""
    path = os.fspath(path)
    data = _read_bytes(path, "AMC")
    if isinstance(asf, ASFSkeleton):
        skeleton, asf_path = asf, None
    else:
        asf_path = os.fspath(asf) if asf is not None else find_asf(path)
        skeleton = read_asf(asf_path)
    try:
        motion = parse_amc(data, skeleton, fps)
    except InputError as error:
        raise error.at(path) from None
    motion.source.asf_path = asf_path
    motion.name = strip_motion_suffix(os.path.basename(path))
    return motion


def find_asf(amc_path: str | os.PathLike, assumed: str | None = None) -> str:
    """The ASF of an AMC file (see the module notes), or an :class:`InputError` naming the
    AMC and the names looked for; ``assumed``: an ASF path taken to be there too (what
    writing one would change)."""
    amc_path = os.fspath(amc_path)
    folder = os.path.dirname(os.path.abspath(amc_path))
    names = subject_names(os.path.basename(amc_path))
    folders = [folder]
    parent = folder
    while True:
        folders.append(os.path.join(os.path.dirname(parent), "asf"))  # ../asf, then asf/ beside each ancestor
        if os.path.dirname(parent) == parent:
            break
        parent = os.path.dirname(parent)
    listings: dict[str, dict[str, str]] = {}
    for place in dict.fromkeys(folders):
        listing = _asf_files(place)
        if assumed is not None and os.path.dirname(os.path.abspath(assumed)) == place:
            listing = dict(sorted({**listing, os.path.basename(assumed).lower(): os.path.basename(assumed)}.items()))
        listings[place] = listing
        for name in names:
            for suffix in (".asf", ".asf.gz"):
                found = listing.get((name + suffix).lower())
                if found:
                    return os.path.join(place, found)
    alone = listings[folder]
    if len(set(alone.values())) == 1:
        return os.path.join(folder, next(iter(alone.values())))
    looked = ", ".join(f"{n}.asf" for n in names)
    raise InputError(f"no ASF skeleton found: looked for {looked} (or .asf.gz) beside the AMC, in ../asf/ and in "
                     "asf/ folders above it, and for a lone ASF beside it; name it with --asf FILE (asf= in Python)", amc_path)


def _found_asf(amc_path: str, assumed: str | None = None) -> str | None:
    try:
        return find_asf(amc_path, assumed)
    except InputError:
        return None


def subject_names(amc_name: str) -> list[str]:
    """ASF names (without suffix) an AMC file name points to, best first: the name itself,
    then its prefixes up to each underscore, longest first (``02_01.amc``: ``02_01``, ``02``)."""
    stem = amc_name
    for suffix in (".amc.gz", ".amc"):
        if stem.lower().endswith(suffix):
            stem = stem[: -len(suffix)]
            break
    parts = stem.split("_")
    names = ["_".join(parts[:k]) for k in range(len(parts), 0, -1)]
    return [n for n in dict.fromkeys(names) if n]


def _asf_files(folder: str) -> dict[str, str]:
    """Lower-cased name -> name of the ASF files in ``folder`` (empty when it does not exist)."""
    try:
        entries = os.listdir(folder)
    except OSError:
        return {}
    return {e.lower(): e for e in sorted(entries) if e.lower().endswith((".asf", ".asf.gz")) and os.path.isfile(os.path.join(folder, e))}


# -- ASF ------------------------------------------------------------------------------------


def _number(token: str, what: str, line: int, allow_infinite: bool = False) -> float:
    if _NUMBER.fullmatch(token):
        value = float(token)
        if abs(value) > MAX_VALUE:
            raise InputError(f"{what}: value {token} is out of range (magnitude over {MAX_VALUE:g})", line=line)
        return value
    if _NOT_FINITE.fullmatch(token):
        if allow_infinite and "n" != token.lstrip("+-")[:1].lower():
            return float(token)
        raise InputError(f"{what} has a NaN or infinite value", line=line)
    raise InputError(f"{what} has a value that is not a number: {token[:40]!r}", line=line)


def _vector(tokens: list[str], count: int, what: str, line: int) -> np.ndarray:
    if len(tokens) != count:
        raise InputError(f"{what} needs {count} numbers, found {len(tokens)}", line=line)
    return np.array([_number(t, what, line) for t in tokens])


def _order(token: str, what: str, line: int) -> str:
    order = token.upper()
    if len(order) != 3 or set(order) != set("XYZ"):
        raise InputError(f"{what} order must be three distinct axes of XYZ, found {token[:20]!r}", line=line)
    return order


def parse_asf(data: bytes | str) -> ASFSkeleton:
    """Parse ASF text (bytes or str). Errors are :class:`InputError` naming the line."""
    data = text_bytes(data, "an ASF")
    try:
        text, encoding = data.decode("utf-8"), "utf-8"
    except UnicodeDecodeError:
        text, encoding = data.decode("latin-1"), "latin-1"
    units = {"length": 1.0, "angle": "deg", "mass": 1.0}
    root: dict = {}
    bones: list[Bone] = []
    children: dict[str, list[str]] = {}
    seen: set[str] = set()
    section = None
    name = ""
    bone: dict | None = None
    hierarchy_open = False
    parent_of: dict[str, str] = {}
    hierarchy_lines: list[tuple[int, list[str]]] = []
    line_number = last_line = 0
    for line_number, raw in enumerate(text.split("\n"), start=1):
        tokens = raw.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        last_line = line_number
        keyword = tokens[0].lower()
        if keyword.startswith(":"):
            if bone is not None:
                raise InputError(f"bone starting on line {bone['line']} has no 'end'", line=line_number)
            section = keyword
            seen.add(section)
            if section == ":name":
                name = " ".join(tokens[1:])
            elif section == ":units" and len(tokens) > 1:  # ":units length 0.45" on one line
                tokens = tokens[1:]
                keyword = tokens[0].lower()
            else:
                continue
        if section == ":units":
            if len(tokens) < 2:
                raise InputError(f"units line {raw.strip()[:40]!r} has no value", line=line_number)
            if keyword == "angle":
                unit = tokens[1].lower()
                if unit not in ("deg", "degree", "degrees", "rad", "radian", "radians"):
                    raise InputError(f"angle unit must be deg or rad, found {tokens[1][:20]!r}", line=line_number)
                units["angle"] = "rad" if unit.startswith("rad") else "deg"
            elif keyword in ("length", "mass"):
                value = _number(tokens[1], f"units {keyword}", line_number)
                if not value > 0:
                    raise InputError(f"units {keyword} must be positive, found {tokens[1]}", line=line_number)
                units[keyword] = value
        elif section == ":root":
            if keyword == "order":
                order = [t.lower() for t in tokens[1:]]
                unknown = [t for t in order if t not in _ROOT_CHANNELS]
                if unknown:
                    raise InputError(f"root order has an unknown channel {unknown[0][:20]!r} (expected TX TY TZ RX RY RZ)", line=line_number)
                if len(set(order)) != len(order):
                    raise InputError("root order names a channel twice", line=line_number)
                root["order"] = order
            elif keyword == "axis":
                if len(tokens) != 2:
                    raise InputError("root axis needs one order such as XYZ", line=line_number)
                root["axis"] = _order(tokens[1], "root axis", line_number)
            elif keyword in ("position", "orientation"):
                root[keyword] = (_vector(tokens[1:], 3, f"root {keyword}", line_number), line_number)
        elif section == ":bonedata":
            if keyword == "begin":
                if bone is not None:
                    raise InputError(f"'begin' inside the bone starting on line {bone['line']}", line=line_number)
                bone = {"line": line_number, "dof": [], "axis": np.zeros(3), "axis_order": "XYZ"}
            elif bone is None:
                raise InputError(f"{tokens[0][:40]!r} outside a bone's begin/end", line=line_number)
            elif keyword == "end":
                bones.append(_finish_bone(bone, bones, line_number))
                bone = None
            elif keyword == "name":
                if len(tokens) != 2:
                    raise InputError("bone name must be one word", line=line_number)
                bone["name"] = tokens[1]
            elif keyword == "direction":
                bone["direction"] = _vector(tokens[1:], 3, "direction", line_number)
            elif keyword == "length":
                bone["length"] = _vector(tokens[1:], 1, "length", line_number)[0]
                if bone["length"] < 0:
                    raise InputError("length is negative", line=line_number)
            elif keyword == "axis":
                if len(tokens) != 5:
                    raise InputError(f"axis needs three angles and an order such as XYZ, found {len(tokens) - 1} values", line=line_number)
                bone["axis"] = _vector(tokens[1:4], 3, "axis", line_number)
                bone["axis_order"] = _order(tokens[4], "axis", line_number)
            elif keyword == "dof":
                dof = [t.lower() for t in tokens[1:]]
                for entry in dof:
                    if entry in ("tx", "ty", "tz", "l"):
                        raise InputError(f"dof {entry} (bone translation or stretch) is not supported: only rx, ry, rz", line=line_number)
                    if entry not in _ROTATION_DOF:
                        raise InputError(f"unknown dof {entry[:20]!r} (expected rx, ry, rz)", line=line_number)
                if len(set(dof)) != len(dof):
                    raise InputError("dof names an axis twice", line=line_number)
                bone["dof"] = dof
            elif keyword == "limits" or keyword.startswith("("):
                numbers = re.findall(r"[^\s()]+", raw.strip()[6:] if keyword == "limits" else raw)
                for token in numbers:
                    _number(token, "limits", line_number, allow_infinite=True)
            # id, bodymass, cofmass and other properties are not needed
        elif section == ":hierarchy":
            if keyword == "begin":
                hierarchy_open = True
            elif keyword == "end":
                hierarchy_open = False
                section = None
            elif not hierarchy_open:
                raise InputError(f"{tokens[0][:40]!r} in :hierarchy outside begin/end", line=line_number)
            else:
                hierarchy_lines.append((line_number, tokens))
    if bone is not None:
        raise InputError(f"bone starting on line {bone['line']} has no 'end' (truncated file?)", line=last_line)
    if ":bonedata" not in seen:
        raise InputError("no :bonedata section (not an ASF file?)", line=last_line)
    if ":hierarchy" not in seen:
        raise InputError("no :hierarchy section (truncated file?)", line=last_line)
    if ":root" not in seen:
        raise InputError("no :root section", line=last_line)
    if hierarchy_open:
        raise InputError("the :hierarchy section has no 'end' (truncated file?)", line=last_line)
    names = {b.name for b in bones}
    for line, tokens in hierarchy_lines:
        parent, kids = tokens[0], tokens[1:]
        if parent != "root" and parent not in names:
            raise InputError(f"unknown bone {parent[:40]!r} in :hierarchy", line=line)
        for kid in kids:
            if kid not in names:
                raise InputError(f"unknown bone {kid[:40]!r} in :hierarchy", line=line)
            if kid in parent_of:
                raise InputError(f"bone {kid!r} has two parents ({parent_of[kid]} and {parent})", line=line)
            parent_of[kid] = parent
            children.setdefault(parent, []).append(kid)
    reached, stack = set(), ["root"]
    while stack:
        for kid in children.get(stack.pop(), []):
            reached.add(kid)
            stack.append(kid)
    lost = [b for b in bones if b.name not in reached]
    if lost:
        raise InputError(f"bone {lost[0].name!r} is not below the root in :hierarchy", line=lost[0].line)
    angle_scale = 1.0 if units["angle"] == "rad" else math.pi / 180.0
    for b in bones:
        b.axis = b.axis * angle_scale
    position = root.get("position", (np.zeros(3), 0))[0]
    orientation = root.get("orientation", (np.zeros(3), 0))[0] * angle_scale
    return ASFSkeleton(
        bones=bones,
        children=children,
        root_order=root.get("order", list(_ROOT_CHANNELS)),
        root_axis=root.get("axis", "XYZ"),
        root_position=position,
        root_orientation=orientation,
        length=units["length"],
        angle=units["angle"],
        mass=units["mass"],
        name=name,
        encoding=encoding,
    )


def _finish_bone(bone: dict, bones: list[Bone], line: int) -> Bone:
    for key in ("name", "direction", "length"):
        if key not in bone:
            raise InputError(f"bone starting on line {bone['line']} has no {key}", line=line)
    if bone["name"] == "root" or bone["name"] in {b.name for b in bones}:
        what = "is reserved for the root" if bone["name"] == "root" else "is used twice"
        raise InputError(f"bone name {bone['name']!r} {what}", line=bone["line"])
    return Bone(bone["name"], bone["direction"], float(bone["length"]), bone["axis"], bone["axis_order"], bone["dof"], bone["line"])


# -- the skeleton as joints -------------------------------------------------------------------


def _joints(skeleton: ASFSkeleton) -> tuple[list[str], list[int], np.ndarray, list[str | None]]:
    """Joint names, parents, offsets (cm) and the bone of each joint (None: an end joint)."""
    if skeleton._joints is None:
        skeleton._joints = _make_joints(skeleton)
    names, parents, offsets, bones = skeleton._joints
    return list(names), list(parents), offsets.copy(), list(bones)


def _make_joints(skeleton: ASFSkeleton) -> tuple[list[str], list[int], np.ndarray, list[str | None]]:
    cm = skeleton.cm_per_unit
    names, parents, offsets, bones = ["root"], [-1], [skeleton.root_position * cm], ["root"]
    taken = {"root", *(b.name for b in skeleton.bones)}
    stack: list[tuple[str, int]] = [(kid, 0) for kid in reversed(skeleton.children.get("root", []))]
    while stack:
        name, parent = stack.pop()
        bone = skeleton.bone(name)
        above = bones[parent]
        offset = np.zeros(3) if above == "root" else _bone_vector(skeleton.bone(above)) * cm
        joint = len(names)
        names.append(name)
        parents.append(parent)
        offsets.append(offset)
        bones.append(name)
        kids = skeleton.children.get(name, [])
        if kids:
            stack.extend((kid, joint) for kid in reversed(kids))
        else:
            end = name + _END
            while end in taken:
                end += "_"
            taken.add(end)
            names.append(end)
            parents.append(joint)
            offsets.append(_bone_vector(bone) * cm)
            bones.append(None)
    return names, parents, np.array(offsets, dtype=np.float64).reshape(-1, 3), bones


def _bone_vector(bone: Bone) -> np.ndarray:
    """Where the bone ends relative to its start, file units: direction (made unit) times length."""
    norm = float(np.linalg.norm(bone.direction))
    return bone.direction / norm * bone.length if norm > 0 else np.zeros(3)


def _axis_quaternion(angles: np.ndarray, order: str) -> np.ndarray:
    """C: rotations by ``angles[i]`` about ``order[i]``, the first applied first."""
    return quat.from_euler(np.asarray(angles, dtype=np.float64)[::-1].copy(), order[::-1])


def _dof_order(dof: list[str]) -> str:
    """The full application order for a dof list: its axes, then the missing ones."""
    axes = "".join(d[1].upper() for d in dof)
    return axes + "".join(a for a in "XYZ" if a not in axes)


def _channels(skeleton: ASFSkeleton) -> list[tuple[str, str]]:
    """(bone, channel) of each value column: the root's ``order``, then each bone's dofs, in :bonedata order."""
    columns = [("root", c) for c in skeleton.root_order]
    for bone in skeleton.bones:
        columns += [(bone.name, d) for d in bone.dof]
    return columns


def _dofs(skeleton: ASFSkeleton, name: str) -> list[str]:
    if name == "root":
        return [c for c in skeleton.root_order if c.startswith("r")]
    return skeleton.bone(name).dof


def _axis_of(skeleton: ASFSkeleton, name: str) -> np.ndarray:
    return skeleton.axis_quaternion(name)


# -- AMC --------------------------------------------------------------------------------------


def parse_amc(data: bytes | str, skeleton: ASFSkeleton, fps: float | None = None) -> Motion:
    """Parse AMC text (bytes or str) on ``skeleton``. Errors are :class:`InputError` naming the line."""
    fps = DEFAULT_FPS if fps is None else float(fps)
    if not (math.isfinite(fps) and 0 < fps <= 1e5):
        raise InputError(f"fps must be positive, got {fps}")
    data = text_bytes(data, "an AMC")
    match = re.search(rb"^[ \t]*[0-9]+[ \t\r\f\v]*$", data, flags=re.MULTILINE)
    end = match.start() if match else len(data)
    degrees = skeleton.angle == "deg"
    for number, raw in enumerate(data[:end].split(b"\n"), start=1):
        line = raw.strip()
        if not line or line.startswith(b"#"):
            continue
        if line.startswith(b":"):
            flag = line.split()[0].upper()
            if flag in (b":DEGREES", b":DEGREE"):
                degrees = True
            elif flag in (b":RADIANS", b":RADIAN"):
                degrees = False
            continue
        hint = "" if match else " (no frame numbers: not an AMC file?)"
        raise InputError(f"{_decode(line.split()[0])[:40]!r} before the first frame number{hint}", line=number)
    if match is None:
        raise InputError("no frames (no frame-number line)", line=data.count(b"\n") + 1)
    header, body = data[:end], data[end:]
    first_line = header.count(b"\n") + 1
    columns = _channels(skeleton)
    values, first_frame, order = _parse_frames(body, skeleton, columns, first_line)
    motion = _build_motion(skeleton, columns, values, degrees, fps)
    motion.source = AMCLayout(
        skeleton=skeleton,
        asf_path=None,
        header=header,
        body=body,
        columns=columns,
        values=values,
        degrees=degrees,
        first_frame=first_frame,
        bone_order=order,
        joint_bones=_joints(skeleton)[3],
        rotations=motion.rotations.copy(),
        root_positions=motion.root_positions.copy(),
        offsets=motion.offsets.copy(),
        newline=b"\r\n" if b"\r\n" in body[:4096] else b"\n",
    )
    return motion


@dataclasses.dataclass
class _Scan:
    """The frame block's tokens: where each value of each frame is in the text."""

    values: np.ndarray  # (T, C)
    starts: np.ndarray  # (T, C) byte offsets of each value's token
    ends: np.ndarray
    first_frame: int
    order: list[str]


def _parse_frames(body: bytes, skeleton: ASFSkeleton, columns: list[tuple[str, str]], first_line: int):
    scan = _scan(body, skeleton, columns, first_line)
    return scan.values, scan.first_frame, scan.order


def _scan(body: bytes, skeleton: ASFSkeleton, columns: list[tuple[str, str]], first_line: int) -> _Scan:
    """Tokenise the frame block and place every value (vectorised; see the module notes)."""
    raw = np.frombuffer(body, dtype=np.uint8)
    inside = np.concatenate([[False], ~_WHITESPACE[raw], [False]])
    edges = np.flatnonzero(inside[1:] != inside[:-1])
    starts, ends = edges[0::2], edges[1::2]
    newlines = np.flatnonzero(raw == 10)
    token_line = np.searchsorted(newlines, starts)  # line of each token, from 0
    first = np.ones(len(starts), dtype=bool)
    first[1:] = token_line[1:] != token_line[:-1]
    token_id = np.arange(len(starts))  # the index in body.split(), comments included
    # comment lines, wherever they are, are skipped
    comment_lines = token_line[first & (raw[starts] == ord("#"))]
    if comment_lines.size:
        keep = ~np.isin(token_line, comment_lines)
        starts, ends, token_line, first, token_id = starts[keep], ends[keep], token_line[keep], first[keep], token_id[keep]
    count = len(starts)
    heads = np.flatnonzero(first)  # the first token of each line
    per_line = np.diff(np.append(heads, count))
    head_lengths = ends[heads] - starts[heads]
    whole = np.zeros(len(heads), dtype=bool)
    alone = np.flatnonzero((per_line == 1) & (head_lengths <= 18))  # a frame number, if all digits
    if alone.size:
        index = np.minimum(starts[heads[alone]][:, None] + np.arange(18), len(raw) - 1)
        whole[alone] = (_DIGIT[raw[index]] | (np.arange(18) >= head_lengths[alone][:, None])).all(axis=1)
    digit_first = _DIGIT[raw[starts[heads]]] & (per_line > 1)
    if digit_first.any():  # "12 0.5": a frame number with values after it, or a bone named like one
        h = np.flatnonzero(digit_first)[0]
        token = _decode(body[starts[heads[h]]:ends[heads[h]]])[:40]
        if token.isdigit():
            raise InputError("a frame number must be alone on its line", line=first_line + int(token_line[heads[h]]))
    frame_head = whole & (per_line == 1)
    # bone names: the first token of every other line, matched as fixed-width byte strings
    bone_heads = heads[~frame_head]
    names = ["root", *(b.name for b in skeleton.bones)]
    encoded = [n.encode(skeleton.encoding, errors="replace") for n in names]
    width = max(len(n) for n in encoded)
    lengths = ends[bone_heads] - starts[bone_heads]
    index = np.minimum(starts[bone_heads][:, None] + np.arange(width), max(len(raw) - 1, 0))
    gathered = np.where(np.arange(width) < lengths[:, None], raw[index] if len(raw) else 0, 0).astype(np.uint8)
    keys = np.ascontiguousarray(gathered).view(f"S{width}").ravel()
    table = np.array(encoded, dtype=f"S{width}")
    sorter = np.argsort(table)
    found = np.searchsorted(table, keys, sorter=sorter)
    found = sorter[np.minimum(found, len(table) - 1)]
    unknown = (table[found] != keys) | (lengths > width)
    if unknown.any():
        head = bone_heads[np.flatnonzero(unknown)[0]]
        token = _decode(body[starts[head]:ends[head]])[:40]
        line = first_line + int(token_line[head])
        if re.match(r"[-+.0-9]", token):
            raise InputError(f"expected a frame number (a whole number) or a bone name, found {token!r}", line=line)
        raise InputError(f"unknown bone {token!r} (not in the ASF)", line=line)
    bone_of_head = np.full(len(heads), -1)
    bone_of_head[~frame_head] = found
    # the line of every token, as an index into heads
    head_of_token = np.cumsum(first) - 1
    dof_counts = np.array([len(skeleton.root_order)] + [len(b.dof) for b in skeleton.bones])
    wrong = np.flatnonzero(~frame_head & (per_line - 1 != dof_counts[np.maximum(bone_of_head, 0)]))
    if wrong.size:
        h = wrong[0]
        name = names[bone_of_head[h]]
        line = first_line + int(token_line[heads[h]])
        raise InputError(f"{name} has {int(per_line[h]) - 1} values, the ASF gives it {dof_counts[bone_of_head[h]]} ({' '.join(_dofs_or_order(skeleton, name)) or 'no dof'})", line=line)
    # every number at once, by float() in C over the tokens that are not names: it takes
    # exactly the plain decimal numbers, plus nan/inf (caught as not finite) and digits with
    # underscores (caught here)
    numeric = np.ones(count, dtype=bool)
    numeric[bone_heads] = False
    number_starts, number_ends = starts[numeric], ends[numeric]
    underscores = np.flatnonzero(raw == ord("_"))
    if underscores.size:
        holder = np.searchsorted(starts, underscores, side="right") - 1
        if (numeric[holder] & (underscores < ends[holder])).any():
            _raise_bad_value(body, number_starts, number_ends, token_line[numeric], first_line)
    values = np.empty(0)
    wanted = token_id[numeric].tolist()
    tokens = body.split()
    try:
        picked = operator.itemgetter(*wanted)(tokens) if len(wanted) > 1 else tuple(tokens[i] for i in wanted)
        values = np.array(picked, dtype=np.float64)
    except (ValueError, TypeError):
        pass
    if values.size != len(number_starts) or not np.isfinite(values).all():
        _raise_bad_value(body, number_starts, number_ends, token_line[numeric], first_line)
    too_big = np.abs(values) > MAX_VALUE
    is_frame_number = frame_head[head_of_token[numeric]]
    frame_numbers = values[is_frame_number]
    frame_lines = token_line[numeric][is_frame_number]
    jumps = np.flatnonzero(np.diff(frame_numbers) != 1)
    if jumps.size:
        j = jumps[0]
        raise InputError(f"frame number {int(frame_numbers[j + 1])} after {int(frame_numbers[j])}: frame numbers must count up by one",
                         line=first_line + int(frame_lines[j + 1]))
    too_big &= ~is_frame_number
    if too_big.any():
        k = np.flatnonzero(too_big)[0]
        token = _decode(body[number_starts[k]:number_ends[k]])
        raise InputError(f"value {token} is out of range (magnitude over {MAX_VALUE:g} in file units)", line=first_line + int(token_line[numeric][k]))
    frames = len(frame_numbers)
    # place each value: row = its frame, column = its bone's first column + its place on the line
    frame_of_head = np.cumsum(frame_head) - 1
    column_start = np.concatenate([[0], np.cumsum(dof_counts)])[:-1]
    value_tokens = np.flatnonzero(numeric)[~is_frame_number]
    value_heads = head_of_token[value_tokens]
    rows = frame_of_head[value_heads]
    cols = column_start[bone_of_head[value_heads]] + (value_tokens - heads[value_heads] - 1)
    # each bone with dofs once per frame
    bone_lines = np.flatnonzero(~frame_head)
    cell = frame_of_head[bone_lines] * len(names) + bone_of_head[bone_lines]
    seen = np.bincount(cell, minlength=frames * len(names)).reshape(frames, len(names))
    twice = np.flatnonzero(seen[frame_of_head[bone_lines], bone_of_head[bone_lines]] > 1)
    if twice.size:
        # the second line of the first bone seen twice
        duplicate = cell[twice]
        _, first_seen = np.unique(duplicate, return_index=True)
        later = np.setdiff1d(np.arange(len(duplicate)), first_seen)
        h = bone_lines[twice[later[0]]]
        raise InputError(f"{names[bone_of_head[h]]} appears twice in frame {int(frame_numbers[frame_of_head[h]])}",
                         line=first_line + int(token_line[heads[h]]))
    missing = (seen == 0) & (dof_counts > 0)
    if missing.any():
        frame, bone = np.argwhere(missing)[0]
        frame_head_line = first_line + int(frame_lines[frame])
        cut = " (truncated file?)" if frame == frames - 1 else ""
        raise InputError(f"frame {int(frame_numbers[frame])} has no line for {names[bone]}{cut}", line=frame_head_line)
    table_values = np.zeros((frames, len(columns)))
    table_values[rows, cols] = values[~is_frame_number]
    token_starts = np.zeros((frames, len(columns)), dtype=np.int64)
    token_ends = np.zeros((frames, len(columns)), dtype=np.int64)
    token_starts[rows, cols] = starts[value_tokens]
    token_ends[rows, cols] = ends[value_tokens]
    in_first = bone_lines[frame_of_head[bone_lines] == 0]
    order = [names[b] for b in bone_of_head[in_first]]
    return _Scan(table_values, token_starts, token_ends, int(frame_numbers[0]), order)


def _dofs_or_order(skeleton: ASFSkeleton, name: str) -> list[str]:
    return [c.upper() for c in skeleton.root_order] if name == "root" else skeleton.bone(name).dof


def _raise_bad_value(body: bytes, starts: np.ndarray, ends: np.ndarray, lines: np.ndarray, first_line: int) -> None:
    """The slow pass: name the first token that is not a plain finite number."""
    for start, end, line in zip(starts.tolist(), ends.tolist(), lines.tolist()):
        token = _decode(body[start:end])
        if _NUMBER.fullmatch(token):
            if not math.isfinite(float(token)):
                raise InputError(f"value {token[:40]} is out of range", line=first_line + line)
            continue
        if _NOT_FINITE.fullmatch(token):
            raise InputError(f"NaN or infinite value {token!r}", line=first_line + line)
        raise InputError(f"not a number: {token[:40]!r}", line=first_line + line)
    raise InputError("unreadable frame data", line=first_line)


def _build_motion(skeleton: ASFSkeleton, columns: list[tuple[str, str]], values: np.ndarray, degrees: bool, fps: float) -> Motion:
    names, parents, offsets, joint_bones = _joints(skeleton)
    frames = len(values)
    cm = skeleton.cm_per_unit
    column_of = {c: i for i, c in enumerate(columns)}
    root_positions = np.repeat(skeleton.root_position[None] * cm, frames, axis=0)
    for axis, channel in enumerate(("tx", "ty", "tz")):
        if ("root", channel) in column_of:
            root_positions[:, axis] = values[:, column_of["root", channel]] * cm
    rotations = quat.identity((frames, len(names)))
    angle_scale = math.pi / 180.0 if degrees else 1.0
    by_order: dict[str, tuple[list[int], list[np.ndarray], list[np.ndarray]]] = {}
    for joint, bone in enumerate(joint_bones):
        if bone is None:
            continue
        dof = _dofs(skeleton, bone)
        if not dof:
            continue
        order = _dof_order(dof)
        angles = np.zeros((frames, 3))
        angles[:, : len(dof)] = values[:, [column_of[bone, d] for d in dof]] * angle_scale
        joints, angle_list, axes = by_order.setdefault(order, ([], [], []))
        joints.append(joint)
        angle_list.append(angles[:, ::-1])
        axes.append(_axis_of(skeleton, bone))
    for order, (joints, angle_list, axes) in by_order.items():
        moved = quat.from_euler(np.stack(angle_list, axis=1), order[::-1])
        c = np.stack(axes)
        rotations[:, joints] = quat.multiply(quat.multiply(c, moved), quat.conjugate(c))
    return Motion(fps=fps, joint_names=names, parents=np.array(parents), offsets=offsets, rotations=rotations,
                  root_positions=root_positions, root=0, units="cm")


# ---------------------------------------------------------------------------------------
# writing


def amc_bytes(motion: Motion) -> bytes:
    """The AMC file for ``motion`` (read from ASF/AMC) as bytes."""
    layout = motion.source
    if not isinstance(layout, AMCLayout):
        raise InputError("an AMC file can only be written for a motion read from ASF/AMC (writing a new ASF skeleton is "
                         "not supported): save it as .bvh instead")
    if list(motion.joint_names) != _joints(layout.skeleton)[0] or motion.root != 0:
        raise InputError("the motion's joints are not those of its ASF skeleton: AMC can only be written for the skeleton it was read with")
    if motion.offsets.shape != layout.offsets.shape or not np.allclose(motion.offsets, layout.offsets, rtol=0, atol=1e-6):
        raise InputError("the motion's bone offsets differ from its ASF skeleton's: the AMC cannot hold them (the ASF is not rewritten)")
    skeleton = layout.skeleton
    frames = motion.num_frames
    same_frames = frames == len(layout.values)
    cm = skeleton.cm_per_unit
    angle_scale = 180.0 / math.pi if layout.degrees else 1.0
    column_of = {c: i for i, c in enumerate(layout.columns)}
    if same_frames:
        values, reference = layout.values.copy(), layout.values
    else:  # resampled: every value from the motion, each near the value read at the same time
        values = np.zeros((frames, len(layout.columns)))
        times = np.linspace(0, len(layout.values) - 1, frames) if frames > 1 else np.zeros(frames)
        reference = layout.values[np.rint(times).astype(np.int64)]
    changed = np.full(len(layout.columns), not same_frames)
    moved = not (same_frames and np.array_equal(motion.root_positions, layout.root_positions))
    if moved:
        translation = [(axis, c) for axis, c in enumerate(("tx", "ty", "tz")) if ("root", c) in column_of]
        if len(translation) < 3:
            fixed = [axis for axis in range(3) if axis not in {a for a, _ in translation}]
            if not np.allclose(motion.root_positions[:, fixed], skeleton.root_position[fixed] * cm, rtol=0, atol=1e-6):
                raise InputError("the ASF root's order has no translation channel for a direction the root moves in: the AMC cannot hold it")
        for axis, channel in translation:
            column = column_of["root", channel]
            values[:, column] = np.round(motion.root_positions[:, axis] / cm, 6)
            changed[column] = True
    for joint, bone in enumerate(layout.joint_bones):
        dof = [] if bone is None else _dofs(skeleton, bone)
        if not dof:
            if np.abs(motion.rotations[:, joint, 1:]).max(initial=0.0) > 1e-6:
                raise InputError(f"the motion rotates {motion.joint_names[joint]}, which has no dof in the ASF: the AMC cannot hold it")
            continue
        if (same_frames and np.array_equal(motion.rotations[:, joint], layout.rotations[:, joint])):
            continue
        cols = [column_of[bone, d] for d in dof]
        c = _axis_of(skeleton, bone)
        local = quat.multiply(quat.multiply(quat.conjugate(c), motion.rotations[:, joint]), c)
        angles = _solve_dofs(local, dof, reference[:, cols] / angle_scale)
        values[:, cols] = np.round(angles * angle_scale, 6)
        changed[cols] = True
    if not np.isfinite(values[:, changed]).all():
        raise InputError("the motion has non-finite values (NaN or infinity); nothing written")
    if same_frames:
        if not changed.any():
            return layout.header + layout.body
        scan = _scan(layout.body, skeleton, layout.columns, layout.header.count(b"\n") + 1)
        columns = np.flatnonzero(changed)
        return layout.header + _splice(layout.body, scan.starts[:, columns], scan.ends[:, columns], values[:, columns])
    return layout.header + _format_frames(layout, values)


def _solve_dofs(local: np.ndarray, dof: list[str], reference: np.ndarray) -> np.ndarray:
    """Angles (T, len(dof)) in radians, in dof order, whose rotation is ``local`` (M), each
    unwrapped to lie nearest ``reference``. With fewer than three dofs the missing axes sit
    where Euler angles leave the kept ones their full range; a rotation the dofs cannot make
    is projected onto them."""
    n = len(dof)
    axes = [d[1].upper() for d in dof]
    missing = [a for a in "XYZ" if a not in axes]
    if n == 3:
        order = "".join(axes[::-1])  # M = R_a2 R_a1 R_a0
        euler = quat.to_euler(local, order)[:, ::-1]  # in dof order
        other = euler + np.array([np.pi, 0.0, np.pi])
        other[:, 1] = np.pi - euler[:, 1]
        first, second = _nearest(euler, reference), _nearest(other, reference)
        pick = np.abs(second - reference).sum(axis=1) < np.abs(first - reference).sum(axis=1)
        return np.where(pick[:, None], second, first)
    if n == 2:
        order = axes[1] + missing[0] + axes[0]  # R_a1 R_m R_a0, the missing angle in the middle
        euler = quat.to_euler(local, order)
        return _nearest(euler[:, [2, 0]], reference)
    order = axes[0] + missing[0] + missing[1]
    return _nearest(quat.to_euler(local, order)[:, :1], reference)


def _nearest(angles: np.ndarray, reference: np.ndarray) -> np.ndarray:
    return angles + 2 * np.pi * np.round((reference - angles) / (2 * np.pi))


def _formatted(values: np.ndarray) -> list[bytes]:
    return [("%.10g" % v).encode() for v in values.ravel().tolist()]


def _splice(body: bytes, starts: np.ndarray, ends: np.ndarray, values: np.ndarray) -> bytes:
    """``body`` with the tokens at ``starts``/``ends`` replaced by ``values``; every other byte as read."""
    order = np.argsort(starts.ravel(), kind="stable")
    starts, ends = starts.ravel()[order].tolist(), ends.ravel()[order].tolist()
    formatted = _formatted(values)
    texts = [formatted[i] for i in order.tolist()]
    view = memoryview(body)
    pieces: list = []
    done = 0
    for start, end, text in zip(starts, ends, texts):
        pieces += (view[done:start], text)
        done = end
    pieces.append(view[done:])
    return b"".join(pieces)


def _format_frames(layout: AMCLayout, values: np.ndarray) -> bytes:
    """A whole frame block: frame numbers from the file's first, bones in its first frame's order."""
    column_of = {c: i for i, c in enumerate(layout.columns)}
    skeleton = layout.skeleton
    nl = layout.newline
    lines_per_bone = []
    for bone in layout.bone_order:
        channels = skeleton.root_order if bone == "root" else skeleton.bone(bone).dof
        cols = [column_of[bone, c] for c in channels]
        name = bone.encode(skeleton.encoding, errors="replace")
        texts = _formatted(values[:, cols])
        k = len(cols)
        lines_per_bone.append([b" ".join([name, *texts[i * k:(i + 1) * k]]) for i in range(len(values))])
    out = []
    for frame in range(len(values)):
        out.append(str(layout.first_frame + frame).encode())
        out.extend(lines[frame] for lines in lines_per_bone)
    return nl.join(out) + nl


def write_amc(motion: Motion, path: str | os.PathLike, compresslevel: int = 6) -> None:
    """Write ``motion`` (read from ASF/AMC) as AMC; a path ending in ``.gz`` is gzip-compressed.
    The motion's ASF is never rewritten; where the AMC would not find it (written to another
    folder), a copy goes beside it under its own name, since an AMC holds no skeleton and a
    folder of them without one opens nowhere. Atomic, as every writer here."""
    try:
        data = amc_bytes(motion)
        skeleton = _skeleton_to_place(motion, os.fspath(path))
    except InputError as error:
        raise error.at(path) from None
    atomic_write(path, data, names_gzip(os.fspath(path)), compresslevel)
    if skeleton is not None:
        atomic_write(*skeleton)


def _skeleton_to_place(motion: Motion, amc_path: str) -> tuple[str, bytes] | None:
    """Where the motion's ASF must be copied for an AMC at ``amc_path`` to read back with it,
    and its bytes; None where :func:`find_asf` finds it (or an identical copy) already."""
    source = getattr(motion.source, "asf_path", None)
    if source is None:  # parsed from a skeleton given in memory: nothing to copy
        return None
    found = _found_asf(amc_path)
    if found is not None and os.path.samefile(found, source):  # written beside its own: nothing to read
        return None
    if found is not None and _read_bytes(found, "ASF") == _read_bytes(source, "ASF"):  # an identical copy
        return None
    target = os.path.join(os.path.dirname(os.path.abspath(amc_path)), os.path.basename(source))
    if os.path.exists(target) or _found_asf(amc_path, target) != target:
        raise InputError(f"the ASF {os.path.basename(found or target)} there is another skeleton, which this AMC would be "
                         f"read with: write it to a folder without one, or beside {os.path.basename(source)}")
    with open(source, "rb") as file:  # as it is, compressed or not
        return target, file.read()
