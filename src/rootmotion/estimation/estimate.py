"""Estimate the root trajectory of a whole clip and put it under the clip.

The clip is resampled to the model's frame rate, its features computed, covered by
overlapping windows whose estimates are stitched (:mod:`.stitch`), and the trajectory is
resampled back onto the clip's own frames. Only the root's translation changes.
"""

from __future__ import annotations

import functools
import os
import weakref
from typing import Any, Callable, NamedTuple

import numpy as np
import torch

from ..errors import InputError
from ..features import HORIZONTAL, FeatureLayout, motion_features
from ..features.contacts import feet_end_at_ankles
from ..features.layout import root_children
from ..features.rigs import match_to_rig, matched_features, reads_positions_only
from ..kinematics import quaternions as quat
from ..kinematics import resample, resample_path
from ..models.estimator import RootEstimator, check_rest_pose, check_skeleton, load_estimator
from ..motion import Motion
from ..units import cm_per_unit, scaled
from .contacts import (plant_feet, plant_on_contacts, stance_confidence, stance_points, stand_on_floor, standing_still,
                       step_features)
from .fallback import misses_contacts
from .options import PRECISIONS, EstimateOptions, JointMap, options_from
from .rootbone import to_root_motion
from .stitch import body_jitter, default_hop, jitter_stride, smooth_like_body, smooth_trajectory, stitch_windows
from .travel import calibrated_travel

DEFAULT_MODEL = "default"


def resolve_estimator(model: Any = None, device: str = "cpu"):
    """An estimator from what a user passes: None (the default), a shipped model's name
    (``default``, ``open``: :data:`rootmotion.pretrained.SHIPPED`), a checkpoint or run
    folder path, or an estimator object."""
    from ..pretrained import SHIPPED, model_path

    if model is None or (isinstance(model, str) and model in SHIPPED):
        model = model_path(model or DEFAULT_MODEL)
    if isinstance(model, (str, os.PathLike)):
        return load_estimator(model, device)
    return model


def feature_function(motion: Motion, estimator, joint_map: JointMap = None) -> tuple[Callable[[Motion], np.ndarray], int]:
    """What turns frames of ``motion`` (at the estimator's frame rate) into the paper's
    features on the estimator's skeleton, and the joint of ``motion`` whose trajectory the
    estimator then gives: the root on the model's own rig; on another, the joint the model's
    root (its hips) is matched to, which need not be the clip's root (Unreal's ``root``
    stands on the floor under the ``pelvis``).

    A clip on another rig is matched joint by joint (:mod:`rootmotion.features.skeletons`)
    when the estimator sees positions only; otherwise its skeleton must be the model's.
    ``joint_map`` (a mapping or a file, see :func:`~rootmotion.features.skeletons.load_joint_map`)
    names clip joints for body parts where the automatic match gets them wrong or finds none.
    """
    subtree, joints, _ = motion.skeleton_below_root()
    positions_only = reads_positions_only(estimator)
    if joints == estimator.joint_names and not (joint_map and positions_only):
        representation = estimator.representation
        if representation is not None and representation.uses_rotations:
            check_rest_pose(estimator.offsets, motion.rest_offsets()[subtree], joints, motion.name or "clip")
        return (lambda frames: motion_features(frames)[0]), motion.root
    if not positions_only:
        check_skeleton(estimator.joint_names, joints, motion.name or "clip")
    match, hips = match_to_rig(motion, estimator, joint_map)
    return (lambda frames: matched_features(frames, match, len(estimator.joint_names))), (hips if positions_only else motion.root)


def estimated_joint(motion: Motion, estimator, joint_map: JointMap = None) -> int:
    """The joint of ``motion`` whose trajectory the estimator gives (see :func:`feature_function`)."""
    return feature_function(motion, estimator, joint_map)[1]


