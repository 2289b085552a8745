"""Procedural walking and running clips whose root trajectory and foot contacts are known exactly.

Why: captured data may not be redistributed with the package, yet the README, the
``rootmotion demo`` command and the tests need motion. These clips are built so that the
answers are known: the root (``Hips``) trajectory is returned alongside the motion, the
ankle of a stance foot does not move at all (so a "planted foot" baseline must recover the
root exactly on a walk), and a run has real flight phases in which the root is ballistic
(where such a baseline must fail).

Skeleton. The hierarchy and joint order are the Bandai-Namco capture skeleton's (a static
``joint_Root`` at the origin above the moving ``Hips``), so models trained on that data can
be fed these clips after a rest-pose conversion. The rest pose is our own clean Y-up T-pose,
facing +Z, left side at +X. Proportions are fractions of standing height H, after Drillis
and Contini's segment table (as printed in Winter, *Biomechanics and Motor Control of Human
Movement*): ankle 0.039 H above the floor, knee 0.285 H, hip joints 0.530 H and 0.10 H
apart, pelvis (``Hips``) 0.550 H, ``Spine`` 0.60 H, ``Chest`` 0.70 H, shoulder joints 0.818 H
and 0.23 H apart, ``Neck`` 0.82 H, ``Head`` (skull base) 0.89 H, upper arm 0.186 H, forearm
0.146 H, ankle to the ball of the foot (``Toes``, on the floor) 0.08 H forward. As there is
no joint at the top of the head and the pelvis-to-hip bones run sideways,
:meth:`Motion.skeleton_height` reports about 0.97 H.

Gait model. Footprints are planned on the ground, alternating left and right along a path
of constant curvature; footprint k has its mid-stance at time m_k, when the hips pass over
it. Each foot stays flat with its ankle fixed for its whole contact (``duty`` steps long,
centred on mid-stance): 1.1 steps in a walk (10 % double support per step; real walking has
about 20 %, but a foot that is planted flat, with no heel or toe roll, cannot sweep that
far without a deep crouch) and 1 - ``flight_fraction`` steps in a run. A set drawn with
``foot_roll`` rolls its planted feet instead, as captured feet do: down about the heel after
touchdown, flat, then up about the toes before toe-off, so that the ankle moves on under the
hips in late stance (``contacts`` then marks the flat part only). Swing feet move from
one footprint to the next by a smoothstep forward and a parabolic lift (the foot leaves and
lands with some vertical speed, as after a toe-off push; a lift starting at rest would
lag behind the hips and force them lower), pitched so that the toes clear the floor. The hips follow the path at the gait speed, sway towards the
stance foot and face along the path. Height: a walk bobs like a compass gait (highest at
mid-stance); a run follows a spring-mass shape, a C2 quartic around each mid-stance (lowest
there) joined to the exact ballistic parabola of the flight (g = 981 cm/s^2). The level of
that curve is chosen from the feet, frame by frame, as the highest smooth curve that keeps
every hip-ankle distance within 99 % of the leg's length, so the legs never over-extend;
then analytic two-bone IK (knee bending forward) reaches every ankle target exactly. The
trunk counter-rotates against the pelvis, arms hang and swing against the legs with bent
elbows, and the head stays level, facing along the path.

The price of exactly planted flat feet: a planted ankle must follow the hips over the whole
contact (0.7 x 130 cm in the default run), so the default run sits low, with hips about
15-25 % under their standing height and the knee bent up to about 85 degrees at mid-stance
(real runners: about 45); the walk's stance knee bends 16-38 degrees.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np

from .kinematics import quaternions as quat
from .motion import GRAVITY_CM_S2, Motion

__all__ = [
    "SKELETON_NAMES",
    "SKELETON_PARENTS",
    "ProceduralClip",
    "skeleton",
    "walk",
    "run",
    "walk_clip",
    "run_clip",
    "demo_clip",
    "KINDS",
    "DEFAULT_KINDS",
    "variety",
    "write_set",
]

SKELETON_NAMES: tuple[str, ...] = (
    "joint_Root", "Hips", "Spine", "Chest", "Neck", "Head",
    "Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L",
    "Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R",
    "UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L",
    "UpperLeg_R", "LowerLeg_R", "Foot_R", "Toes_R",
)  # fmt: skip
SKELETON_PARENTS: tuple[int, ...] = (-1, 0, 1, 2, 3, 4, 3, 6, 7, 8, 3, 10, 11, 12, 1, 14, 15, 16, 1, 18, 19, 20)

_J = {name: index for index, name in enumerate(SKELETON_NAMES)}
_SIDES = ("L", "R")  # footprint k is a left foot when k is even
_REACH = 0.99  # the hip-ankle distance never exceeds this fraction of thigh + shank

# Rest pose, in fractions of standing height: each joint's offset from its parent (left side;
# the right side mirrors X).
_OFFSETS = {
    "Hips": (0.0, 0.550, 0.0),
    "Spine": (0.0, 0.050, 0.0),
    "Chest": (0.0, 0.100, 0.0),
    "Neck": (0.0, 0.120, 0.0),
    "Head": (0.0, 0.070, 0.0),
    "Shoulder": (0.020, 0.118, 0.0),
    "UpperArm": (0.095, 0.0, 0.0),
    "LowerArm": (0.186, 0.0, 0.0),
    "Hand": (0.146, 0.0, 0.0),
    "UpperLeg": (0.050, -0.020, 0.0),
    "LowerLeg": (0.0, -0.245, 0.0),
    "Foot": (0.0, -0.246, 0.0),
    "Toes": (0.0, -0.039, 0.080),
}


def skeleton(height_cm: float = 165.0) -> np.ndarray:
    """(22, 3) rest offsets in centimetres for a person ``height_cm`` tall (T-pose, Y up, facing +Z).

    ``joint_Root`` sits at the origin; the Hips offset is the pelvis's standing height.
    """
    if not (height_cm > 0 and math.isfinite(height_cm)):
        raise ValueError(f"height_cm must be positive, got {height_cm}")
    offsets = np.zeros((len(SKELETON_NAMES), 3))
    for index, name in enumerate(SKELETON_NAMES[1:], start=1):
        base, _, side = name.partition("_")
        offset = np.array(_OFFSETS[base])
        if side == "R":
            offset[0] = -offset[0]
        offsets[index] = offset * height_cm
    return offsets


@dataclasses.dataclass(frozen=True)
class ProceduralClip:
    """A generated motion with its ground truth.

    ``contacts`` (T, 2) bool is [left, right]: the foot is planted, its ankle fixed in the
    world. ``root_positions`` (T, 3) is the Hips' world position in centimetres.
    """

    motion: Motion
    contacts: np.ndarray
    root_positions: np.ndarray


@dataclasses.dataclass(frozen=True)
class _Style:
    """One gait's constants. Lengths are fractions of standing height, angles radians."""

    step_length_cm: float
    speed_cm_s: float
    duty: float  # each foot's planted time, in steps
    lift: float  # peak ankle lift in swing
    width: float  # footprint distance from the path's centre line
    sway: float  # hips' sideways sway towards the stance foot
    pelvis_yaw: float
    pelvis_roll: float
    thorax_yaw: float
    lean: float  # trunk's forward lean
    arm_swing: float
    elbow: float
    elbow_swing: float
    toe_out: float
    heel_strike: float = 0.0  # toes-up pitch at touchdown, the foot rolling down about its heel
    heel_rise: float = 0.0  # heel-up pitch at toe-off, the foot rolling up about its toes
    heel_off: float = 0.5  # fraction of the contact after which the heel rises


