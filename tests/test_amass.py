"""AMASS reading and writing, on .npz files written here in AMASS's layout (no AMASS data ships).

The conversion is checked against SMPL's own joint kinematics (``batch_rigid_transform`` in
smplx ``lbs.py``: each joint rotates its children about itself, the pelvis about its rest
position, then ``trans`` is added), evaluated here with scipy in AMASS's Z-up world and
compared, after the Y-up conversion, with what rootmotion's forward kinematics gives.
"""

from __future__ import annotations

import io
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from rootmotion import InputError, load
from rootmotion.formats import smpl
from rootmotion.formats.amass import AMASSSource, read_amass, write_amass
from rootmotion.kinematics import quaternions as quat

# AMASS subjects stand with their SMPL model frame (Y up) turned +90 degrees about X (Z up).
STANDING = np.array([math.pi / 2, 0.0, 0.0])
Z_UP_TO_Y_UP = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])  # (x, y, z) -> (x, z, -y)


def amass_arrays(frames: int = 3, joints: int = 52, seed: int | None = None, **overrides) -> dict:
    """An AMASS-layout dict: standing still at the origin, or random poses if ``seed`` is given."""
    poses = np.zeros((frames, 3 * joints))
    poses[:, :3] = STANDING
    trans = np.zeros((frames, 3))
    if seed is not None:
        rng = np.random.default_rng(seed)
        poses = rng.uniform(-1.0, 1.0, poses.shape)
        trans = rng.uniform(-2.0, 2.0, trans.shape)
    rate_key = "mocap_frame_rate" if joints == 55 else "mocap_framerate"
    arrays = {"poses": poses, "trans": trans, rate_key: np.float64(120.0), "betas": np.linspace(-1, 1, 16), "gender": np.array("female")}
    arrays.update(overrides)
    return {key: value for key, value in arrays.items() if value is not None}


def write_npz(folder, name: str = "clip_poses.npz", **arrays) -> str:
    path = os.path.join(folder, name)
    np.savez(path, **arrays)
    return path


def smpl_joints_z_up(poses: np.ndarray, trans: np.ndarray) -> np.ndarray:
    """(T, 24, 3) metres: SMPL's posed joints in AMASS's world, for the first 24 rotations given."""
    local = Rotation.from_rotvec(poses.reshape(len(poses), -1, 3)[:, :24].reshape(-1, 3)).as_matrix().reshape(len(poses), 24, 3, 3)
    rest = smpl.REST_POSITIONS
    world = np.empty_like(local)
    positions = np.empty((len(poses), 24, 3))
    world[:, 0], positions[:, 0] = local[:, 0], rest[0]
    for joint in range(1, 24):
        parent = smpl.PARENTS[joint]
        world[:, joint] = world[:, parent] @ local[:, joint]
        positions[:, joint] = positions[:, parent] + world[:, parent] @ (rest[joint] - rest[parent])
    return positions + trans[:, None]


def same_rotations(a: np.ndarray, b: np.ndarray, atol: float = 1e-6) -> bool:
    """Equal as rotations: q and -q are the same one."""
    return bool(np.all(np.abs(np.abs((a * b).sum(axis=-1)) - 1.0) < atol))


# ---------------------------------------------------------------------------------------
# the skeleton


def test_smpl_skeleton_tables_agree():
    assert len(smpl.JOINT_NAMES) == 24 and smpl.PARENTS.shape == (24,) and smpl.OFFSETS.shape == (24, 3)
    assert np.all(smpl.PARENTS < np.arange(24))
    np.testing.assert_allclose(smpl.PELVIS_REST, smpl.REST_POSITIONS[0])
    np.testing.assert_allclose(smpl.OFFSETS[0], 100 * smpl.PELVIS_REST)
    # Summing offsets down the tree gives back the rest positions, in centimetres.
    rebuilt = np.zeros((24, 3))
    for joint, parent in enumerate(smpl.PARENTS):
        rebuilt[joint] = smpl.OFFSETS[joint] + (rebuilt[parent] if parent >= 0 else 0.0)
    np.testing.assert_allclose(rebuilt, 100 * smpl.REST_POSITIONS, atol=1e-9)
    # SMPL's left is +X in its model frame.
    for side in ("hip", "knee", "ankle", "shoulder", "elbow", "wrist"):
        left, right = smpl.REST_POSITIONS[smpl.JOINT_NAMES.index(f"left_{side}")], smpl.REST_POSITIONS[smpl.JOINT_NAMES.index(f"right_{side}")]
        assert left[0] > 0 > right[0]


# ---------------------------------------------------------------------------------------
# reading