def clip_features(motion: Motion, estimator, joint_map: JointMap = None) -> np.ndarray:
    """The whole clip's features at the estimator's frame rate (see :func:`feature_function`)."""
    return feature_function(motion, estimator, joint_map)[0](resample(motion, estimator.fps))


class ClipFeatures:
    """A clip's features, computed for the frames asked for (``features[a:b]``) and no
    others, so that estimating a long clip never holds all of them at once; ``joint`` is the
    clip joint they estimate (:func:`feature_function`)."""

    def __init__(self, motion: Motion, estimator, joint_map: JointMap = None):
        self.motion = resample(motion, estimator.fps)
        self.compute, self.joint = feature_function(motion, estimator, joint_map)

    def __len__(self) -> int:
        return self.motion.num_frames

    def __getitem__(self, frames: slice) -> np.ndarray:
        start, stop, _ = frames.indices(len(self))
        return self.compute(self.motion.frames(start, stop))


@functools.cache
def native_bfloat16() -> bool:
    """Whether this CPU multiplies bfloat16 in hardware (AMX or AVX-512 BF16): there the
    network runs faster in it; elsewhere bfloat16 is emulated and slower."""
    checks = ("_is_amx_tile_supported", "_is_avx512_bf16_supported")
    return any(getattr(torch.cpu, check, lambda: False)() for check in checks)


_BFLOAT16_COPIES: "weakref.WeakKeyDictionary[RootEstimator, RootEstimator]" = weakref.WeakKeyDictionary()


