"""AMASS ``.npz`` motions (SMPL, SMPL+H ``_poses.npz``, SMPL-X ``_stageii.npz``) as SMPL motions.

AMASS stores, per frame, axis-angle rotations for K joints (``poses``, (T, 3K): the first
three are the pelvis's global orientation) and the model origin's translation (``trans``,
metres, Z up); the skeleton itself is the SMPL body model, driven by ``betas``. We do not
ship the body model, so every clip gets the built-in mean SMPL skeleton of
:mod:`rootmotion.formats.smpl` and ``betas`` are not applied; they and ``gender`` travel in
``Motion.source`` (:class:`AMASSSource`) so that :func:`write_amass` can write them back.

Body joints. SMPL has 24 joints; SMPL+H (K = 52) and SMPL-X (K = 55) share its first 22
and then carry fingers (and jaw and eyes), so their indices 22 and 23 are finger joints, not
SMPL's two hand joints. We keep the 22 body joints and set the SMPL hands to identity.

Frames. AMASS is Z up; rootmotion is Y up. Rotating the world by -90 degrees about X,
(x, y, z) -> (x, z, -y), maps one to the other; it applies to ``trans`` and pre-multiplies
the global orientation. SMPL's own model frame is Y up, so a subject standing in AMASS has a
global orientation of about +90 degrees about X, which the conversion cancels: standing
becomes an identity root rotation over upright offsets. (A file of all-zero poses is a body
lying on its back in AMASS, and stays lying after conversion.)

Root. SMPL rotates the body about the pelvis joint, which rests at ``PELVIS_REST`` in the
model frame, and adds ``trans`` afterwards; the pelvis is therefore at ``trans +
PELVIS_REST`` in AMASS's world on every frame, whatever the orientation (PELVIS_REST is not
rotated by it). ``root_positions`` is that point in Y up and centimetres. With the real
subject's betas and gender the pelvis rest position differs by a few centimetres (SMPL's
female body: 3 cm; SMPL-X's pelvis: about 11 cm), almost all of it along model Y, which is
horizontal in AMASS's world: a constant offset of the trajectory on the ground plane, not a
change of its shape, and under 2 cm of height. Writing subtracts the same constant, so a
read-write round trip gives back the file's ``trans``.
"""

from __future__ import annotations

import dataclasses
import io
import math
import os
import pathlib

import numpy as np

from ..errors import InputError
from ..kinematics import quaternions as quat
from ..motion import Motion
from ..files import atomic_write, check_finite, check_regular_file, max_file_bytes, too_large
from . import smpl

# Joints per model: SMPL, SMPL+H, SMPL-X.
_MODEL_JOINTS = {24: "SMPL", 52: "SMPL+H", 55: "SMPL-X"}
_BODY_JOINTS = 22  # shared by all three; SMPL's 22 and 23 are its hands
_FRAME_RATE_KEYS = ("mocap_framerate", "mocap_frame_rate")  # SMPL+H, SMPL-X
_KEYS = ("poses", "trans", "betas", "gender", *_FRAME_RATE_KEYS)
# Rotates AMASS's Z-up world into rootmotion's Y-up one: (x, y, z) -> (x, z, -y).
_Z_UP_TO_Y_UP = quat.about_axis("X", np.float64(-math.pi / 2))
_CM_PER_M = 100.0


@dataclasses.dataclass
class AMASSSource:
    """The subject description of an AMASS file, which the mean skeleton does not apply."""

    betas: np.ndarray
    gender: str


# ---------------------------------------------------------------------------------------
# reading


def read_amass(path: str | os.PathLike) -> Motion:
    """Read an AMASS ``.npz`` into a 24-joint SMPL motion (cm, Y up). Bad input raises InputError."""
    path = os.fspath(path)
    arrays = _load_arrays(path)
    poses, trans, fps = _checked_motion_arrays(arrays, path)
    frames, joints = poses.shape[0], poses.shape[1] // 3

    rotvecs = poses.reshape(frames, joints, 3)
    rotations = quat.identity((frames, len(smpl.JOINT_NAMES)))
    kept = len(smpl.JOINT_NAMES) if joints == len(smpl.JOINT_NAMES) else _BODY_JOINTS
    rotations[:, :kept] = quat.from_axis_angle(rotvecs[:, :kept])
    rotations[:, 0] = quat.multiply(_Z_UP_TO_Y_UP, rotations[:, 0])
    root_positions = quat.rotate(_Z_UP_TO_Y_UP, trans + smpl.PELVIS_REST) * _CM_PER_M

    return Motion(
        fps=fps,
        joint_names=list(smpl.JOINT_NAMES),
        parents=smpl.PARENTS.copy(),
        offsets=smpl.OFFSETS.copy(),
        rotations=rotations,
        root_positions=root_positions,
        root=0,
        name=pathlib.Path(path).stem,
        source=_checked_source(arrays, path),
        units="cm",
    )


def _check_unpacked_size(path: str) -> None:
    """Refuse an archive whose arrays we read unpack to more than the size limit (a zip bomb),
    before any is unpacked: the zip's directory says each one's size, and reading stops there."""
    import zipfile

    check_regular_file(path)
    try:
        with zipfile.ZipFile(path) as archive:
            size = sum(info.file_size for info in archive.infolist() if info.filename.removesuffix(".npy") in _KEYS)
    except (zipfile.BadZipFile, ValueError, EOFError):
        return  # not a zip: np.load says what it is
    except OSError as error:
        raise InputError(f"cannot read file ({error.strerror or error})", path) from None
    if size > max_file_bytes():
        raise InputError(f"its arrays unpack to {too_large('')[1:]}", path)


