"""Joint names read as body parts and sides: one small vocabulary for every naming convention.

Rigs name the same joints differently (``Foot_L``, ``LeftFoot``, ``lFoot``, ``foot_l``,
``foot.L``, ``Bip01 L Foot``, ``left_ankle``, ``lfoot``), so a name is not looked up in a
table per rig but read: namespaces and tool prefixes dropped (``mixamorig:``,
``Character1_``, ``DEF-``, ``ORG-``, ``MCH-``, ``Bip01``), a side taken from the pieces that
say one (``l``/``r``, ``L``/``R``, ``left``/``right``, as a separate piece, a camel-case start
as in ``lThigh``, ``LHipJoint``, or a lowercase prefix of a part word as in ``lfemur``), and
what is left, lowercased without separators and digits, is the name's *core* (``upleg``,
``femur``, ``toebase``, ``upperarm``). A part is recognised by its words in the core.

Words come in groups, tried in order (see :mod:`.skeletons`, which searches along a chain):
SMPL's ``left_ankle`` is the foot and its ``left_foot`` the toes, Mixamo's ``LeftShoulder`` is
the clavicle but SMPL's ``L_Shoulder`` the upper arm, CMU ASF's ``lwrist`` comes before its
``lhand``. ``arm``, ``leg`` and ``hip`` count only as the whole core (``LeftArm``, ``LeftLeg``,
``L_Hip``), not inside ``ForeArm``, ``UpLeg`` or ``LHipJoint``.
"""

from __future__ import annotations

import functools
import re

from ..kinematics.quaternions import _xp

# part -> groups of words, the first group that matches anywhere wins (see the module docstring)
PARTS: dict[str, tuple[tuple[str, ...], ...]] = {
    "hips": (("pelvis", "hips", "hip"),),
    "thigh": (("thigh", "upleg", "upperleg", "femur"), ("hip",)),
    "shin": (("shin", "calf", "knee", "lowerleg", "tibia", "shank", "leg"),),
    "foot": (("ankle",), ("foot",)),
    "toe": (("toe", "ball"), ("foot",)),
    "clavicle": (("clavicle", "collar"), ("shoulder",)),
    "upper_arm": (("upperarm", "humerus", "shldr", "uparm", "arm"), ("shoulder",)),
    "forearm": (("forearm", "lowerarm", "elbow", "radius", "ulna"),),
    "hand": (("wrist",), ("hand",)),
    "spine": (("spine", "abdomen", "chest", "back", "torso", "thorax", "waist"),),
    "neck": (("neck",),),
    "head": (("head",),),
}
WHOLE = frozenset({"arm", "leg", "hip", "ball"})  # words that must be the whole core

FOOT_WORDS = tuple(dict.fromkeys(w for part in ("foot", "toe") for group in PARTS[part] for w in group))
HAND_WORDS = tuple(w for group in PARTS["hand"] for w in group)

_NAMESPACE = re.compile(r"^.*[:|]")
_SEPARATORS = re.compile(r"[^A-Za-z0-9]+")
_PIECES = re.compile(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+")  # camel case and digits apart
_PREFIX = re.compile(r"def|org|mch|bip\d*|character\d*|mixamorig\d*|cc|base")
# what may follow a lowercase l/r that is a side (lfemur, rhipjoint, ltoes), not a word (lowerback, root, radius)
_STEMS = tuple(sorted({w for groups in PARTS.values() for group in groups for w in group}
                      | {"buttock", "finger", "thumb", "index", "middle", "ring", "pinky", "eye", "heel"}))


@functools.lru_cache(maxsize=4096)
def read_name(name: str) -> tuple[str | None, str]:
    """(side, core) of a joint name: side 'left', 'right' or None; the core as in the
    module docstring (``mixamorig:LeftToeBase`` -> ('left', 'toebase'))."""
    chunks = [c for c in _SEPARATORS.split(_NAMESPACE.sub("", name)) if c]
    while len(chunks) > 1 and _PREFIX.fullmatch(chunks[0].lower()):
        chunks.pop(0)
    sides: set[str] = set()
    words: list[str] = []
    for chunk in chunks:
        pieces = _PIECES.findall(chunk)
        for i, piece in enumerate(pieces):
            low = piece.lower()
            side = {"l": "left", "r": "right", "left": "left", "right": "right"}.get(low)
            first = i == 0 and (len(pieces) == 1 or pieces[1].isalpha())  # L, lThigh, LHipJoint; not L5
            last = 0 < i == len(pieces) - 1 and piece.isupper() and pieces[i - 1].isalpha()  # HandL
            if side and (len(low) > 1 or first or last):
                sides.add(side)
            elif low.isdigit():
                continue
            elif i == 0 and len(pieces) == 1 and low[0] in "lr" and low[1:].startswith(_STEMS):
                sides.add("left" if low[0] == "l" else "right")
                words.append(low[1:])
            else:
                words.append(low)
    return (sides.pop() if len(sides) == 1 else None), "".join(words)


def side_of(name: str) -> str | None:
    """'left', 'right' or None from a joint name (Foot_L, LeftUpLeg, left_hip, l_knee, lThigh,
    lfemur, thigh.L, Bip01 L Thigh, ...)."""
    return read_name(name)[0]


def has_words(name: str, words: tuple[str, ...]) -> bool:
    """Whether the name's core holds one of ``words`` (those in :data:`WHOLE` as the whole core)."""
    core = read_name(name)[1]
    return any(core == w if w in WHOLE else w in core for w in words)


def part_words(part: str) -> tuple[str, ...]:
    """Every word of a part, all groups together."""
    return tuple(w for group in PARTS[part] for w in group)


def heading_of(left_hip, right_hip):
    """The body's facing from its hip joints (..., 3), numpy or torch: the angle about +Y of
    up x (right - left) on the ground plane, 0 when facing +Z."""
    across = right_hip - left_hip
    return _xp(across).arctan2(across[..., 2], -across[..., 0])