@pytest.mark.parametrize("joints", [24, 52, 55])
def test_standing_subject_is_upright_in_y_up(tmp_path, joints):
    motion = read_amass(write_npz(tmp_path, **amass_arrays(joints=joints)))
    assert motion.num_joints == 24 and motion.joint_names == smpl.JOINT_NAMES and motion.root == 0
    np.testing.assert_allclose(motion.rotations, quat.identity((3, 24)), atol=1e-12)
    positions = motion.global_positions()[0]
    pelvis = positions[smpl.JOINT_NAMES.index("pelvis")]
    np.testing.assert_allclose(pelvis, 100 * Z_UP_TO_Y_UP @ smpl.PELVIS_REST, atol=1e-9)
    # At rest, in Y up, the skeleton is SMPL's rest pose shifted so the pelvis sits there.
    np.testing.assert_allclose(positions - pelvis, 100 * (smpl.REST_POSITIONS - smpl.PELVIS_REST), atol=1e-9)
    for name in ("head", "neck", "spine3"):
        assert positions[smpl.JOINT_NAMES.index(name), 1] > pelvis[1] + 20
    for name in ("left_ankle", "right_ankle", "left_foot", "right_foot"):
        assert positions[smpl.JOINT_NAMES.index(name), 1] < pelvis[1] - 70


def test_all_zero_poses_lie_on_the_back(tmp_path):
    """Zero global orientation is SMPL's Y-up model frame put in a Z-up world: lying, head along AMASS +Y."""
    motion = read_amass(write_npz(tmp_path, **amass_arrays(frames=2, poses=np.zeros((2, 156)))))
    positions = motion.global_positions()[0]
    head_direction = positions[smpl.JOINT_NAMES.index("head")] - positions[0]
    head_direction /= np.linalg.norm(head_direction)
    assert head_direction[2] < -0.9  # AMASS +Y is rootmotion -Z


def test_yaw_about_amass_up_is_yaw_about_y(tmp_path):
    standing = read_amass(write_npz(tmp_path, "a.npz", **amass_arrays(frames=1)))
    turned_orient = (Rotation.from_rotvec([0, 0, math.pi / 2]) * Rotation.from_rotvec(STANDING)).as_rotvec()
    poses = np.zeros((1, 156))
    poses[:, :3] = turned_orient
    turned = read_amass(write_npz(tmp_path, "b.npz", **amass_arrays(frames=1, poses=poses)))
    np.testing.assert_allclose(turned.rotations[0, 0], quat.about_axis("Y", np.float64(math.pi / 2)), atol=1e-12)
    upright, rotated = standing.global_positions()[0], turned.global_positions()[0]
    pelvis = upright[0]
    expected = Rotation.from_rotvec([0, math.pi / 2, 0]).apply(upright - pelvis) + pelvis
    np.testing.assert_allclose(rotated, expected, atol=1e-9)
    np.testing.assert_allclose(rotated[:, 1], upright[:, 1], atol=1e-9)  # heights unchanged


def test_trans_in_metres_becomes_centimetres_y_up(tmp_path):
    trans = np.array([[1.0, 2.0, 3.0], [-0.5, 0.25, 0.9]])
    motion = read_amass(write_npz(tmp_path, **amass_arrays(frames=2, trans=trans)))
    expected = 100 * np.array([[1.0, 3.0, -2.0], [-0.5, 0.9, -0.25]]) + 100 * Z_UP_TO_Y_UP @ smpl.PELVIS_REST
    np.testing.assert_allclose(motion.root_positions, expected, atol=1e-9)
    assert motion.units == "cm"  # said, not told from the skeleton


@pytest.mark.parametrize("joints", [24, 52])
def test_positions_match_smpl_kinematics(tmp_path, joints):
    """Random poses and trans: rootmotion's joints are SMPL's, rotated into Y up and in cm."""
    arrays = amass_arrays(frames=5, joints=joints, seed=joints)
    motion = read_amass(write_npz(tmp_path, **arrays))
    poses = arrays["poses"].copy()
    if joints != 24:
        poses = poses[:, : 3 * 24]
        poses[:, 3 * 22 :] = 0.0  # SMPL+H's 22 and 23 are fingers: SMPL's hands stay at rest
    expected = 100 * smpl_joints_z_up(poses, arrays["trans"]) @ Z_UP_TO_Y_UP.T
    np.testing.assert_allclose(motion.global_positions(), expected, atol=1e-8)


def test_smplh_keeps_22_body_joints_and_rests_the_hands(tmp_path):
    arrays = amass_arrays(frames=4, joints=52, seed=7)
    motion = read_amass(write_npz(tmp_path, **arrays))
    rotvecs = arrays["poses"].reshape(4, 52, 3)
    assert same_rotations(motion.rotations[:, 1:22], quat.from_axis_angle(rotvecs[:, 1:22]))
    np.testing.assert_allclose(motion.rotations[:, 22:], quat.identity((4, 2)))