def _load_arrays(path: str) -> dict[str, np.ndarray]:
    """The arrays we use, read out of the archive now, while its errors can still be mapped.

    Only those keys are read: SMPL-X ``_stageii.npz`` files also hold pickled objects
    (marker labels) that ``allow_pickle=False`` refuses and that we do not need. Damaged
    archives raise a zoo of exception types (zipfile, zlib, numpy's header parser), hence
    the broad ``except`` clauses, each around one read.
    """
    _check_unpacked_size(path)
    try:
        archive = np.load(path, allow_pickle=False)
    except OSError as error:
        raise InputError(f"cannot read file ({error.strerror or error})", path) from None
    except Exception:  # noqa: BLE001 - see the docstring
        raise InputError("not an .npz (zip) archive", path) from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise InputError("not an .npz archive but a single .npy array", path)
    arrays = {}
    with archive:
        for key in _KEYS:
            if key not in archive.files:
                continue
            try:
                arrays[key] = archive[key]
            except Exception as error:  # noqa: BLE001 - see the docstring
                if "allow_pickle" in str(error):
                    raise InputError(f"{key!r} holds pickled Python objects (only plain arrays are read)", path) from None
                raise InputError(f"{key!r} is damaged ({type(error).__name__}: {error})", path) from None
    return arrays


def _checked_motion_arrays(arrays: dict[str, np.ndarray], path: str) -> tuple[np.ndarray, np.ndarray, float]:
    for key in ("poses", "trans"):
        if key not in arrays:
            raise InputError(f"missing key {key!r}", path)
        if arrays[key].dtype.kind not in "iuf":
            raise InputError(f"{key!r} is not numeric (dtype {arrays[key].dtype})", path)
    poses = arrays["poses"].astype(np.float64)
    trans = arrays["trans"].astype(np.float64)
    counts = ", ".join(f"{3 * k} ({name})" for k, name in _MODEL_JOINTS.items())
    if poses.ndim != 2 or poses.shape[1] not in {3 * k for k in _MODEL_JOINTS}:
        raise InputError(f"'poses' has shape {poses.shape}, expected (frames, K) with K one of {counts}", path)
    if poses.shape[0] == 0:
        raise InputError("the file has zero frames", path)
    if trans.shape != (poses.shape[0], 3):
        raise InputError(f"'trans' has shape {trans.shape}, expected ({poses.shape[0]}, 3) to match 'poses'", path)
    for key, values in (("poses", poses), ("trans", trans)):
        if not np.isfinite(values).all():
            raise InputError(f"{key!r} has NaN or infinite values", path)
    return poses, trans, _checked_frame_rate(arrays, path)


def _checked_frame_rate(arrays: dict[str, np.ndarray], path: str) -> float:
    key = next((key for key in _FRAME_RATE_KEYS if key in arrays), None)
    if key is None:
        raise InputError(f"missing frame rate (key {' or '.join(map(repr, _FRAME_RATE_KEYS))})", path)
    value = arrays[key]
    if value.size != 1 or value.dtype.kind not in "iuf":
        raise InputError(f"{key!r} is not a number ({value.dtype}, shape {value.shape})", path)
    fps = float(value.reshape(()))
    if not (math.isfinite(fps) and fps > 0):
        raise InputError(f"{key!r} must be positive, got {fps}", path)
    return fps


def _checked_source(arrays: dict[str, np.ndarray], path: str) -> AMASSSource:
    betas = arrays.get("betas", np.zeros(0))
    if betas.dtype.kind not in "iuf":
        raise InputError(f"'betas' is not numeric (dtype {betas.dtype})", path)
    gender = arrays.get("gender", np.array(""))
    if gender.size != 1 or gender.dtype.kind not in "US":
        raise InputError(f"'gender' is not text (dtype {gender.dtype}, shape {gender.shape})", path)
    text = gender.reshape(()).item()
    return AMASSSource(betas=betas.astype(np.float64), gender=text.decode("latin-1") if isinstance(text, bytes) else text)


# ---------------------------------------------------------------------------------------
# writing


def write_amass(motion: Motion, path: str | os.PathLike) -> None:
    """Write a 24-joint SMPL motion as an AMASS SMPL ``.npz`` (poses (T, 72), trans in metres, Z up).

    ``betas`` and ``gender`` come from the motion's :class:`AMASSSource`; a motion without
    one gets betas = 0 and ``male``, the body whose skeleton rootmotion uses.
    """
    path = os.fspath(path)
    if motion.joint_names != smpl.JOINT_NAMES or not np.array_equal(motion.parents, smpl.PARENTS) or motion.root != 0:
        raise InputError(
            f"AMASS output needs the 24-joint SMPL skeleton rooted at the pelvis "
            f"({', '.join(smpl.JOINT_NAMES)}); this motion has {motion.num_joints} joints "
            f"({', '.join(motion.joint_names[:4])}, ...) rooted at {motion.joint_names[motion.root]!r}",
            path,
        )
    to_z_up = quat.conjugate(_Z_UP_TO_Y_UP)
    rotations = quat.normalize(motion.rotations).copy()
    rotations[:, 0] = quat.multiply(to_z_up, rotations[:, 0])
    poses = quat.to_axis_angle(rotations).reshape(motion.num_frames, -1)
    trans = quat.rotate(to_z_up, motion.root_positions / _CM_PER_M) - smpl.PELVIS_REST
    source = motion.source if isinstance(motion.source, AMASSSource) else AMASSSource(np.zeros(10), "male")
    check_finite(poses, "the poses", path)
    check_finite(trans, "the root translation", path)

    buffer = io.BytesIO()
    np.savez(
        buffer,
        poses=poses,
        trans=trans,
        mocap_framerate=np.float64(motion.fps),
        betas=np.asarray(source.betas, dtype=np.float64),
        gender=np.array(source.gender),
    )
    atomic_write(path, buffer.getvalue())
