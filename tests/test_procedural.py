import numpy as np
import pytest

import rootmotion
from rootmotion import procedural
from rootmotion.kinematics import quaternions as quat
from rootmotion.motion import GRAVITY_CM_S2

H = 165.0
FOOT = {"L": 16, "R": 20}
TOES = {"L": 17, "R": 21}

CLIPS = {
    "walk": lambda: procedural.walk_clip(),
    "run": lambda: procedural.run_clip(),
    "turning walk": lambda: procedural.walk_clip(seconds=5.0, turn_deg_per_s=40.0, seed=3),
    "turning run": lambda: procedural.run_clip(turn_deg_per_s=-30.0, seed=5, flight_fraction=0.2),
    "slow walk 30 fps": lambda: procedural.walk_clip(fps=30.0, speed_cm_s=90.0, step_length_cm=55.0, height_cm=180.0),
    "demo": lambda: procedural.demo_clip(),
    "backward walk": lambda: procedural.variety(1, seed=4, seconds=5.0, kinds=("walk-back",))[0],
    "rolling walk": lambda: procedural.variety(1, seed=6, seconds=5.0, kinds=("walk",), foot_roll=True)[0],
    "rolling run": lambda: procedural.variety(1, seed=7, seconds=5.0, kinds=("run",), foot_roll=True)[0],
}
_cache: dict = {}


def clip(name):
    if name not in _cache:
        _cache[name] = CLIPS[name]()
    return _cache[name]


def positions(name):
    return clip(name).motion.global_positions()


def test_hierarchy_and_order():
    assert list(procedural.SKELETON_NAMES) == [
        "joint_Root", "Hips", "Spine", "Chest", "Neck", "Head",
        "Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L",
        "Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R",
        "UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L",
        "UpperLeg_R", "LowerLeg_R", "Foot_R", "Toes_R",
    ]  # fmt: skip
    assert list(procedural.SKELETON_PARENTS) == [-1, 0, 1, 2, 3, 4, 3, 6, 7, 8, 3, 10, 11, 12, 1, 14, 15, 16, 1, 18, 19, 20]
    motion = procedural.walk(seconds=1.0)
    assert motion.joint_names == list(procedural.SKELETON_NAMES)
    assert list(motion.parents) == list(procedural.SKELETON_PARENTS)
    assert motion.root == 1 and motion.name == "procedural-walk"
    assert procedural.run(seconds=1.0).name == "procedural-run"


def test_rest_pose_is_a_scaled_t_pose():
    offsets = procedural.skeleton(H)
    names = procedural.SKELETON_NAMES
    assert offsets.shape == (22, 3)
    np.testing.assert_array_equal(offsets[0], 0.0)  # joint_Root at the origin
    np.testing.assert_allclose(offsets[1], [0, 0.55 * H, 0])  # Hips: standing pelvis height
    for name in ("Spine", "Chest", "Neck", "Head"):
        assert offsets[names.index(name)][1] > 0 and np.allclose(offsets[names.index(name)][[0, 2]], 0)
    for side, sign in (("L", 1), ("R", -1)):
        for name in ("UpperArm", "LowerArm", "Hand"):
            x, y, z = offsets[names.index(f"{name}_{side}")]
            assert sign * x > 0 and y == 0 and z == 0
        assert sign * offsets[names.index(f"UpperLeg_{side}")][0] > 0
        for name in ("LowerLeg", "Foot"):
            x, y, z = offsets[names.index(f"{name}_{side}")]
            assert y < 0 and x == 0 and z == 0
        toes = offsets[names.index(f"Toes_{side}")]
        assert toes[2] > 0
    # standing straight, the toes are on the floor
    leg = offsets[[1, 14, 15, 16, 17]].sum(axis=0)
    assert abs(leg[1]) < 1e-9
    np.testing.assert_allclose(procedural.skeleton(180.0), offsets * 180.0 / H)
    with pytest.raises(ValueError):
        procedural.skeleton(-1.0)


