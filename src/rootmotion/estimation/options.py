"""What a user can ask of an estimate, as one small type that travels from the command line
(or ``rootmotion.estimate(motion, **options)``) to where each option is used."""

from __future__ import annotations

import dataclasses
import os
from typing import Mapping, Union

from ..errors import InputError

JointMap = Union[Mapping[str, str], str, os.PathLike, None]  # a joint map, or a file holding one
PRECISIONS = ("auto", "float32", "bfloat16")
GROUNDS = ("flat", "network", "stance")


@dataclasses.dataclass(frozen=True)
class EstimateOptions:
    """``hop``: frames between window starts (default :func:`.stitch.default_hop`, half a
    window). ``batch_size``: windows per network call. ``smoothing``: the Gaussian's sigma in frames at the model's rate, or "auto"
    (as much as the body's own jitter asks; None: the estimator's own; 0: none). ``precision``: the network's arithmetic, "auto" (bfloat16
    where the CPU has it natively), "float32" or "bfloat16". ``plant``: hold the feet that are
    down (None: the estimator's own choice). ``contacts``: fuse with the stance foot where the
    network's contact outputs say it is down, instead of planting the feet the estimate shows
    low and slow (None: the estimator's own choice, on for a model with contact outputs).
    ``blend``: how surely each step's stance foot is down, by the estimator's learned fusion
    where it has one (None or True) or by the contact rule's ramp (False).
    ``unfamiliar``: for content unlike the model's training (dance, fights, stunts from another
    studio): contacts read from the feet alone (:class:`~rootmotion.models.footcontacts.FootContacts`)
    and the learned fusion fitted for a network that errs, which leans on the stance foot (the
    model's ``unfamiliar_blend``); None: for a clip whose feet show contacts the network misses
    (:func:`.fallback.misses_contacts`), where the model has both. ``fallback``: with the learned fusion, take more of the stance foot's step where the
    fusion is unsure of it (:mod:`.fallback`; True: by its usual signals, or a tuple of
    the signals' names). ``flight``: where no foot is down, the root on the parabola under
    g and at constant horizontal speed (:mod:`.flight`). ``travel``: the network's steps scaled
    by the model's travel calibration where it has one (:mod:`.travel`; False: as the network gives them).
    ``keep_held``: the smoothing keeps the steps taken on a foot held down closer to what the
    foot gives (:func:`.stitch.smooth_steps`; False: smooths them like the rest).
    ``ground``: where those planted feet stand, "flat" (on the floor the model's training
    data stood on; a model that kept none: as "network"), "network" (at the level the network
    puts them: stairs and slopes) or "stance" (the stance foot held in 3D, its height kept
    from step to step: :mod:`.ground`).
    ``floor``: the height at which the rig's lowest
    foot joint stands (None: the model's rig's). ``joint_map``: names the clip's joints for
    body parts (:func:`rootmotion.features.skeletons.load_joint_map`). ``keep_start``: start
    where the clip's root started (else above the origin). ``keep_height``: keep the clip's
    own root height. ``fps``: the clip's true frame rate, over a header that lies. ``units``:
    the file's unit, a name ("cm", "m", "mm", "inch", "cgspeed") or centimetres per unit
    (None: told from the skeleton, :mod:`rootmotion.units`); the result is written in it.
    ``root_bone``: put the travel on a root bone of this name for game engines
    (:mod:`.rootbone`); ``keep_sway``: the hips' whole ground position on it, the gait's sway
    included (else their path smoothed, as engines extract root motion). ``action``: the take of an FBX or glTF file to estimate, by name, or
    "all" (None: the file's first).
    ``asf``: the skeleton file of AMC inputs (None: found beside each;
    other formats ignore it). ``checks``: warn where the estimated body does what a body
    cannot (:mod:`.plausibility`: under the floor, floating, sliding, left and right
    crossed), naming the frames; ``strict``: refuse such an estimate instead (nothing written)."""

    hop: int | None = None
    batch_size: int = 64
    smoothing: float | str | None = None
    precision: str = "auto"
    plant: bool | None = None
    contacts: bool | None = None
    blend: bool | None = None
    fallback: bool | tuple[str, ...] = False
    unfamiliar: bool | None = None
    flight: bool = True
    travel: bool = True
    keep_held: bool = True
    ground: str = "flat"
    floor: float | None = None
    joint_map: JointMap = None
    keep_start: bool = True
    keep_height: bool = False
    fps: float | None = None
    units: str | float | None = None
    root_bone: str | None = None
    asf: str | None = None
    checks: bool = True
    strict: bool = False
    keep_sway: bool = False
    action: str | None = None

    def __post_init__(self) -> None:
        if self.precision not in PRECISIONS:
            raise InputError(f"precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}")
        if self.ground not in GROUNDS:
            raise InputError(f"ground must be one of {', '.join(GROUNDS)}, got {self.ground!r}")
        if isinstance(self.smoothing, str) and self.smoothing != "auto":
            raise InputError(f"smoothing must be a number of frames or auto, got {self.smoothing!r}")
        if isinstance(self.fallback, (tuple, list)):
            from .fallback import SIGNALS  # numpy only

            unknown = sorted(set(self.fallback) - set(SIGNALS))
            if unknown:
                raise InputError(f"fallback signals must be among {', '.join(SIGNALS)}, got {', '.join(unknown)}")
            object.__setattr__(self, "fallback", tuple(self.fallback))
        if self.keep_height and self.floor is not None:
            raise InputError("--floor sets the height that --keep-height keeps: give one of them")

    def replace(self, **changes) -> "EstimateOptions":
        return dataclasses.replace(self, **changes) if changes else self


def options_from(options: EstimateOptions | None, changes: dict) -> EstimateOptions:
    """``options`` (default: the defaults) with the keyword ``changes`` a caller passed."""
    return (options or EstimateOptions()).replace(**changes)
