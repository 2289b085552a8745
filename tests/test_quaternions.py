import numpy as np
import pytest
import torch
from conftest import assert_same_rotation
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from rootmotion.kinematics import quaternions as quat

ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]


def random_quaternions(n, seed=0):
    return Rotation.random(n, random_state=seed).as_quat(scalar_first=True)


def test_multiply_and_rotate_match_scipy():
    a, b = random_quaternions(200, 1), random_quaternions(200, 2)
    expected = (Rotation.from_quat(a, scalar_first=True) * Rotation.from_quat(b, scalar_first=True)).as_quat(scalar_first=True)
    assert_same_rotation(quat.multiply(a, b), expected, 1e-12)
    v = np.random.default_rng(3).normal(size=(200, 3))
    np.testing.assert_allclose(quat.rotate(a, v), Rotation.from_quat(a, scalar_first=True).apply(v), atol=1e-12)
    np.testing.assert_allclose(quat.to_matrix(a), Rotation.from_quat(a, scalar_first=True).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(quat.multiply(a, quat.conjugate(a)), quat.identity((200,)), atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_orders_match_scipy(order):
    rng = np.random.default_rng(4)
    angles = rng.uniform(-np.pi, np.pi, size=(500, 3))
    angles[:, 1] /= 2  # scipy's range for the middle angle
    q = quat.from_euler(angles, order)
    # BVH rotations are intrinsic: scipy's upper-case orders
    assert_same_rotation(q, Rotation.from_euler(order, angles).as_quat(scalar_first=True), 1e-12)
    np.testing.assert_allclose(quat.to_euler(q, order), Rotation.from_quat(q, scalar_first=True).as_euler(order), atol=1e-9)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_round_trip_at_gimbal_lock(order):
    angles = np.array([[0.3, np.pi / 2, -0.2], [1.0, -np.pi / 2, 0.5], [0.0, np.pi / 2 - 1e-9, 0.1]])
    q = quat.from_euler(angles, order)
    assert_same_rotation(quat.from_euler(quat.to_euler(q, order), order), q, 1e-7)


def test_bad_order():
    with pytest.raises(ValueError):
        quat.from_euler(np.zeros(3), "XXY")


def test_axis_angle_matches_scipy():
    q = random_quaternions(300, 5)
    rotvec = Rotation.from_quat(q, scalar_first=True).as_rotvec()
    assert_same_rotation(quat.from_axis_angle(rotvec), q, 1e-12)
    np.testing.assert_allclose(quat.to_axis_angle(quat.from_axis_angle(rotvec)), rotvec, atol=1e-9)
    tiny = np.array([[1e-9, 0, 0], [0, 0, 0]])
    assert_same_rotation(quat.from_axis_angle(tiny), Rotation.from_rotvec(tiny).as_quat(scalar_first=True), 1e-12)


def test_slerp_matches_scipy():
    q = random_quaternions(2, 6)
    t = np.linspace(0, 1, 11)
    expected = Slerp([0, 1], Rotation.from_quat(q, scalar_first=True))(t).as_quat(scalar_first=True)
    assert_same_rotation(quat.slerp(np.broadcast_to(q[0], (11, 4)), np.broadcast_to(q[1], (11, 4)), t), expected, 1e-10)
    # the short way round: -q1 is the same rotation, the path must not change
    assert_same_rotation(quat.slerp(np.broadcast_to(q[0], (11, 4)), np.broadcast_to(-q[1], (11, 4)), t), expected, 1e-10)


def test_make_continuous():
    q = random_quaternions(1, 7).repeat(6, axis=0)
    signs = np.array([1, -1, -1, 1, -1, 1])[:, None]
    fixed = quat.make_continuous(q * signs)
    assert ((fixed * fixed[:1]).sum(-1) > 0).all()
    assert_same_rotation(fixed, q, 1e-12)


@settings(max_examples=30, deadline=None)
@given(st.sampled_from(ORDERS), st.integers(0, 10_000))
def test_torch_and_numpy_agree(order, seed):
    angles = np.random.default_rng(seed).uniform(-3, 3, size=(8, 3))
    q = quat.from_euler(angles, order)
    qt = quat.from_euler(torch.tensor(angles), order)
    np.testing.assert_allclose(qt.numpy(), q, atol=1e-12)
    np.testing.assert_allclose(quat.to_euler(qt, order).numpy(), quat.to_euler(q, order), atol=1e-12)
    v = np.random.default_rng(seed).normal(size=(8, 3))
    np.testing.assert_allclose(quat.rotate(qt, torch.tensor(v)).numpy(), quat.rotate(q, v), atol=1e-12)
    np.testing.assert_allclose(quat.make_continuous(torch.tensor(-q)).numpy(), quat.make_continuous(-q), atol=1e-12)


def test_make_continuous_single_frame():
    q = random_quaternions(3, 8).reshape(1, 3, 4)
    np.testing.assert_array_equal(quat.make_continuous(q), q)