@pytest.mark.parametrize("name", list(CLIPS))
def test_motion_is_well_formed(name):
    c = clip(name)
    motion = c.motion
    frames = motion.num_frames
    assert c.contacts.shape == (frames, 2) and c.contacts.dtype == bool
    np.testing.assert_allclose(np.linalg.norm(motion.rotations, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_array_equal(motion.rotations[:, 0], [[1, 0, 0, 0]] * frames)  # joint_Root is static
    np.testing.assert_allclose(c.root_positions, positions(name)[:, 1], atol=1e-9)
    np.testing.assert_allclose(c.root_positions, motion.root_positions)


def test_frames_and_duration():
    motion = procedural.walk(seconds=2.0, fps=30.0)
    assert motion.num_frames == 61 and motion.fps == 30.0 and motion.duration == pytest.approx(2.0)


def test_skeleton_height():
    # the measured chains end at the skull base and count the sideways pelvis-to-hip bone in
    # full, so skeleton_height reports about 0.97 of the standing height
    for height in (150.0, 165.0, 190.0):
        measured = procedural.walk(seconds=1.0, height_cm=height).skeleton_height()
        assert abs(measured / height - 1) < 0.1
        assert measured / height == pytest.approx(0.974, abs=0.01)


def test_bvh_round_trip(tmp_path):
    motion = clip("turning run").motion
    path = tmp_path / "run.bvh"
    motion.save(path)
    back = rootmotion.load(path)
    assert back.joint_names == motion.joint_names and back.root == 1
    np.testing.assert_allclose(back.global_positions(), motion.global_positions(), atol=1e-4)


@pytest.mark.parametrize("name", list(CLIPS))
def test_stance_ankles_are_planted(name):
    c = clip(name)
    p = positions(name)
    for column, side in enumerate("LR"):
        planted = c.contacts[:, column]
        assert planted.any() and not planted.all()
        both = planted[1:] & planted[:-1]
        moved = np.linalg.norm(np.diff(p[:, FOOT[side]], axis=0), axis=-1)[both]
        assert moved.max() < 1e-6
        rest_ankle = c.motion.offsets[TOES[side], 1] * -1
        np.testing.assert_allclose(p[planted, FOOT[side], 1], rest_ankle, atol=1e-6)
        np.testing.assert_allclose(p[planted, TOES[side], 1], 0.0, atol=1e-6)  # flat: toes on the floor
        assert p[:, TOES[side], 1].min() > -1e-6  # and never through it


@pytest.mark.parametrize("name", ["run", "turning run", "demo"])
def test_flight_is_ballistic(name):
    c = clip(name)
    airborne = ~c.contacts.any(axis=1)
    inside = airborne[1:-1] & airborne[:-2] & airborne[2:]
    assert inside.sum() >= 5
    acceleration = np.diff(c.root_positions[:, 1], n=2) * c.motion.fps**2
    np.testing.assert_allclose(acceleration[inside], -GRAVITY_CM_S2, rtol=0.01)


def test_flight_fraction():
    c = procedural.run_clip(seconds=6.0, fps=120.0, flight_fraction=0.25)
    assert (~c.contacts.any(axis=1)).mean() == pytest.approx(0.25, abs=0.02)
    assert procedural.run_clip(flight_fraction=0.0).contacts.any(axis=1).all()


@pytest.mark.parametrize("name", ["walk", "turning walk", "slow walk 30 fps"])
def test_walk_always_has_a_foot_down(name):
    c = clip(name)
    assert c.contacts.any(axis=1).all()
    assert (c.contacts.all(axis=1)).any()  # double support


def test_vertical_bob():
    walk, run = clip("walk"), clip("run")
    single = walk.contacts.sum(axis=1) == 1
    # walk: high over the stance foot, low in double support
    assert walk.root_positions[single, 1].mean() > walk.root_positions[~single, 1].mean() + 2
    # run: low in stance, high in flight
    airborne = ~run.contacts.any(axis=1)
    assert run.root_positions[airborne, 1].mean() > run.root_positions[~airborne, 1].mean() + 2


@pytest.mark.parametrize(
    "name, speed", [("walk", 130.0), ("run", 350.0), ("turning walk", 130.0), ("turning run", 350.0), ("slow walk 30 fps", 90.0)]
)
def test_speed(name, speed):
    motion = clip(name).motion
    assert motion.distance_travelled() / motion.duration == pytest.approx(speed, rel=0.05)


def test_turning():
    c = clip("turning walk")
    start, end = c.root_positions[0], c.root_positions[-1]
    # 40 degrees/s for 5 s: 200 degrees around a circle of radius v / w, turning left (+X)
    radius = 130.0 / np.radians(40.0)
    assert np.linalg.norm((end - start)[[0, 2]]) == pytest.approx(2 * radius * np.sin(np.radians(100)), rel=0.05)
    assert end[0] > start[0] + radius


@pytest.mark.parametrize("name", list(CLIPS))
def test_continuity(name):
    motion = clip(name).motion
    p = positions(name)
    fps = motion.fps
    # no joint faster than 12 m/s, none accelerating more than 30 g, no joint turning more
    # than 25 degrees between frames at 60 fps
    speed = np.linalg.norm(np.diff(p, axis=0), axis=-1) * fps
    assert speed.max() < 1200.0
    acceleration = np.linalg.norm(np.diff(p, n=2, axis=0), axis=-1) * fps**2
    assert acceleration.max() < 30 * 981.0
    dots = np.abs((motion.rotations[1:] * motion.rotations[:-1]).sum(axis=-1))
    assert np.degrees(2 * np.arccos(np.clip(dots, -1, 1))).max() < 25.0 * 60.0 / fps


def test_demo_transition_is_smooth():
    demo = clip("demo")
    p = positions("demo")
    walk_part = demo.root_positions[: int(3.5 * 60), 1]
    run_part = demo.root_positions[int(7 * 60) :, 1]
    assert walk_part.mean() > run_part.mean() + 5  # it does change gait
    assert demo.contacts[: int(4 * 60)].any(axis=1).all()  # walking first
    assert (~demo.contacts[int(7 * 60) :].any(axis=1)).any()  # running last
    # nothing in the transition moves faster or jerks harder than in the run itself
    step = np.linalg.norm(np.diff(p, axis=0), axis=-1).max(axis=1)
    run_step = np.linalg.norm(np.diff(positions("run"), axis=0), axis=-1).max()
    assert step.max() <= run_step * 1.05
    speed = np.linalg.norm(np.diff(demo.root_positions[:, [0, 2]], axis=0), axis=-1) * 60
    assert np.abs(np.diff(speed)).max() < 15.0  # the forward speed changes gradually


@pytest.mark.parametrize("name", list(CLIPS))
def test_legs_never_over_extend_and_knees_bend_forward(name):
    c = clip(name)
    p = positions(name)
    global_rotations = c.motion.forward_kinematics()[0]
    for side in "LR":
        hip, knee, ankle = (procedural.SKELETON_NAMES.index(f"{j}_{side}") for j in ("UpperLeg", "LowerLeg", "Foot"))
        leg = np.linalg.norm(c.motion.offsets[knee]) + np.linalg.norm(c.motion.offsets[ankle])
        assert np.linalg.norm(p[:, ankle] - p[:, hip], axis=-1).max() <= 0.99 * leg + 1e-9
        # the knee is a hinge about the thigh's X, flexing forward
        q = c.motion.rotations[:, knee] * np.sign(c.motion.rotations[:, knee, :1])
        np.testing.assert_allclose(q[:, 2:], 0.0, atol=1e-12)
        assert (q[:, 1] > 0.1).all()
        facing = quat.rotate(global_rotations[:, 1], np.array([0.0, 0.0, 1.0]))
        bulge = p[:, knee] - (p[:, hip] + p[:, ankle]) / 2
        assert ((bulge * facing).sum(axis=-1) > 0).all()


@pytest.mark.parametrize("name", ["walk", "run"])
def test_upper_body(name):
    c = clip(name)
    p = positions(name)
    names = procedural.SKELETON_NAMES
    for side in "LR":
        shoulder, elbow, hand = (names.index(f"{joint}_{side}") for joint in ("UpperArm", "LowerArm", "Hand"))
        # arms down, not a T-pose
        assert (p[:, elbow, 1] < p[:, shoulder, 1] - 0.1 * H).all()
        assert (p[:, hand, 1] < p[:, shoulder, 1] - 0.1 * H).all()
        forward = quat.rotate(c.motion.forward_kinematics()[0][:, 1], np.array([0.0, 0.0, 1.0]))
        upper, fore = p[:, elbow] - p[:, shoulder], p[:, hand] - p[:, elbow]
        bend = fore / np.linalg.norm(fore, axis=-1, keepdims=True) - upper / np.linalg.norm(upper, axis=-1, keepdims=True)
        assert ((bend * forward).sum(axis=-1) > 0.1).all()  # elbows bend, forwards
    # the head stays level
    head = c.motion.forward_kinematics()[0][:, names.index("Head")]
    np.testing.assert_allclose(quat.rotate(head, np.array([0.0, 1.0, 0.0])), [[0, 1, 0]] * len(head), atol=1e-9)


def test_a_backward_walk_travels_against_the_way_the_body_faces():
    c = clip("backward walk")
    facing = quat.rotate(c.motion.forward_kinematics()[0][:, 1], np.array([0.0, 0.0, 1.0]))
    travel = np.gradient(c.root_positions, axis=0) * c.motion.fps
    speed = np.linalg.norm(travel[:, [0, 2]], axis=-1)
    assert 30.0 < np.median(speed) < 150.0
    assert ((travel * facing).sum(axis=-1) < 0).mean() > 0.95
    assert c.motion.name.startswith("procedural-walk-back-")


@pytest.mark.parametrize("name", ["rolling walk", "rolling run"])
def test_rolling_feet_pivot_about_their_toes_before_toe_off(name):
    c, p = clip(name), positions(name)
    flat = procedural.variety(1, seed=6 if name == "rolling walk" else 7, seconds=5.0, kinds=(name.split()[1],))[0]
    for column, side in enumerate("LR"):
        rest_ankle = -c.motion.offsets[TOES[side], 1]
        toes_down = p[:, TOES[side], 1] < 1e-6
        heel_up = p[:, FOOT[side], 1] > rest_ankle + 0.5
        rolling = toes_down & heel_up & ~c.contacts[:, column]
        assert rolling.sum() >= 10  # every stance ends on the toes, some frames each
        both = rolling[1:] & rolling[:-1]
        toes_moved = np.linalg.norm(np.diff(p[:, TOES[side]], axis=0), axis=-1)[both]
        ankle_moved = np.linalg.norm(np.diff(p[:, FOOT[side]], axis=0), axis=-1)[both]
        assert toes_moved.max() < 1e-6 and ankle_moved.max() > 0.2  # the toes hold while the ankle rolls on
        # the flat foot is planted longer: the rolling one leaves its flat stance to roll
        assert c.contacts[:, column].sum() < flat.contacts[:, column].sum()


def test_a_set_draws_only_the_kinds_asked_for():
    clips = procedural.variety(6, seed=2, seconds=5.0, kinds=("run", "walk-back"))
    assert {c.motion.name.rsplit("-", 1)[0] for c in clips} <= {"procedural-run", "procedural-walk-back"}
    with pytest.raises(ValueError, match="kinds must be"):
        procedural.variety(1, kinds=("moonwalk",))


def test_deterministic_and_seeded():
    a, b = procedural.walk_clip(seconds=2.0), procedural.walk_clip(seconds=2.0)
    np.testing.assert_array_equal(a.motion.rotations, b.motion.rotations)
    np.testing.assert_array_equal(a.root_positions, b.root_positions)
    s1, s2 = procedural.walk_clip(seconds=2.0, seed=1), procedural.walk_clip(seconds=2.0, seed=1)
    np.testing.assert_array_equal(s1.root_positions, s2.root_positions)
    other = procedural.walk_clip(seconds=2.0, seed=2)
    assert not np.allclose(other.root_positions, s1.root_positions)
    assert np.abs(other.root_positions - a.root_positions).max() < 20.0  # small variation


def test_bad_arguments():
    with pytest.raises(ValueError):
        procedural.run_clip(flight_fraction=1.0)
    with pytest.raises(ValueError):
        procedural.walk_clip(speed_cm_s=-1.0)
    with pytest.raises(ValueError):
        procedural.walk_clip(seconds=0.0)
    with pytest.raises(ValueError, match="too long"):
        procedural.run_clip(step_length_cm=300.0)