def test_smpl_keeps_all_24_joints(tmp_path):
    arrays = amass_arrays(frames=4, joints=24, seed=8)
    motion = read_amass(write_npz(tmp_path, **arrays))
    assert same_rotations(motion.rotations[:, 1:], quat.from_axis_angle(arrays["poses"].reshape(4, 24, 3)[:, 1:]))


@pytest.mark.parametrize("key", ["mocap_framerate", "mocap_frame_rate"])
def test_both_frame_rate_keys(tmp_path, key):
    arrays = {k: v for k, v in amass_arrays().items() if not k.startswith("mocap")}
    motion = read_amass(write_npz(tmp_path, **arrays, **{key: np.array(59.94)}))
    assert motion.fps == pytest.approx(59.94)


def test_name_source_and_dispatch(tmp_path):
    path = write_npz(tmp_path, "B3 - walk_poses.npz", **amass_arrays(gender=np.array(b"female")))
    motion = load(path)
    assert motion.name == "B3 - walk_poses"
    assert isinstance(motion.source, AMASSSource) and motion.source.gender == "female"
    np.testing.assert_allclose(motion.source.betas, np.linspace(-1, 1, 16))


def test_rest_skeleton_height_is_a_person(tmp_path):
    motion = read_amass(write_npz(tmp_path, **amass_arrays()))
    assert 150 < motion.skeleton_height() < 180


# ---------------------------------------------------------------------------------------
# writing


@pytest.mark.parametrize("joints", [24, 52, 55])
def test_round_trip(tmp_path, joints):
    first = read_amass(write_npz(tmp_path, "in.npz", **amass_arrays(frames=6, joints=joints, seed=joints)))
    out = os.path.join(tmp_path, "out.npz")
    first.save(out)
    with np.load(out, allow_pickle=False) as written:
        assert written["poses"].shape == (6, 72) and written["trans"].shape == (6, 3)
        assert float(written["mocap_framerate"]) == 120.0 and str(written["gender"]) == "female"
        np.testing.assert_allclose(written["betas"], np.linspace(-1, 1, 16))
    second = read_amass(out)
    assert same_rotations(second.rotations, first.rotations)
    np.testing.assert_allclose(second.root_positions, first.root_positions, atol=1e-6)
    assert second.fps == first.fps


def test_write_gives_back_the_file_trans_and_poses(tmp_path):
    arrays = amass_arrays(frames=5, joints=24, seed=3)
    out = os.path.join(tmp_path, "out.npz")
    write_amass(read_amass(write_npz(tmp_path, **arrays)), out)
    with np.load(out) as written:
        np.testing.assert_allclose(written["trans"], arrays["trans"], atol=1e-9)
        same = Rotation.from_rotvec(written["poses"].reshape(-1, 3)) * Rotation.from_rotvec(arrays["poses"].reshape(-1, 3)).inv()
        assert np.all(same.magnitude() < 1e-9)


def test_write_without_source_writes_the_mean_male(tmp_path):
    motion = read_amass(write_npz(tmp_path, **amass_arrays())).replace(source=None)
    out = os.path.join(tmp_path, "out.npz")
    write_amass(motion, out)
    with np.load(out) as written:
        assert str(written["gender"]) == "male"
        np.testing.assert_array_equal(written["betas"], np.zeros(10))


def test_write_refuses_other_skeletons(tmp_path):
    motion = read_amass(write_npz(tmp_path, **amass_arrays()))
    out = os.path.join(tmp_path, "out.npz")
    renamed = motion.replace(joint_names=["Hips", *motion.joint_names[1:]])
    fewer = motion.replace(
        joint_names=motion.joint_names[:22], parents=motion.parents[:22], offsets=motion.offsets[:22], rotations=motion.rotations[:, :22]
    )
    for other in (renamed, fewer):
        with pytest.raises(InputError, match="24-joint SMPL skeleton") as caught:
            write_amass(other, out)
        assert out in str(caught.value)
    assert not os.path.exists(out)


# ---------------------------------------------------------------------------------------
# bad input