def _walk_style(step_length_cm: float, speed_cm_s: float) -> _Style:
    d = math.radians
    return _Style(step_length_cm, speed_cm_s, duty=1.1, lift=0.07, width=0.03, sway=0.012,
                  pelvis_yaw=d(5), pelvis_roll=d(3), thorax_yaw=d(4), lean=d(3),
                  arm_swing=d(16), elbow=d(20), elbow_swing=d(10), toe_out=d(6))  # fmt: skip


def _run_style(step_length_cm: float, speed_cm_s: float, flight_fraction: float) -> _Style:
    d = math.radians
    return _Style(step_length_cm, speed_cm_s, duty=1.0 - flight_fraction, lift=0.15, width=0.015, sway=0.004,
                  pelvis_yaw=d(6), pelvis_roll=d(3), thorax_yaw=d(8), lean=d(8),
                  arm_swing=d(35), elbow=d(80), elbow_swing=d(15), toe_out=d(4))  # fmt: skip


def _blend(walk: _Style, run: _Style, mix: np.ndarray) -> dict[str, np.ndarray]:
    """Each style field at ``mix`` (0 walk, 1 run), as arrays like ``mix``.

    Between the two, the height turns into a run's first (:func:`_run_weight`), the duty
    reaches 1 (a grounded run) at mix 0.6 and shortens into flight phases after that, and
    step length and speed pick up from mix 0.4 only, so that no step of the transition
    sweeps the planted foot further than the walk or the run does.
    """
    fields = {f.name: (1 - mix) * getattr(walk, f.name) + mix * getattr(run, f.name) for f in dataclasses.fields(_Style)}
    fields["duty"] = np.where(
        mix <= 0.6,
        walk.duty + (1.0 - walk.duty) * np.clip(mix / 0.6, 0, 1),
        1.0 + (run.duty - 1.0) * np.clip((mix - 0.6) / 0.4, 0, 1),
    )
    pace = _smoothstep((mix - 0.4) / 0.6)
    for name in ("step_length_cm", "speed_cm_s"):
        fields[name] = (1 - pace) * getattr(walk, name) + pace * getattr(run, name)
    return fields


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def _run_weight(mix: np.ndarray) -> np.ndarray:
    """Weight of the run's height model: 1 from mix 0.3, well before any flight phase."""
    return _smoothstep(mix / 0.3)


# ---------------------------------------------------------------------------------------
# public generators


