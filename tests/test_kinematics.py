import numpy as np
import torch
from conftest import assert_same_rotation
from scipy.spatial.transform import Rotation, Slerp

from rootmotion import Motion
from rootmotion.kinematics import forward_kinematics, resample, resample_arrays
from rootmotion.kinematics import quaternions as quat


def chain_motion(rotations, root_positions, fps=30.0):
    # root -> a (10 cm along X) -> b (5 cm along X)
    return Motion(
        fps=fps,
        joint_names=["root", "a", "b"],
        parents=[-1, 0, 1],
        offsets=[[0, 0, 0], [10, 0, 0], [5, 0, 0]],
        rotations=rotations,
        root_positions=root_positions,
    )


def test_fk_hand_built_pose():
    quarter_z = quat.about_axis("Z", np.array(np.pi / 2))
    rotations = np.zeros((1, 3, 4))
    rotations[..., 0] = 1
    rotations[0, 0] = quarter_z  # root turns 90 degrees about Z: the X bone points along +Y
    rotations[0, 1] = quarter_z  # and a turns 90 more: its child points along -X
    motion = chain_motion(rotations, [[1, 2, 3]])
    positions = motion.global_positions()[0]
    np.testing.assert_allclose(positions, [[1, 2, 3], [1, 12, 3], [-4, 12, 3]], atol=1e-12)
    global_rotations = motion.forward_kinematics()[0][0]
    assert_same_rotation(global_rotations[2], quat.about_axis("Z", np.array(np.pi)), 1e-12)


def test_fk_batched_numpy_and_torch_agree():
    rotations = Rotation.random(2 * 4 * 3, random_state=1).as_quat(scalar_first=True).reshape(2, 4, 3, 4)
    translations = np.random.default_rng(2).normal(size=(2, 4, 3, 3))
    parents = [-1, 0, 1]
    _, positions = forward_kinematics(rotations, translations, parents)
    _, positions_t = forward_kinematics(torch.tensor(rotations), torch.tensor(translations), parents)
    np.testing.assert_allclose(positions_t.numpy(), positions, atol=1e-12)
    # joint 2 by hand: p0 + R0 t1 + R0 R1 t2
    r0 = Rotation.from_quat(rotations[..., 0, :].reshape(-1, 4), scalar_first=True)
    r1 = Rotation.from_quat(rotations[..., 1, :].reshape(-1, 4), scalar_first=True)
    t = translations.reshape(-1, 3, 3)
    expected = t[:, 0] + r0.apply(t[:, 1]) + (r0 * r1).apply(t[:, 2])
    np.testing.assert_allclose(positions[..., 2, :].reshape(-1, 3), expected, atol=1e-12)


def test_resample_30_60_30_is_exact():
    frames = 31
    rotations = Rotation.random(frames * 3, random_state=3).as_quat(scalar_first=True).reshape(frames, 3, 4)
    positions = np.cumsum(np.random.default_rng(4).normal(size=(frames, 3)), axis=0)
    motion = chain_motion(rotations, positions, fps=30)
    up = resample(motion, 60)
    assert up.num_frames == 61 and up.fps == 60
    assert_same_rotation(up.rotations[::2], rotations, 1e-12)
    np.testing.assert_allclose(up.root_positions[1::2], (positions[:-1] + positions[1:]) / 2, atol=1e-12)
    # the midpoints are slerps
    expected = Slerp([0, 1], Rotation.from_quat(rotations[:2, 1], scalar_first=True))([0.5]).as_quat(scalar_first=True)
    assert_same_rotation(up.rotations[1, 1], expected[0], 1e-10)
    down = resample(up, 30, target_frames=frames)
    assert_same_rotation(down.rotations, rotations, 1e-12)
    np.testing.assert_allclose(down.root_positions, positions, atol=1e-12)


def test_resample_120_to_60_takes_every_other_frame():
    frames = 120
    rotations = Rotation.random(frames, random_state=5).as_quat(scalar_first=True).reshape(frames, 1, 4)
    positions = np.random.default_rng(6).normal(size=(frames, 3))
    new_rotations, new_positions = resample_arrays(rotations, positions, 120, 60)
    assert len(new_rotations) == 60  # 119/120 s covers frames 0..59 at 60 fps (0 .. 59/60 s)
    assert_same_rotation(new_rotations, rotations[::2], 1e-12)
    np.testing.assert_allclose(new_positions, positions[::2], atol=1e-12)


def test_resample_single_frame():
    motion = chain_motion(quat.identity((1, 3)), [[0, 1, 2]])
    assert resample(motion, 60).num_frames == 1
    assert resample(motion, 60, target_frames=4).num_frames == 4