def network_for(estimator, precision: str = "auto"):
    """The estimator as :func:`stitched_trajectory` runs it in ``precision``: for bfloat16, a
    copy with its network's weights in bfloat16 (made once per estimator: its weights are
    not expected to change while it estimates). Baselines have no network and run as they are."""
    if precision not in PRECISIONS:
        raise InputError(f"precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    bfloat16 = precision == "bfloat16" or (precision == "auto" and native_bfloat16())
    if not bfloat16 or not isinstance(estimator, RootEstimator):
        return estimator
    if estimator not in _BFLOAT16_COPIES:
        _BFLOAT16_COPIES[estimator] = estimator.with_network_in(torch.bfloat16)
    return _BFLOAT16_COPIES[estimator]


class NetworkPass(NamedTuple):
    """What the windows give of a whole clip at the estimator's rate: the network's stitched
    root path (T, 3) and contact probabilities (T, P; None for a model without), and what
    the fusion and smoothing need of the clip's features (None where nothing asked): the
    foot points relative to the root (T, F, 3), the leg length, the body's jitter (T,); and
    for the plausibility checks, the lowest joint's height (T,) and the :func:`checked_joints`
    (T, K, 3), relative to the root."""

    roots: np.ndarray
    contacts: np.ndarray | None
    feet: np.ndarray | None
    leg: float | None
    body_jitter: np.ndarray | None
    lowest: np.ndarray | None = None
    checked: np.ndarray | None = None
    unfamiliar: bool = False  # whether ``contacts`` are those read from the feet alone


def checked_joints(estimator) -> dict[str, list[int]] | None:
    """The estimator's joints the plausibility checks read (:mod:`.plausibility`), as
    positions among its non-root joints: ``feet`` (every foot joint), ``thighs``, ``ankles``,
    ``toes`` (left, right; empty where its skeleton names none); None for an estimator
    without a skeleton (the baselines)."""
    from ..features.skeletons import read_body

    names, parents = estimator.joint_names, estimator.parents
    if not names or parents is None:
        return None
    try:
        parts = read_body(list(names), [int(p) for p in parents]).parts
    except ValueError:
        return None
    feet = list(FeatureLayout.of(names).feet)
    sides = {key: [parts[f"{side}_{part}"] - 1 for side in ("left", "right") if f"{side}_{part}" in parts]
             for key, part in (("thighs", "thigh"), ("ankles", "foot"), ("toes", "toe"))}
    return {"feet": feet, **{key: (found if len(found) == 2 and min(found) >= 0 else []) for key, found in sides.items()}}


def network_pass(features, estimator, options: EstimateOptions, with_leg: bool = False, stride: int = 1,
                 checked: dict[str, list[int]] | None = None) -> NetworkPass:
    """The windows of ``features`` through the estimator's network, stitched
    (:func:`.stitch.stitch_windows`), with the parts of the features that ``options`` will
    need (``with_leg``: the leg length in any case; the body's jitter at ``stride``,
    :func:`.stitch.jitter_stride`; the joints the plausibility checks read, ``checked``,
    :func:`checked_joints`). With ``options.unfamiliar`` (and planting on), the pass's contacts
    are the estimator's read from the feet alone
    (:class:`~rootmotion.models.footcontacts.FootContacts`), in place of the network's; where it
    is None, for a clip whose feet show contacts the network misses
    (:func:`.fallback.misses_contacts`), if the estimator fuses unfamiliar content."""
    length = estimator.window
    hop = options.hop or default_hop(length)
    if length > 1 and not 0 < hop < length:
        raise InputError(f"the hop between windows must be between 1 and {length - 1} frames, got {hop}")
    network = network_for(estimator, options.precision)
    contacts = bool(estimator.contact_points)  # the network predicts them: stitched with the root

    @torch.inference_mode()
    def predict(windows: np.ndarray, masks: np.ndarray) -> np.ndarray:
        inputs = torch.from_numpy(windows.astype(np.float32)), torch.from_numpy(masks)
        if not contacts:
            return network(*inputs).double().numpy()
        roots, logits = network(*inputs, with_contacts=True)
        return torch.cat([roots, torch.sigmoid(logits)], dim=-1).double().numpy()  # contact probabilities after the root

    plant, smoothing, _ = _resolved(estimator, options)
    asked = options.unfamiliar or (options.unfamiliar is None and getattr(estimator, "fuses_unfamiliar", False))
    detector = getattr(estimator, "foot_contacts", None) if asked and contacts and plant else None
    points = estimator.contact_points or None  # the contacts' joints, if any; else the feet
    layout = FeatureLayout.of(estimator.joint_names, estimator.parents if with_leg else None, feet=points)
    if (plant or options.floor is not None) and estimator.parents is None:
        raise InputError("foot planting and --floor need the model's skeleton (its parents); this model keeps none")
    parts = {}  # what the windows see anyway, kept for the whole clip where something below needs it
    if plant or options.floor is not None:
        parts["feet"] = layout.foot_positions
    if checked:  # in float32: a few joints of every frame, kept for the whole clip
        watched = _watched(checked)
        parts["lowest"] = lambda block: np.minimum(layout.relative(block)[..., 1].min(axis=-1), 0.0).astype(np.float32)
        parts["checked"] = lambda block: layout.relative(block)[:, watched].astype(np.float32)
    if smoothing == "auto":
        near = root_children(estimator.parents) or slice(None)  # the joints that show the root's turning; all, without a skeleton
        parts["body_jitter"] = lambda block: body_jitter(layout.relative(block)[:, near], stride)
    if with_leg or detector is not None:
        parts["leg"] = lambda block: layout.leg_length(block[:, None])  # per frame
    features = _Recorded(features, parts)
    stitched = stitch_windows(predict, features, length, hop, options.batch_size)
    recorded = features.recorded
    leg = float(np.median(recorded["leg"])) if "leg" in recorded else None
    probabilities, unfamiliar = stitched[:, 3:] if contacts else None, False
    if detector is not None:
        from_feet = detector.probabilities(recorded["feet"], leg, estimator.fps)
        unfamiliar = bool(options.unfamiliar) or misses_contacts(probabilities, from_feet)
        probabilities = from_feet if unfamiliar else probabilities
    return NetworkPass(stitched[:, :3], probabilities, recorded.get("feet"), leg, recorded.get("body_jitter"),
                       recorded.get("lowest"), recorded.get("checked"), unfamiliar)


UNFAMILIAR_MISSING = ("this model has no fusion for unfamiliar content (--unfamiliar): fit one with "
                      "rootmotion fit-contacts, then rootmotion fit-blend --unfamiliar")


def _resolved(estimator, options: EstimateOptions) -> tuple[bool, float | str, bool]:
    """``plant``, ``smoothing`` and ``contacts`` of the options, where None the estimator's own."""
    smoothing = estimator.smoothing if options.smoothing is None else options.smoothing
    plant = estimator.plants_feet if options.plant is None else options.plant
    contacts = bool(estimator.contact_points)
    from_contacts = contacts and (estimator.plants_from_contacts if options.contacts is None else options.contacts)
    return plant, smoothing, from_contacts


def fusion_inputs(passed: NetworkPass, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """The stance point of each step (:func:`.contacts.stance_points`, (T-1,)) and what the
    learned fusion reads of it (:func:`.contacts.step_features`, (T-1, F)): one place for its
    use and its fitting (:mod:`rootmotion.training.blend`), so that the fit sees what use sees."""
    stance = stance_points(passed.feet)
    return stance, step_features(passed.roots, passed.feet, fps, passed.contacts, passed.leg, stance)


def learned_stance(blend, passed: NetworkPass, fps: float, fallback: bool | tuple[str, ...] = False) -> tuple[np.ndarray, np.ndarray]:
    """The stance point of each step (:func:`fusion_inputs`) and the stance foot's share of
    it as the learned fusion gives it (:class:`~rootmotion.models.blend.StepBlend`; all of it
    where the body stands still, :func:`.contacts.standing_still`; with ``fallback``, more of
    it where the fusion is unsure, :func:`.fallback.unsure_share`: True by its usual
    signals, or a tuple of them), each (T-1,)."""
    stance, steps = fusion_inputs(passed, fps)
    if fallback:
        from .fallback import unsure_share

        share = unsure_share(blend, steps, passed.contacts, None if fallback is True else fallback)
    else:
        with torch.inference_mode():
            share = blend(torch.from_numpy(steps).float()).double().numpy()
    return stance, np.where(standing_still(steps), 1.0, share)


def stitched_trajectory(features, estimator, options: EstimateOptions | None = None, clip_fps: float | None = None,
                        **changes) -> np.ndarray:
    """Root positions (T, 3) in cm at the estimator's frame rate from features (T, C) (an
    array or :class:`ClipFeatures`) of a clip whose own rate is ``clip_fps`` (None: the
    estimator's): windows, network, stitching, foot planting, smoothing.

    Of the :class:`~.options.EstimateOptions` (or keyword ``changes`` to the defaults): ``plant``
    holds the feet that are down (:mod:`.contacts`: for a model with contact outputs, fused
    with the stance foot where they say it is down, by the estimator's learned fusion where
    it has one and ``blend`` allows; else the feet the estimate itself shows
    low and slow) and ``smoothing`` is the Gaussian's sigma in frames, or "auto" for as much
    as the body's own jitter asks on the clip's own frames (:func:`.stitch.smooth_like_body`); they default to the
    estimator's own ``plants_feet``, ``plants_from_contacts`` and ``smoothing`` (a trained
    model's; the baselines have none). ``floor`` (cm), if given, is the height
    at which the rig's lowest foot joint stands (:func:`.contacts.stand_on_floor`).
    ``precision`` is the network's arithmetic (:func:`network_for`): "auto" is bfloat16 where
    the CPU has it natively (the default model's MSE on the validation split's whole-clip
    estimates: 5.05 cm² against 4.98 in float32), float32 elsewhere.
    """
    return stitched_and_checked(features, estimator, options_from(options, changes), clip_fps)[0]


class Checked(NamedTuple):
    """What :func:`stitched_and_checked` gives, for the caller to report."""

    roots: np.ndarray  # (T, 3) cm, at the estimator's rate
    implausible: list  # what the body does that a body cannot (.plausibility.implausible), frames at the estimator's rate
    unfamiliar: bool  # read as unfamiliar content (EstimateOptions.unfamiliar): contacts from the feet alone


def stitched_and_checked(features, estimator, options: EstimateOptions, clip_fps: float | None = None) -> Checked:
    """:func:`stitched_trajectory`, what the body it gives does that a body cannot
    (:func:`.plausibility.implausible`; none where ``options.checks`` is off or the
    estimator has no skeleton), and whether the clip was read as unfamiliar content."""
    plant, smoothing, from_contacts = _resolved(estimator, options)
    in_legs = estimator.floor_in_legs if options.ground in ("flat", "stance") else None  # the model's floor
    if options.unfamiliar and not getattr(estimator, "fuses_unfamiliar", False):
        raise InputError(UNFAMILIAR_MISSING)
    blend = estimator.blend if options.blend is not False and plant and from_contacts else None
    # the leg scales the floor, the learned fusion's features or the rule's speeds
    stride = jitter_stride(estimator.fps, clip_fps)
    checked = checked_joints(estimator) if options.checks else None
    travel = estimator.travel_gain if options.travel else None
    passed = network_pass(features, estimator, options,
                          with_leg=plant and (in_legs is not None or blend is not None or travel is not None or not from_contacts),
                          stride=stride, checked=checked)
    if passed.unfamiliar and blend is not None:
        blend = estimator.unfamiliar_blend
    roots, foot_points, held = passed.roots, passed.feet, None
    plant = plant and len(roots) > 1  # a single frame has no step to hold
    if plant and from_contacts:
        stance = (stance_confidence(foot_points, passed.contacts) if blend is None
                  else learned_stance(blend, passed, estimator.fps, options.fallback))
        ankle = estimator.ankle_floor_in_legs
        if in_legs is not None and ankle is not None and feet_end_at_ankles(foot_points, passed.leg):
            in_legs = ankle  # a rig without toes stands on its ankles
        if travel is not None:  # the network's steps calibrated where they meet the stance foot's
            roots = calibrated_travel(roots, estimator.fps, passed.leg, travel["slope"], travel["largest"])
        roots = plant_on_contacts(roots, foot_points, estimator.fps, passed.contacts, None if in_legs is None else in_legs * passed.leg, stance)
        held = stance[1] if options.keep_held else None
        if options.ground == "stance":
            from .ground import held_in_3d

            roots = held_in_3d(passed.roots, roots, foot_points, *stance)
        if options.flight:
            from .flight import ballistic, flights

            roots = ballistic(roots, flights(passed.contacts, estimator.fps, passed.roots[:, 1]), estimator.fps)
    elif plant:
        roots = plant_feet(roots, foot_points, estimator.fps, passed.leg)
    if smoothing == "auto":
        jitter = passed.body_jitter[np.isfinite(passed.body_jitter)]  # none on a clip too short to tell
        roots = smooth_like_body(roots, float(jitter.mean()) if jitter.size else float("nan"), stride=stride, held=held)
    else:
        roots = smooth_trajectory(roots, smoothing)
    if options.floor is not None:
        roots = stand_on_floor(roots, foot_points, estimator.fps, options.floor)
    return Checked(roots, _implausible(roots, passed, checked, estimator.fps, options), passed.unfamiliar)


def _implausible(roots: np.ndarray, passed: NetworkPass, checked: dict[str, list[int]] | None, fps: float,
                 options: EstimateOptions) -> list:
    from .plausibility import implausible

    if not checked or passed.checked is None:
        return []
    watched = _watched(checked)
    at = {key: passed.checked[:, [watched.index(j) for j in checked[key]]].astype(np.float64) for key in ("feet", "thighs", "ankles", "toes")}
    sides = all(len(checked[key]) == 2 for key in ("thighs", "ankles", "toes"))
    ground = None if options.keep_height else (options.floor or 0.0)  # the clip's own heights are not the estimate's
    return implausible(roots, passed.lowest.astype(np.float64), at["feet"], fps, ground,
                       *((at["thighs"], at["ankles"], at["toes"]) if sides else ()))


def _watched(checked: dict[str, list[int]]) -> list[int]:
    return sorted({j for joints in checked.values() for j in joints})


def report_implausible(found: list, model_fps: float, clip_fps: float, clip_frames: int, options: EstimateOptions,
                       where: str | os.PathLike | None) -> None:
    """Each of ``found`` (frames at ``model_fps``) as a warning naming the clip's own frames,
    or with ``options.strict`` the first as an :class:`InputError` (the others counted)."""
    import warnings

    from ..errors import InputWarning
    from .plausibility import describe, on_frames

    lines = [describe(on_frames(f, clip_fps / model_fps, clip_frames)) for f in found]
    if lines and options.strict:
        more = f" (and {len(lines) - 1} more)" if len(lines) > 1 else ""
        raise InputError(f"{lines[0]}{more}; refused (--strict)", where)
    for line in lines:
        warnings.warn(InputWarning(line, where), stacklevel=3)


class _Recorded:
    """Features that keep ``parts[name](block)`` of every block sliced from them (the foot
    points, the body's jitter, the leg length: seen anyway by the windows, so the clip's
    features are computed once); ``recorded[name]`` holds them for the whole clip."""

    def __init__(self, features, parts: dict[str, Callable[[np.ndarray], np.ndarray]]):
        self.features, self.parts = features, parts
        self.recorded: dict[str, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.features)

    def __getitem__(self, frames: slice) -> np.ndarray:
        block = np.asarray(self.features[frames])
        for name, part in self.parts.items():
            values = part(block)
            if name not in self.recorded:
                self.recorded[name] = np.full((len(self), *values.shape[1:]), np.nan, dtype=values.dtype)
            target = self.recorded[name][frames]
            np.copyto(target, values, where=~np.isnan(values))  # NaN: this block cannot tell (a frame another block has)
        return block


def root_trajectory(motion: Motion, estimator, options: EstimateOptions | None = None, **changes) -> np.ndarray:
    """The estimated world positions (T, 3) in cm, on the clip's own frames, of the clip's root,
    or on another rig of the joint the model's root is matched to (:func:`feature_function`)
    (see :func:`stitched_trajectory` for the options, :func:`feature_function` for ``joint_map``)."""
    options = options_from(options, changes)
    roots = stitched_trajectory(ClipFeatures(motion, estimator, options.joint_map), estimator, options, motion.fps)
    return on_clip_frames(roots, estimator.fps, motion.fps, motion.num_frames)


def on_clip_frames(roots: np.ndarray, fps: float, clip_fps: float, clip_frames: int) -> np.ndarray:
    """Positions (T, 3) at ``fps`` resampled onto a clip's own ``clip_frames`` at ``clip_fps``
    (a cubic spline, :func:`~rootmotion.kinematics.resample.resample_path`: a 120 fps clip's
    path carries no vibration of the model's 60 fps steps)."""
    if len(roots) == clip_frames and fps == clip_fps:
        return roots
    return resample_path(roots, fps, clip_fps, clip_frames)


def estimate(motion: Motion, model: Any = None, options: EstimateOptions | None = None, **changes) -> Motion:
    """The clip with an estimated root trajectory; only the root's translation changes.

    ``model`` is None (the shipped default), a checkpoint or run folder, or a loaded
    estimator; ``options`` an :class:`~.options.EstimateOptions`, or keyword ``changes`` to
    its defaults (``keep_start``, ``keep_height``, ``floor``, ``fps``, ``units``, ...). The clip
    is estimated in centimetres (its unit told from its skeleton unless ``units`` says it,
    :mod:`rootmotion.units`) and comes back in its own unit; with ``root_bone``, its travel on
    a root bone (:func:`.rootbone.to_root_motion`).
    """
    options = options_from(options, changes)
    return estimated_and_reported(motion, resolve_estimator(model), options, motion.name or None)[0]


def estimated_and_reported(motion: Motion, estimator, options: EstimateOptions, where: str | os.PathLike | None) -> tuple[Motion, Checked]:
    """:func:`estimate_and_check`, its implausible frames reported (:func:`report_implausible`)
    as ``where``'s: what every caller that estimates a whole clip does."""
    estimated, checked = estimate_and_check(motion, estimator, options)
    report_implausible(checked.implausible, estimator.fps, options.fps or motion.fps, motion.num_frames, options, where)
    return estimated, checked


def estimate_and_check(motion: Motion, estimator, options: EstimateOptions) -> tuple[Motion, Checked]:
    """:func:`estimate`, and the :class:`Checked` of its path (what its body does that a body
    cannot, frames at the estimator's rate; whether it was read as unfamiliar content), for
    the caller to report."""
    if motion.num_frames == 0:
        raise InputError("the clip has no frames", motion.name or None)
    clip = motion if options.fps is None else motion.replace(fps=options.fps)
    scale = cm_per_unit(clip, options.units)
    clip = scaled(clip, scale)
    features = ClipFeatures(clip, estimator, options.joint_map)
    checked = stitched_and_checked(features, estimator, options, clip.fps)
    roots = on_clip_frames(checked.roots, estimator.fps, clip.fps, clip.num_frames)
    _, local = place_root(roots, root_track(clip, features.joint), options.keep_start, options.keep_height)
    estimated = motion.replace(root_positions=local / scale)
    return (estimated if options.root_bone is None else to_root_motion(estimated, options.root_bone, features.joint, options.keep_sway)), checked


def root_track(motion: Motion, joint: int | None = None) -> tuple:
    """What :func:`place_root` needs: the clip's own root in the world (T, 3); its parent's
    global rotation (T, 4) and position (T, 3) (None, None for a root without a parent); and
    where the estimated ``joint`` is from the root in the world (T, 3; None for the root)."""
    parent_rotations, parent_positions = _parent_transform(motion)
    from_root = None if joint is None or joint == motion.root else _from_root(motion, joint)
    if parent_rotations is None:
        return motion.root_positions, None, None, from_root
    world = parent_positions + quat.rotate(parent_rotations, motion.root_positions)
    return world, parent_rotations, parent_positions, from_root


def place_root(roots: np.ndarray, track, keep_start: bool, keep_height: bool) -> tuple[np.ndarray, np.ndarray]:
    """The estimated world trajectory ``roots`` (T, 3) started where the clip's root started
    (``keep_start``, on the ground plane) or above the origin, with the clip's own heights
    if ``keep_height``: in the world, and as the root's translation in its parent's frame.
    Where ``roots`` are of another joint than the root (:func:`root_track`), the root is put
    where it was from that joint in the clip."""
    original, parent_rotations, parent_positions, from_root = track
    world = roots.copy() if from_root is None else roots - from_root
    world[:, HORIZONTAL] -= world[0, HORIZONTAL]
    if keep_start:
        world[:, HORIZONTAL] += original[0, HORIZONTAL]
    if keep_height:
        world[:, 1] = original[:, 1]
    if parent_rotations is None:
        return world, world
    return world, quat.rotate(quat.conjugate(parent_rotations), world - parent_positions)


def _from_root(motion: Motion, joint: int) -> np.ndarray:
    """(T, 3) the world vector from the clip's root to ``joint`` below it."""
    _, positions = motion.forward_kinematics([joint, motion.root])
    return positions[:, 0] - positions[:, 1]


def _parent_transform(motion: Motion) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Global rotation (T, 4) and position (T, 3) of the root's parent; None, None when the
    root has no parent."""
    parent = int(motion.parents[motion.root])
    if parent < 0:
        return None, None
    rotations, positions = motion.forward_kinematics([parent])
    return rotations[:, 0], positions[:, 0]