def walk_clip(
    seconds: float = 4.0,
    fps: float = 60.0,
    speed_cm_s: float = 130.0,
    step_length_cm: float = 65.0,
    height_cm: float = 165.0,
    turn_deg_per_s: float = 0.0,
    seed: int | None = None,
) -> ProceduralClip:
    """A walk with its ground truth; ``turn_deg_per_s`` > 0 curves to the left."""
    style = _walk_style(step_length_cm, speed_cm_s)
    return _generate("procedural-walk", seconds, fps, height_cm, style, style, lambda t: np.zeros_like(t), turn_deg_per_s, seed)


def run_clip(
    seconds: float = 3.0,
    fps: float = 60.0,
    speed_cm_s: float = 350.0,
    step_length_cm: float = 130.0,
    height_cm: float = 165.0,
    flight_fraction: float = 0.3,
    turn_deg_per_s: float = 0.0,
    seed: int | None = None,
) -> ProceduralClip:
    """A run with its ground truth: ``flight_fraction`` of every step has both feet off the ground."""
    if not 0.0 <= flight_fraction < 1.0:
        raise ValueError(f"flight_fraction must be in [0, 1), got {flight_fraction}")
    style = _run_style(step_length_cm, speed_cm_s, flight_fraction)
    return _generate("procedural-run", seconds, fps, height_cm, style, style, lambda t: np.ones_like(t), turn_deg_per_s, seed)


def walk(
    seconds: float = 4.0,
    fps: float = 60.0,
    speed_cm_s: float = 130.0,
    step_length_cm: float = 65.0,
    height_cm: float = 165.0,
    turn_deg_per_s: float = 0.0,
    seed: int | None = None,
) -> Motion:
    """The motion of :func:`walk_clip`."""
    return walk_clip(seconds, fps, speed_cm_s, step_length_cm, height_cm, turn_deg_per_s, seed).motion


def run(
    seconds: float = 3.0,
    fps: float = 60.0,
    speed_cm_s: float = 350.0,
    step_length_cm: float = 130.0,
    height_cm: float = 165.0,
    flight_fraction: float = 0.3,
    turn_deg_per_s: float = 0.0,
    seed: int | None = None,
) -> Motion:
    """The motion of :func:`run_clip`."""
    return run_clip(seconds, fps, speed_cm_s, step_length_cm, height_cm, flight_fraction, turn_deg_per_s, seed).motion


def demo_clip(fps: float = 60.0) -> ProceduralClip:
    """4 s of walking, a 2.5 s transition that speeds up into a run, then 3 s of running.

    In the transition the height first turns into a run's (a grounded run) and only then do
    the contacts shorten into flight phases, so every flight phase is ballistic here too.
    """
    start, length = 4.0, 2.5

    def mix(t: np.ndarray) -> np.ndarray:
        return _smoothstep((t - start) / length)

    walk_style = _walk_style(65.0, 130.0)
    run_style = _run_style(130.0, 350.0, 0.3)
    return _generate("procedural-walk-run", start + length + 3.0, fps, 165.0, walk_style, run_style, mix, 0.0, None)


KINDS = ("walk", "run", "walk-run", "walk-back")
DEFAULT_KINDS = ("walk", "walk", "walk", "run", "run", "walk-run")


