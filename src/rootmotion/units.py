"""Which unit a motion file's lengths are in, told from its skeleton, and the clip in centimetres.

BVH has no unit field: files come in centimetres (most capture software), metres (Blender,
some game engines), millimetres (Vicon exports), inches (MotionBuilder, 3ds Max) and the
units of CMU's ASF files and their cgspeed BVH conversions (1/0.45 inch = 5.644 cm). The
rule: take the rest pose's leg, hip to ankle along the thigh and shin (the leg length of
:mod:`rootmotion.features.contacts`). A leg of 35 to 130 in the file's numbers is taken as
centimetres, a child's to a giant's; otherwise the unit that puts the leg nearest an
adult's 80 cm (nearest by ratio) among those that put it between 35 and 130 cm. A file no
unit makes human is read in the unit that puts its leg nearest a human's (by ratio) where
that is within a factor of 2 of the range (a stylised giant's 201-unit hips in centimetres),
with a warning naming the leg and ``--units``; farther off it is refused, naming them too.
Known limits: a unit within a factor of
1.6 of centimetres cannot be told from a smaller or taller body (CMU's Daz-rig BVH files
are 1.279 cm per unit and read as centimetres, a body 22 % smaller than it was), and a
small child in inches reads as an adult in cgspeed units: ``--units`` says which. A skeleton
without two legs is taken as centimetres (the joint matching then says what it lacks).

Readers that know their unit (ASF/AMC, AMASS, FBX and glTF through Blender) convert to
centimetres themselves and say so (``Motion.units``): what they return is taken as
centimetres whatever its size (a small character's rig in Blender, legs under 35 cm).
"""

from __future__ import annotations

import warnings

import numpy as np

from .errors import InputError, InputWarning
from .motion import Motion

UNITS = {"cm": 1.0, "m": 100.0, "mm": 0.1, "inch": 2.54, "cgspeed": 2.54 / 0.45}  # centimetres per unit
HUMAN_LEG_CM = (35.0, 130.0)  # hip to ankle, a small child's to a giant's
ADULT_LEG_CM = 80.0
UNUSUAL_FACTOR = 2.0  # how far outside HUMAN_LEG_CM a leg may be read with a warning, not refused


def rest_leg_length(motion: Motion) -> float | None:
    """Hip-to-ankle length of the rest pose in the file's units, averaged over both legs;
    None for a skeleton without two legs."""
    from .features.contacts import leg_chains

    subtree, names, parents = motion.skeleton_below_root()
    lengths = np.linalg.norm(motion.rest_offsets()[subtree], axis=-1)
    try:
        legs = leg_chains(names, parents)
    except ValueError:
        return None
    return float(np.mean([lengths[chain[2:]].sum() for chain in legs.values()]))


def detect_units(motion: Motion) -> str:
    """The name (a key of :data:`UNITS`) of the unit the clip's lengths are in (the module's rule)."""
    leg = rest_leg_length(motion)
    low, high = HUMAN_LEG_CM
    if leg is None or low <= leg <= high:
        return "cm"
    human = {name: abs(np.log(leg * factor / ADULT_LEG_CM)) for name, factor in UNITS.items() if low <= leg * factor <= high}
    if human:
        return min(human, key=human.get)
    # in none: the unit whose reading is nearest the human range, by ratio
    outside = {name: max(np.log(low / (leg * factor)), np.log(leg * factor / high)) for name, factor in UNITS.items()}
    unit = min(outside, key=outside.get)
    measured = f"the rest pose's leg (hip to ankle) is {leg:.4g} long, human ({low:g} to {high:g} cm) in none of {', '.join(UNITS)} units"
    if outside[unit] > np.log(UNUSUAL_FACTOR):
        raise InputError(f"cannot tell the file's units: {measured}; give them with --units", motion.name or None)
    warnings.warn(InputWarning(f"{measured}: read as {unit} (a {leg * UNITS[unit]:.0f} cm leg); if that is wrong, "
                               "give the units with --units", motion.name or None), stacklevel=2)
    return unit


def cm_per_unit(motion: Motion, units: str | float | None = None) -> float:
    """Centimetres per unit of ``motion``'s lengths: ``units`` a name of :data:`UNITS`, a
    number of centimetres per unit, or None for the reader's (``motion.units``) or, where it
    had none, the skeleton's (:func:`detect_units`)."""
    if units is None:
        return UNITS[motion.units or detect_units(motion)]
    if isinstance(units, str):
        if units in UNITS:
            return UNITS[units]
        try:
            units = float(units)
        except ValueError:
            raise InputError(f"units must be one of {', '.join(UNITS)} or centimetres per unit, got {units!r}") from None
    if not np.isfinite(units) or units <= 0:
        raise InputError(f"units must be a positive number of centimetres per unit, got {units}")
    return float(units)


def scaled(motion: Motion, factor: float) -> Motion:
    """The clip with every length (offsets and root translations) times ``factor`` (in a unit
    its reader no longer vouches for)."""
    if factor == 1.0:
        return motion
    return motion.replace(offsets=motion.offsets * factor, root_positions=motion.root_positions * factor, units=None)