def npz_bytes(**arrays) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def bad_files() -> dict[str, tuple[bytes, str]]:
    """name -> (file content, a phrase the error must contain)."""
    good = amass_arrays()

    def without(*keys: str) -> dict:
        return {k: v for k, v in good.items() if k not in keys}

    npy = io.BytesIO()
    np.save(npy, good["poses"])
    valid = npz_bytes(**good)
    return {
        "empty": (b"", "not an .npz"),
        "text": (b"HIERARCHY\nROOT Hips\n" * 20, "not an .npz"),
        "npy": (npy.getvalue(), "single .npy"),
        "truncated": (valid[: len(valid) // 2], "not an .npz"),
        "no_poses": (npz_bytes(**without("poses")), "'poses'"),
        "no_trans": (npz_bytes(**without("trans")), "'trans'"),
        "no_rate": (npz_bytes(**without("mocap_framerate")), "frame rate"),
        "poses_1d": (npz_bytes(**{**good, "poses": np.zeros(156)}), "'poses' has shape"),
        "poses_width": (npz_bytes(**{**good, "poses": np.zeros((3, 70))}), "'poses' has shape"),
        "poses_text": (npz_bytes(**{**good, "poses": np.array(["a", "b"])}), "not numeric"),
        "poses_object": (npz_bytes(**{**good, "poses": np.array([{"a": 1}], dtype=object)}), "Python objects"),
        "trans_shape": (npz_bytes(**{**good, "trans": np.zeros((3, 2))}), "'trans' has shape"),
        "trans_frames": (npz_bytes(**{**good, "trans": np.zeros((4, 3))}), "'trans' has shape"),
        "poses_nan": (npz_bytes(**{**good, "poses": np.full((3, 156), np.nan)}), "NaN"),
        "trans_inf": (npz_bytes(**{**good, "trans": np.full((3, 3), np.inf)}), "NaN or infinite"),
        "zero_frames": (npz_bytes(**{**good, "poses": np.zeros((0, 156)), "trans": np.zeros((0, 3))}), "zero frames"),
        "rate_zero": (npz_bytes(**{**good, "mocap_framerate": np.float64(0.0)}), "must be positive"),
        "rate_negative": (npz_bytes(**{**good, "mocap_framerate": np.float64(-30.0)}), "must be positive"),
        "rate_nan": (npz_bytes(**{**good, "mocap_framerate": np.float64(np.nan)}), "must be positive"),
        "rate_text": (npz_bytes(**{**good, "mocap_framerate": np.array("fast")}), "not a number"),
        "rate_vector": (npz_bytes(**{**good, "mocap_framerate": np.array([30.0, 60.0])}), "not a number"),
        "gender_number": (npz_bytes(**{**good, "gender": np.array(1)}), "'gender' is not text"),
        "betas_text": (npz_bytes(**{**good, "betas": np.array("tall")}), "'betas' is not numeric"),
    }


@pytest.mark.parametrize("case", sorted(bad_files()))
def test_bad_input_raises_input_error_naming_the_file(tmp_path, case):
    content, phrase = bad_files()[case]
    path = os.path.join(tmp_path, f"{case}.npz")
    with open(path, "wb") as file:
        file.write(content)
    with pytest.raises(InputError) as caught:
        read_amass(path)
    message = str(caught.value)
    assert message.startswith(path + ": ") and "\n" not in message
    assert phrase in message


def test_missing_file(tmp_path):
    path = os.path.join(tmp_path, "absent.npz")
    with pytest.raises(InputError, match="cannot read file") as caught:
        read_amass(path)
    assert path in str(caught.value)


def test_object_arrays_we_do_not_read_are_ignored(tmp_path):
    """SMPL-X stage-ii files also hold pickled marker data; only the keys we use are read."""
    arrays = amass_arrays(joints=55, markers_latent_vids=np.array([{"C7": 3}], dtype=object))
    np.savez(os.path.join(tmp_path, "x_stageii.npz"), **arrays)
    assert read_amass(os.path.join(tmp_path, "x_stageii.npz")).num_frames == 3


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_damaged_archives_raise_only_input_error(tmp_path, data):
    valid = npz_bytes(**amass_arrays(frames=2, joints=24, seed=1))
    damaged = bytearray(valid)
    for _ in range(data.draw(st.integers(1, 8))):
        damaged[data.draw(st.integers(0, len(damaged) - 1))] = data.draw(st.integers(0, 255))
    damaged = damaged[: data.draw(st.integers(0, len(damaged)))]
    path = os.path.join(tmp_path, "damaged.npz")
    with open(path, "wb") as file:
        file.write(bytes(damaged))
    try:
        read_amass(path)
    except InputError as error:
        assert str(error).startswith(path + ": ")


def test_flipped_data_byte_is_caught(tmp_path):
    """np.savez stores members uncompressed; a changed value byte is caught by the zip CRC."""
    arrays = amass_arrays(frames=2, joints=24, seed=1)
    damaged = bytearray(npz_bytes(**arrays))
    damaged[bytes(damaged).find(arrays["poses"].tobytes()) + 100] ^= 0xFF
    path = os.path.join(tmp_path, "flipped.npz")
    with open(path, "wb") as file:
        file.write(bytes(damaged))
    with pytest.raises(InputError, match="'poses' is damaged"):
        read_amass(path)