def variety(
    count: int,
    seed: int = 0,
    seconds: float = 8.0,
    fps: float = 60.0,
    kinds: tuple[str, ...] = DEFAULT_KINDS,
    foot_roll: bool = False,
) -> list[ProceduralClip]:
    """``count`` walks, runs and walks turning into runs of varied speed, cadence, body
    height and curvature: locomotion with a known root that is the project's own, for
    training a model on data whose terms allow any use (the captured sets hold little of it).

    Ranges (ours): walks 70-190 cm/s at 1.5-2.2 steps/s, runs 250-520 cm/s at 2.5-3.3
    steps/s with 10-40 % flight (quicker where the hips would sink below 80 % of their
    standing height), backward walks 40-110 cm/s at 1.5-2.2 steps/s, bodies 150-195 cm,
    paths curving up to 45 degrees/s either way. Each clip's kind is drawn from ``kinds``
    (names of :data:`KINDS`; repeats weight them): by default walks, runs and, one clip in
    six, a walk that turns into a run part-way, like :func:`demo_clip`.

    ``foot_roll``: planted feet roll as captured ones do, down about the heel after touchdown
    (walks 5-15 degrees, runs 0-10) and up about the toes before toe-off (walks 25-45 degrees
    from 45-65 % of the contact, runs 30-55 from 35-55 %), so that the ankle moves on under
    the hips in late stance; without it they stay flat, their ankles fixed.
    """
    unknown = sorted(set(kinds) - set(KINDS))
    if unknown or not kinds:
        raise ValueError(f"kinds must be some of {', '.join(KINDS)}, got {', '.join(unknown) or 'none'}")
    rng = np.random.default_rng(seed)
    clips = []
    for index in range(count):
        height = rng.uniform(150.0, 195.0)
        scale = height / 165.0
        walk_speed, walk_cadence = rng.uniform(70.0, 190.0) * scale, rng.uniform(1.5, 2.2)
        run_speed, run_cadence, flight = rng.uniform(250.0, 520.0) * scale, rng.uniform(2.5, 3.3), rng.uniform(0.1, 0.4)
        kind = str(rng.choice(list(kinds)))
        turn = float(rng.choice([0.0, rng.uniform(-45.0, 45.0)]))
        start, length = rng.uniform(1.0, seconds - 4.0), rng.uniform(1.5, 3.0)
        facing = 0.0
        if kind == "walk-back":
            walk_speed, facing = rng.uniform(40.0, 110.0) * scale, math.pi
        d = math.radians
        walk_roll = dict(heel_strike=d(rng.uniform(5, 15)), heel_rise=d(rng.uniform(25, 45)), heel_off=rng.uniform(0.45, 0.65)) if foot_roll else {}
        run_roll = dict(heel_strike=d(rng.uniform(0, 10)), heel_rise=d(rng.uniform(30, 55)), heel_off=rng.uniform(0.35, 0.55)) if foot_roll else {}
        for _ in range(20):  # steps the legs cannot reach are made quicker and shorter
            walk_style = dataclasses.replace(_walk_style(walk_speed / walk_cadence, walk_speed), **walk_roll)
            run_style = dataclasses.replace(_run_style(run_speed / run_cadence, run_speed, flight), **run_roll)
            try:
                if kind == "walk-run":
                    clip = _generate(f"procedural-walk-run-{index:04d}", seconds, fps, height, walk_style, run_style,
                                     lambda t: _smoothstep((t - start) / length), 0.0, index)
                else:
                    style = run_style if kind == "run" else walk_style
                    gait = 1.0 if kind == "run" else 0.0
                    clip = _generate(f"procedural-{kind}-{index:04d}", seconds, fps, height, style, style,
                                     lambda t: np.full_like(t, gait), turn, index, facing)
                if clip.root_positions[:, 1].min() > 0.8 * _OFFSETS["Hips"][1] * height:  # no deep crouch
                    break
            except ValueError:
                pass
            walk_cadence, run_cadence = walk_cadence * 1.05, run_cadence * 1.05
        else:
            raise RuntimeError(f"no reachable gait for procedural clip {index}")
        clips.append(clip)
    return clips


def write_set(folder, count: int, seed: int = 0, seconds: float = 8.0, fps: float = 60.0, kinds: tuple[str, ...] = DEFAULT_KINDS,
              foot_roll: bool = False):
    """:func:`variety` as a data folder rootmotion trains on: ``clips/NAME.bvh.gz``, a
    ``labels.csv`` (content: the clip's kind) and ``splits/`` with every clip in train."""
    import pathlib

    from .formats import atomic_write_text

    folder = pathlib.Path(folder)
    (folder / "clips").mkdir(parents=True, exist_ok=True)
    (folder / "splits").mkdir(exist_ok=True)
    names = []
    for clip in variety(count, seed, seconds, fps, kinds, foot_roll):
        clip.motion.save(folder / "clips" / f"{clip.motion.name}.bvh.gz")
        names.append(f"clips/{clip.motion.name}.bvh.gz")
    contents = [name.split("/")[1].removeprefix("procedural-").rsplit("-", 1)[0] for name in names]
    atomic_write_text(folder / "labels.csv", "file,content\n" + "".join(f"{n},{c}\n" for n, c in zip(names, contents)))
    atomic_write_text(folder / "splits" / "train.txt", "".join(f"{n}\n" for n in names))
    for split in ("val", "test"):
        atomic_write_text(folder / "splits" / f"{split}.txt", "")
    return folder


# ---------------------------------------------------------------------------------------
# the generator


def _generate(
    name: str,
    seconds: float,
    fps: float,
    height: float,
    walk_style: _Style,
    run_style: _Style,
    mix: Callable[[np.ndarray], np.ndarray],
    turn_deg_per_s: float,
    seed: int | None,
    facing: float = 0.0,
) -> ProceduralClip:
    """Plan footprints, place feet and hips, then solve the joints (see the module docstring).

    ``mix(t)`` (0 walk, 1 run) picks the gait over time; a turning clip keeps one gait.
    ``facing`` (radians) turns the body from the direction of travel: pi walks backwards.
    """
    for label, value in (("seconds", seconds), ("fps", fps), ("height_cm", height)):
        if not (value > 0 and math.isfinite(value)):
            raise ValueError(f"{label} must be positive, got {value}")
    for style in (walk_style, run_style):
        if not (style.speed_cm_s > 0 and style.step_length_cm > 0):
            raise ValueError("speed_cm_s and step_length_cm must be positive")
    if not math.isfinite(turn_deg_per_s):
        raise ValueError(f"turn_deg_per_s must be finite, got {turn_deg_per_s}")
    offsets = skeleton(height)
    frames = int(round(seconds * fps)) + 1
    t = np.arange(frames) / fps
    curvature = math.radians(turn_deg_per_s) / walk_style.speed_cm_s  # radians per cm of path
    rng = np.random.default_rng(seed) if seed is not None else None
    plan = _plan(t[-1], walk_style, run_style, mix, curvature, height, rng, facing)

    # the hips follow the path, sway towards the stance foot and face along the path (turned by facing)
    g = mix(t)
    style = _blend(walk_style, run_style, g)
    phase = _smooth(t, plan["mid"], np.pi * np.arange(len(plan["mid"])))  # k * pi at footprint k's mid-stance
    progress = _smooth(t, plan["mid"], plan["progress"])
    heading = curvature * progress + facing
    hips_xz = _path(progress, curvature) + (style["sway"] * height * np.cos(phase))[:, None] * _left(heading)
    hips_rotation = quat.multiply(
        quat.about_axis("Y", heading + style["pelvis_yaw"] * np.sin(phase)),
        quat.about_axis("Z", style["pelvis_roll"] * np.cos(phase)),
    )

    feet = [_foot_track(t, plan, side, offsets) for side in range(2)]
    contacts = np.stack([foot["contact"] for foot in feet], axis=1)

    # height: the gait's shape, raised as far as the legs allow
    leg = -(offsets[_J["LowerLeg_L"], 1] + offsets[_J["Foot_L"], 1])
    reach = _REACH * leg
    limit = np.minimum(*(_height_limit(foot, hips_xz, hips_rotation, offsets[_J[f"UpperLeg_{side}"]], reach) for side, foot in zip(_SIDES, feet)))
    half_sweep = np.minimum(style["duty"] * style["step_length_cm"] / 2, leg)
    bob = 0.5 * (leg - np.sqrt(leg**2 - half_sweep**2))  # compass gait: the leg pivots over the ankle
    weight = _run_weight(g)
    shape = (1 - weight) * bob * np.cos(2 * phase) + weight * _run_height(t, plan["mid"], plan["contact"])
    window = int(math.ceil(plan["step_time"].max() * fps))
    floor = _straight_in_flight(_floor_curve(limit - shape, window), ~contacts.any(axis=1))
    hips_y = floor + shape
    hips = np.stack([hips_xz[:, 0], hips_y, hips_xz[:, 1]], axis=1)

    rotations = quat.identity((frames, len(SKELETON_NAMES)))
    rotations[:, _J["Hips"]] = hips_rotation
    _trunk(rotations, hips_rotation, heading, phase, style)
    _arms(rotations, phase, style)
    for side, foot in zip(_SIDES, feet):
        _leg(rotations, side, hips, hips_rotation, foot, offsets)
    motion = Motion(
        fps=float(fps),
        joint_names=list(SKELETON_NAMES),
        parents=np.array(SKELETON_PARENTS),
        offsets=offsets,
        rotations=quat.make_continuous(rotations),
        root_positions=hips,
        root=_J["Hips"],
        name=name,
    )
    return ProceduralClip(motion=motion, contacts=contacts, root_positions=hips.copy())


def _plan(
    end: float,
    walk_style: _Style,
    run_style: _Style,
    mix: Callable[[np.ndarray], np.ndarray],
    curvature: float,
    height: float,
    rng: np.random.Generator | None,
    facing: float = 0.0,
) -> dict[str, np.ndarray]:
    """Footprints from four steps before the clip to four after it.

    Per footprint k: ``mid`` (mid-stance time), ``progress`` along the path, ``contact``
    (planted duration, centred on mid), ``step_time``, ``position`` (ankle, (K, 3)),
    ``yaw`` and ``lift`` (cm).
    """
    first = _blend(walk_style, run_style, mix(np.zeros(1)))
    last = _blend(walk_style, run_style, mix(np.full(1, end)))
    longest = max(float(s["step_length_cm"][0] / s["speed_cm_s"][0]) for s in (first, last))
    mids, progress, steps = [-4 * longest], [-4 * longest * float(first["speed_cm_s"][0])], []
    while mids[-1] <= end + 4 * longest:
        style = _blend(walk_style, run_style, mix(np.full(1, mids[-1])))
        length, duration = float(style["step_length_cm"][0]), float(style["step_length_cm"][0] / style["speed_cm_s"][0])
        if rng is not None:  # a little natural variation in step length and cadence
            length *= 1 + 0.03 * rng.standard_normal()
            duration *= 1 + 0.02 * rng.standard_normal()
        steps.append(duration)
        mids.append(mids[-1] + duration)
        progress.append(progress[-1] + length)
    mid, s = np.array(mids), np.array(progress)
    step_time = np.append(steps, steps[-1])
    style = _blend(walk_style, run_style, mix(mid))
    side = np.where(np.arange(len(mid)) % 2 == 0, 1.0, -1.0)  # +1 left, -1 right
    width, toe_out = style["width"] * height, style["toe_out"]
    if rng is not None:
        width = width + 0.006 * height * rng.standard_normal(len(mid))
        toe_out = toe_out + math.radians(2) * rng.standard_normal(len(mid))
    heading = curvature * s + facing  # the body's, not the path's
    position = _path(s, curvature) + (side * width)[:, None] * _left(heading)
    ankle_height = -(_OFFSETS["Toes"][1]) * height
    return {
        "mid": mid,
        "progress": s,
        "contact": style["duty"] * step_time,
        "step_time": step_time,
        "position": np.stack([position[:, 0], np.full(len(mid), ankle_height), position[:, 1]], axis=1),
        "yaw": heading + side * toe_out,
        "lift": style["lift"] * height,
        "heel_strike": style["heel_strike"],
        "heel_rise": style["heel_rise"],
        "heel_off": style["heel_off"],
    }


# ---------------------------------------------------------------------------------------
# pieces


def _smooth(t: np.ndarray, knots: np.ndarray, values: np.ndarray) -> np.ndarray:
    """C1 cubic through (knots, values) with derivative-matched slopes; exact on straight lines."""
    slopes = np.gradient(values, knots, axis=0)
    i = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    h = knots[i + 1] - knots[i]
    u = (t - knots[i]) / h
    u2, u3 = u * u, u * u * u
    return (
        (2 * u3 - 3 * u2 + 1) * values[i]
        + (u3 - 2 * u2 + u) * h * slopes[i]
        + (3 * u2 - 2 * u3) * values[i + 1]
        + (u3 - u2) * h * slopes[i + 1]
    )


def _path(progress: np.ndarray, curvature: float) -> np.ndarray:
    """(…, 2) ground position (x, z) after ``progress`` cm along a circle of ``curvature`` from the origin, facing +Z."""
    turned = curvature * progress
    x = progress * np.sin(turned / 2) * np.sinc(turned / (2 * np.pi))  # (1 - cos)/curvature
    z = progress * np.sinc(turned / np.pi)  # sin/curvature
    return np.stack([x, z], axis=-1)


def _left(heading: np.ndarray) -> np.ndarray:
    """(…, 2) unit (x, z) to the left of ``heading`` (0 faces +Z, left is +X)."""
    return np.stack([np.cos(heading), -np.sin(heading)], axis=-1)


def _foot_track(t: np.ndarray, plan: dict[str, np.ndarray], side: int, offsets: np.ndarray) -> dict[str, np.ndarray]:
    """One foot's ``ankle`` (T, 3), ``rotation`` (T, 4) and ``contact`` (T,): planted on a
    footprint (flat, or rolling about its heel after touchdown and about its toes before
    toe-off), or swinging to the next on a smooth lift (toes and heel kept above the floor).
    ``contact`` is where the foot is planted flat, its ankle fixed."""
    ours = np.arange(side, len(plan["mid"]), 2)
    down = plan["mid"][ours] - plan["contact"][ours] / 2
    up = plan["mid"][ours] + plan["contact"][ours] / 2
    j = np.clip(np.searchsorted(down, t, side="right") - 1, 0, len(ours) - 2)
    planted = t <= up[j]
    u = np.where(planted, 0.0, (t - up[j]) / (down[j + 1] - up[j]))
    u = np.clip(u, 0.0, 1.0)
    forward = u * u * (3 - 2 * u)
    bump = 4 * u * (1 - u)  # the foot leaves and lands with vertical speed, as after a toe-off push
    a, b = ours[j], ours[j + 1]
    ankle = plan["position"][a] + forward[:, None] * (plan["position"][b] - plan["position"][a])
    lift = plan["lift"][a] * bump
    ankle[:, 1] += lift
    toe = float(np.linalg.norm(offsets[_J["Toes_L"]]))
    # the toes drop at most toe * pitch below the ankle's lift: pitch <= 0.8 lift / toe keeps them up
    pitch = np.minimum(math.radians(25), 0.8 * plan["lift"][a] / toe) * bump * np.cos(np.pi * u)
    yaw = plan["yaw"][a] + forward * (plan["yaw"][b] - plan["yaw"][a])

    # the roll: in contact, down about the heel after touchdown and up about the toes before
    # toe-off; in swing, from the toe-off pitch and ankle to the next touchdown's, as the foot moves
    strike, rise, heel_off = plan["heel_strike"], plan["heel_rise"], plan["heel_off"]
    c = np.clip((t - down[j]) / (up[j] - down[j]), 0.0, 1.0)
    early = 1 - _smoothstep(c / 0.2)  # flat a fifth of the way into the contact
    late = np.clip((c - heel_off[a]) / np.maximum(1 - heel_off[a], 1e-6), 0.0, 1.0) ** 2
    roll_planted = rise[a] * late - strike[a] * early
    roll = np.where(planted, roll_planted, (1 - forward) * rise[a] - forward * strike[b])
    offset = np.where(
        planted[:, None],
        _roll_offset(roll_planted, yaw, offsets),
        (1 - forward)[:, None] * _roll_offset(rise[a], yaw, offsets) + forward[:, None] * _roll_offset(-strike[b], yaw, offsets),
    )
    ankle = ankle + offset
    rotation = quat.multiply(quat.about_axis("Y", yaw), quat.about_axis("X", pitch + roll))
    lowest = np.minimum(*(quat.rotate(rotation, point)[:, 1] for point in _foot_points(offsets)))
    floor = plan["position"][a, 1] + _foot_points(offsets)[0][1]
    ankle[:, 1] = np.where(planted, ankle[:, 1], np.maximum(ankle[:, 1], floor - lowest))
    contact = planted & (roll_planted == 0)
    return {"ankle": ankle, "rotation": rotation, "contact": contact, "yaw": yaw}


def _foot_points(offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The toes and the heel (on the floor under the ankle, a little behind it), from the left ankle, at rest."""
    toes = offsets[_J["Toes_L"]]
    return toes, np.array([0.0, toes[1], -0.3 * toes[2]])


def _roll_offset(pitch: np.ndarray, yaw: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(T, 3) how far the ankle moves from its flat footprint when the foot pitches by
    ``pitch`` (heel up when positive) about the toes, or (toes up) about the heel."""
    toes, heel = _foot_points(offsets)
    pitch = np.broadcast_to(pitch, yaw.shape)
    pivot = np.where((pitch > 0)[:, None], toes, heel)
    turned = quat.about_axis("Y", yaw)
    return quat.rotate(turned, pivot) - quat.rotate(quat.multiply(turned, quat.about_axis("X", pitch)), pivot)


def _height_limit(foot: dict, hips_xz: np.ndarray, hips_rotation: np.ndarray, hip_offset: np.ndarray, reach: float) -> np.ndarray:
    """(T,) the highest the hips can be with this foot's ankle within ``reach`` of its hip joint."""
    hip_offset = quat.rotate(hips_rotation, hip_offset)
    across = np.linalg.norm(foot["ankle"][:, [0, 2]] - hips_xz - hip_offset[:, [0, 2]], axis=-1)
    if np.any(across >= reach):
        raise ValueError("steps too long for the legs: lower step_length_cm or flight_fraction")
    return foot["ankle"][:, 1] + np.sqrt(reach**2 - across**2) - hip_offset[:, 1]


def _run_height(t: np.ndarray, mid: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """Relative hips height of a spring-mass run: lowest at each mid-stance, a C2 quartic to
    take-off, the exact ballistic parabola in flight, and the mirror quartic to the next
    mid-stance. Where contacts overlap (no flight) the quartics meet with zero velocity."""
    g = GRAVITY_CM_S2
    step = np.diff(mid)
    ta, tb = contact[:-1] / 2, contact[1:] / 2
    scale = np.minimum(1.0, step / (ta + tb))
    ta, tb = ta * scale, tb * scale
    v0 = g * (step - ta - tb) / 2  # take-off (and landing) vertical speed
    rise_a, rise_b = ta * (5 * v0 + g * ta) / 8, tb * (5 * v0 + g * tb) / 8
    level = np.concatenate([[0.0], np.cumsum(rise_a - rise_b)])  # mid-stance heights

    def quartic(x: np.ndarray, half: np.ndarray, v: np.ndarray) -> np.ndarray:
        # even in x, matching height rise, speed v and acceleration -g at x = half
        return (3 * v + g * half) / (4 * half) * x**2 - (g * half + v) / (8 * half**3) * x**4

    i = np.clip(np.searchsorted(mid, t, side="right") - 1, 0, len(step) - 1)
    after, before = t - mid[i], mid[i + 1] - t
    airborne = after - ta[i]
    return np.where(
        after < ta[i],
        level[i] + quartic(after, ta[i], v0[i]),
        np.where(
            before < tb[i],
            level[i + 1] + quartic(before, tb[i], v0[i]),
            level[i] + rise_a[i] + v0[i] * airborne - g / 2 * airborne**2,
        ),
    )


def _floor_curve(limit: np.ndarray, window: int) -> np.ndarray:
    """A smooth curve at or below ``limit`` everywhere; constant where ``limit`` repeats
    with a period of at most 2 * window + 1 frames.

    A moving minimum over 2 * window + 1 frames, then two moving means whose combined reach
    is ``window``: every mean only averages minima of windows that contain the frame itself.
    """
    low = np.lib.stride_tricks.sliding_window_view(np.pad(limit, window, mode="edge"), 2 * window + 1).min(axis=-1)
    half = window // 2
    kernel = np.full(2 * half + 1, 1.0 / (2 * half + 1))
    for _ in range(2):
        low = np.convolve(np.pad(low, half, mode="edge"), kernel, mode="valid")
    return low


def _straight_in_flight(floor: np.ndarray, airborne: np.ndarray) -> np.ndarray:
    """``floor`` made affine over each flight phase (from the last frame on the ground to the
    first), so that the height keeps exactly the ballistic curve's acceleration there, and
    kept at or below itself: a line that rises above the curve is lowered, tapering back to
    the curve over half of each neighbouring stance."""
    index = np.arange(len(floor))
    changes = np.flatnonzero(np.diff(airborne.astype(np.int8)))
    starts = changes[airborne[changes + 1]]
    ends = changes[~airborne[changes + 1]] + 1
    if airborne[0]:
        starts = np.concatenate([[0], starts])
    if airborne[-1]:
        ends = np.concatenate([ends, [len(floor) - 1]])
    straight = floor.copy()
    knots, drops = [0.0], [0.0]
    for start, end in zip(starts, ends):
        line = floor[start] + (floor[end] - floor[start]) * (index[start : end + 1] - start) / max(end - start, 1)
        drop = max(0.0, float((line - floor[start : end + 1]).max()))
        straight[start : end + 1] = line
        knots += [(knots[-1] + start) / 2, start, end]
        drops += [0.0, drop, drop]
    knots += [(knots[-1] + len(floor) - 1) / 2, len(floor) - 1]
    drops += [0.0, 0.0]
    return straight - np.interp(index, knots, drops)


def _trunk(rotations: np.ndarray, hips: np.ndarray, heading: np.ndarray, phase: np.ndarray, style: dict) -> None:
    """Spine and chest turn the thorax against the pelvis and lean it forward; neck and head
    bring the head back level, facing along the path."""
    chest = quat.multiply(quat.about_axis("Y", heading - style["thorax_yaw"] * np.sin(phase)), quat.about_axis("X", style["lean"]))
    head = quat.about_axis("Y", heading)
    half = np.full(len(heading), 0.5)
    spine, neck = quat.slerp(hips, chest, half), quat.slerp(chest, head, half)
    chain = [("Hips", hips), ("Spine", spine), ("Chest", chest), ("Neck", neck), ("Head", head)]
    for (_, parent), (joint, child) in zip(chain, chain[1:]):
        rotations[:, _J[joint]] = quat.multiply(quat.conjugate(parent), child)


def _arms(rotations: np.ndarray, phase: np.ndarray, style: dict) -> None:
    """Arms hang a little out from the body, swing against the legs (the left arm forward
    while the right foot is), plumb on average, elbows bent and bending more going forward."""
    for side, sign in (("L", 1.0), ("R", -1.0)):
        forward = sign * style["arm_swing"] * np.sin(phase)  # left arm back at left touchdown
        hang = quat.about_axis("Z", np.full(len(phase), -sign * math.radians(85)))
        rotations[:, _J[f"UpperArm_{side}"]] = quat.multiply(quat.about_axis("X", style["lean"] - forward), hang)
        elbow = style["elbow"] + style["elbow_swing"] * forward / style["arm_swing"]
        rotations[:, _J[f"LowerArm_{side}"]] = quat.about_axis("Y", -sign * elbow)


def _leg(
    rotations: np.ndarray, side: str, hips: np.ndarray, hips_rotation: np.ndarray, foot: dict, offsets: np.ndarray
) -> None:
    """Hip, knee and ankle rotations that put the ankle on its target and the foot in its orientation."""
    hip = hips + quat.rotate(hips_rotation, offsets[_J[f"UpperLeg_{side}"]])
    facing = quat.rotate(hips_rotation, np.array([0.0, 0.0, 1.0]))
    forward = facing + np.stack([np.sin(foot["yaw"]), np.zeros_like(foot["yaw"]), np.cos(foot["yaw"])], axis=-1)
    thigh, flex = _two_bone(
        hip,
        foot["ankle"],
        forward,
        float(np.linalg.norm(offsets[_J[f"LowerLeg_{side}"]])),
        float(np.linalg.norm(offsets[_J[f"Foot_{side}"]])),
    )
    knee = quat.about_axis("X", flex)
    rotations[:, _J[f"UpperLeg_{side}"]] = quat.multiply(quat.conjugate(hips_rotation), thigh)
    rotations[:, _J[f"LowerLeg_{side}"]] = knee
    rotations[:, _J[f"Foot_{side}"]] = quat.multiply(quat.conjugate(quat.multiply(thigh, knee)), foot["rotation"])


def _two_bone(
    hip: np.ndarray, ankle: np.ndarray, forward: np.ndarray, thigh: float, shank: float
) -> tuple[np.ndarray, np.ndarray]:
    """Analytic two-bone IK for bones along -Y at rest with the knee hinged about X.

    Returns the thigh's global rotation and the knee flexion (radians): the knee lies in the
    plane of hip, ankle and ``forward``, on the ``forward`` side.
    """
    delta = ankle - hip
    distance = np.linalg.norm(delta, axis=-1)
    along = delta / distance[:, None]
    hip_angle = np.arccos(np.clip((thigh**2 + distance**2 - shank**2) / (2 * thigh * distance), -1, 1))
    flex = np.pi - np.arccos(np.clip((thigh**2 + shank**2 - distance**2) / (2 * thigh * shank), -1, 1))
    # a frame whose -Y runs from hip to ankle and whose +Z faces forward: the shortest arc
    # from -Y, then a twist about the hip-ankle line
    down = np.array([0.0, -1.0, 0.0])
    axis = np.cross(down, along)
    sine = np.linalg.norm(axis, axis=-1)
    angle = np.arctan2(sine, along @ down)
    arc = quat.from_axis_angle(axis * np.where(sine > 1e-12, angle / np.maximum(sine, 1e-12), 1.0)[:, None])
    front = quat.rotate(arc, np.array([0.0, 0.0, 1.0]))
    target = forward - np.sum(forward * along, axis=-1, keepdims=True) * along
    target /= np.linalg.norm(target, axis=-1, keepdims=True)
    twist = np.arctan2(np.sum(np.cross(front, target) * along, axis=-1), np.sum(front * target, axis=-1))
    frame = quat.multiply(quat.from_axis_angle(along * twist[:, None]), arc)
    return quat.multiply(frame, quat.about_axis("X", -hip_angle)), flex
