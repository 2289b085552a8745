"""Acclaim ASF/AMC: known answers, round trips, the ASF finder, bad input, fuzzing, and the
shared HDM05 clips (skipped without them)."""

import csv
import gzip
import os
import pathlib
import time

import numpy as np
import pytest
from conftest import assert_same_rotation
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import rootmotion
from rootmotion import InputError
from rootmotion.formats.asf import amc_bytes, find_asf, parse_amc, parse_asf

HDM05 = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "hdm05"
HDM05 = pathlib.Path(os.environ.get("ROOTMOTION_HDM05", HDM05))
needs_hdm05 = pytest.mark.skipif(not (HDM05 / "labels.csv").is_file(), reason=f"HDM05 data not found at {HDM05} (set ROOTMOTION_HDM05)")

UNIT = 2.54 / 0.45  # cm per file unit at ":units length 0.45"

# A tiny skeleton whose world positions are easy by hand: a root with a rotation, a hip bone
# without dof, a femur whose only dof (rx) turns about the world's Y axis because its
# ``axis`` is turned 90 degrees about Z, and a 3-dof spine. Lengths are in units of 1/0.45
# inch: 4.5 units = 25.4 cm, 9 = 50.8 cm, 0.9 = 5.08 cm. CRLF, tabs and a comment on purpose.
TINY_ASF = (
    "# made by hand\r\n"
    ":version 1.10\r\n"
    ":name tiny\r\n"
    ":units\r\n"
    "  mass 1.0\r\n"
    "  length 0.45\r\n"
    "  angle deg\r\n"
    ":documentation\r\n"
    "   anything at all\r\n"
    ":root\r\n"
    "   order TX TY TZ RX RY RZ\r\n"
    "   axis XYZ\r\n"
    "   position 0 0 0\r\n"
    "   orientation 0 0 0\r\n"
    ":bonedata\r\n"
    "  begin\r\n"
    "     id 1\r\n"
    "     name hip\r\n"
    "     direction 0 -1 0\r\n"
    "     length 4.5\r\n"
    "     axis 0 0 0  XYZ\r\n"
    "  end\r\n"
    "  begin\r\n"
    "     id 2\r\n"
    "     name femur\r\n"
    "     direction 1 0 0\r\n"
    "     length 9\r\n"
    "\taxis 0 0 90 XYZ\r\n"
    "    dof rx\r\n"
    "    limits (-180.0 180.0)\r\n"
    "  end\r\n"
    "  begin\r\n"
    "     id 3\r\n"
    "     name spine\r\n"
    "     direction 0 1 0\r\n"
    "     length 0.9\r\n"
    "     axis 0 0 0 XYZ\r\n"
    "    dof rx ry rz\r\n"
    "    limits (-inf inf)\r\n"
    "           (-90 90)\r\n"
    "           (-90.0 90.0)\r\n"
    "  end\r\n"
    ":hierarchy\r\n"
    "  begin\r\n"
    "    root hip spine\r\n"
    "    hip femur\r\n"
    "  end\r\n"
)
TINY_AMC = (
    "#!OML:ASF tiny.asf\r\n"
    ":FULLY-SPECIFIED\r\n"
    ":DEGREES\r\n"
    "1\r\n"
    "root 1 2 3 0 90 0\r\n"
    "femur 90\r\n"
    "spine 0 0 90\r\n"
    "2\r\n"
    "spine 0 0 90\r\n"  # bones in another order
    "root 1 2 3 0 90 0\r\n"
    "femur 0\r\n"
    "3\r\n"
    "root\t1.5 2 3 0 1080 0\r\n"
    "femur -45\r\n"
    "spine 10 -20 30\r\n"
)


def tiny():
    return parse_amc(TINY_AMC, parse_asf(TINY_ASF))


def test_known_world_positions():
    motion = tiny()
    assert motion.joint_names == ["root", "hip", "femur", "femur_end", "spine", "spine_end"]
    assert list(motion.parents) == [-1, 0, 1, 2, 0, 4]
    assert motion.root == 0 and motion.fps == 120.0 and motion.num_frames == 3
    assert motion.source.cm_per_unit == pytest.approx(5.644444, abs=1e-6)
    # offsets: the parent bone's direction * length, in cm; the root's children start at the root
    np.testing.assert_allclose(motion.offsets, [[0, 0, 0], [0, 0, 0], [0, -25.4, 0], [50.8, 0, 0], [0, 0, 0], [0, 5.08, 0]], atol=1e-12)
    p0 = np.array([1, 2, 3]) * UNIT
    positions = motion.global_positions()
    # frame 1: root turned 90 degrees about Y; femur rx 90 is a turn about Y (axis turned about Z);
    # the spine's rz 90 points it along -X, which the root turns to +Z
    expected = [p0, p0, p0 + [0, -25.4, 0], p0 + [-50.8, -25.4, 0], p0, p0 + [0, 0, 5.08]]
    np.testing.assert_allclose(positions[0], expected, atol=1e-9)
    # frame 2: the femur at rest along +X, turned by the root to -Z
    np.testing.assert_allclose(positions[1, 3], p0 + [0, -25.4, -50.8], atol=1e-9)
    # frame 3: 1080 degrees about Y is no turn at all; femur -45 about the world's Y
    p2 = np.array([1.5, 2, 3]) * UNIT
    np.testing.assert_allclose(positions[2, 3], p2 + [0, -25.4, 0] + 50.8 * np.array([np.cos(np.pi / 4), 0, np.sin(np.pi / 4)]), atol=1e-9)
    # the femur's local rotation is C Rx C^-1 with C = Rz(90): a turn about Y
    assert_same_rotation(motion.rotations[0, 2], Rotation.from_euler("y", 90, degrees=True).as_quat(scalar_first=True), 1e-12)
    # the spine's rx ry rz: Rz Ry Rx
    spine = Rotation.from_euler("xyz", [10, -20, 30], degrees=True).as_quat(scalar_first=True)  # extrinsic: Rz Ry Rx
    assert_same_rotation(motion.rotations[2, 4], spine, 1e-12)
    # bones without dof and end joints do not turn
    np.testing.assert_array_equal(motion.rotations[:, [1, 3, 5]], np.broadcast_to([1.0, 0, 0, 0], (3, 3, 4)))


def test_radians_and_units_from_the_files():
    asf = TINY_ASF.replace("length 0.45", "length 1").replace("angle deg", "angle rad").replace("axis 0 0 90 XYZ", f"axis 0 0 {np.pi / 2!r} XYZ")
    amc = TINY_AMC.replace(":DEGREES", ":RADIANS").replace("femur 90", f"femur {np.pi / 2!r}").replace("0 90 0", f"0 {np.pi / 2!r} 0")
    motion = parse_amc(amc, parse_asf(asf))
    p0 = np.array([1, 2, 3]) * 2.54  # one unit is an inch
    np.testing.assert_allclose(motion.global_positions()[0, 3], p0 + np.array([-9, -4.5, 0]) * 2.54, atol=1e-9)
    # without :DEGREES or :RADIANS the AMC follows the ASF's angle unit
    amc = amc.replace(":RADIANS\r\n", "")
    np.testing.assert_allclose(parse_amc(amc, parse_asf(asf)).global_positions()[0], motion.global_positions()[0], atol=1e-12)


def test_root_orientation_and_axis_order_follow_the_bone_rule():
    # root: C from orientation; M from order (rotation entries applied in their order)
    asf = TINY_ASF.replace("order TX TY TZ RX RY RZ", "order RZ TX RX TY TZ RY").replace("orientation 0 0 0", "orientation 0 0 90")
    amc = TINY_AMC.replace("root 1 2 3 0 90 0", "root 0 1 0 2 3 90")  # rz=0, tx=1, rx=0, ty=2, tz=3, ry=90
    motion = parse_amc(amc, parse_asf(asf))
    np.testing.assert_allclose(motion.root_positions[0], np.array([1, 2, 3]) * UNIT)
    c = Rotation.from_euler("z", 90, degrees=True)
    expected = c * Rotation.from_euler("y", 90, degrees=True) * c.inv()
    assert_same_rotation(motion.rotations[0, 0], expected.as_quat(scalar_first=True), 1e-12)
    # an axis written in another order pairs each angle with its letter, the first applied first
    asf = TINY_ASF.replace("axis 0 0 90 XYZ", "axis 90 30 0 ZXY")
    c = Rotation.from_euler("zxy", [90, 30, 0], degrees=True)  # extrinsic: Z first
    femur = parse_amc(TINY_AMC, parse_asf(asf)).rotations[0, 2]
    assert_same_rotation(femur, (c * Rotation.from_euler("x", 90, degrees=True) * c.inv()).as_quat(scalar_first=True), 1e-12)


# -- an independent reference: the Acclaim rule with rotation matrices, bone by bone ---------


def reference_positions(asf_text, frames):
    """World start and end of every bone, per frame, computed the way CMU's and
    AMCParser's code walk the skeleton: W_bone = W_parent C M C^-1, end = start + W len dir."""
    skeleton = parse_asf(asf_text)
    cm = skeleton.cm_per_unit
    result = []
    for frame in frames:
        values = frame["root"]
        order = skeleton.root_order
        position = np.array([values[order.index(c)] if c in order else skeleton.root_position[i] for i, c in enumerate(("tx", "ty", "tz"))])
        rotations = [c for c in order if c.startswith("r")]
        m = Rotation.from_euler("".join(c[1] for c in rotations), [values[order.index(c)] * frame["scale"] for c in rotations]) if rotations else Rotation.identity()
        c = Rotation.from_euler(skeleton.root_axis.lower(), skeleton.root_orientation)
        world = {"root": (c * m * c.inv()).as_matrix()}
        start = {"root": position * cm}
        end = {"root": position * cm}
        stack = ["root"]
        while stack:
            parent = stack.pop()
            for name in skeleton.children.get(parent, []):
                bone = skeleton.bone(name)
                c = Rotation.from_euler(bone.axis_order.lower(), bone.axis)
                m = Rotation.from_euler("".join(d[1] for d in bone.dof), np.array(frame[name]) * frame["scale"]) if bone.dof else Rotation.identity()
                world[name] = world[parent] @ (c * m * c.inv()).as_matrix()
                start[name] = end[parent]
                norm = np.linalg.norm(bone.direction)
                vector = bone.direction / norm * bone.length if norm else np.zeros(3)
                end[name] = start[name] + world[name] @ vector * cm
                stack.append(name)
        result.append((start, end))
    return result


def check_against_reference(motion, asf_text, frames):
    positions = motion.global_positions()
    for t, (start, end) in enumerate(reference_positions(asf_text, frames)):
        for j, name in enumerate(motion.joint_names):
            expected = end[name[: -len("_end")]] if motion.source.joint_bones[j] is None else start[name]
            np.testing.assert_allclose(positions[t, j], expected, atol=1e-7, err_msg=f"frame {t} joint {name}")


def test_tiny_matches_the_reference():
    frames = [
        {"root": [1, 2, 3, 0, 90, 0], "femur": [90], "spine": [0, 0, 90], "scale": np.pi / 180},
        {"root": [1, 2, 3, 0, 90, 0], "femur": [0], "spine": [0, 0, 90], "scale": np.pi / 180},
        {"root": [1.5, 2, 3, 0, 1080, 0], "femur": [-45], "spine": [10, -20, 30], "scale": np.pi / 180},
    ]
    check_against_reference(tiny(), TINY_ASF, frames)


# -- random valid files ------------------------------------------------------------------------

AXES = st.permutations(["X", "Y", "Z"]).map("".join)


@st.composite
def skeletons(draw):
    count = draw(st.integers(1, 6))
    bones = []
    for i in range(count):
        direction = draw(st.lists(st.floats(-1, 1, allow_nan=False), min_size=3, max_size=3))
        dof = draw(st.permutations(["rx", "ry", "rz"]))[: draw(st.integers(0, 3))]
        bones.append({
            "name": f"b{i}",
            "parent": draw(st.sampled_from(["root"] + [f"b{k}" for k in range(i)])),
            "direction": direction,
            "length": draw(st.floats(0, 20, allow_nan=False)),
            "axis": draw(st.lists(st.floats(-180, 180, allow_nan=False), min_size=3, max_size=3)),
            "axis_order": draw(AXES),
            "dof": dof,
        })
    root_order = draw(st.permutations(["TX", "TY", "TZ", "RX", "RY", "RZ"]))
    radians = draw(st.booleans())
    orientation = draw(st.lists(st.floats(-180, 180, allow_nan=False), min_size=3, max_size=3))
    return {"bones": bones, "root_order": root_order, "root_axis": draw(AXES), "orientation": orientation,
            "length": draw(st.sampled_from([0.45, 1.0, 0.1])), "asf_radians": radians}


def asf_text(spec):
    scale = np.pi / 180 if spec["asf_radians"] else 1.0
    lines = [":version 1.10", ":name random", ":units", "  mass 1.0", f"  length {spec['length']}",
             f"  angle {'rad' if spec['asf_radians'] else 'deg'}", ":root", f"   order {' '.join(spec['root_order'])}",
             f"   axis {spec['root_axis']}", "   position 0 0 0",
             f"   orientation {' '.join(repr(a * scale) for a in spec['orientation'])}", ":bonedata"]
    for i, bone in enumerate(spec["bones"]):
        lines += ["  begin", f"    id {i + 1}", f"    name {bone['name']}", f"    direction {' '.join(map(repr, bone['direction']))}",
                  f"    length {bone['length']!r}", f"    axis {' '.join(repr(a * scale) for a in bone['axis'])} {bone['axis_order']}"]
        if bone["dof"]:
            lines += [f"    dof {' '.join(bone['dof'])}", "    limits " + "\n     ".join("(-180 180)" for _ in bone["dof"])]
        lines.append("  end")
    lines += [":hierarchy", "  begin"]
    for parent in ["root"] + [b["name"] for b in spec["bones"]]:
        kids = [b["name"] for b in spec["bones"] if b["parent"] == parent]
        if kids:
            lines.append(f"    {parent} {' '.join(kids)}")
    lines.append("  end")
    return "\n".join(lines) + "\n"


@st.composite
def clips(draw):
    spec = draw(skeletons())
    radians = draw(st.booleans())
    count = draw(st.integers(1, 4))
    angle = st.floats(-720, 720, allow_nan=False).map(lambda a: float(f"{a:.4f}"))
    shift = st.floats(-50, 50, allow_nan=False).map(lambda a: float(f"{a:.4f}"))
    scale = np.pi / 180 if radians else 1.0
    frames = []
    text = ["# random", ":FULLY-SPECIFIED", ":RADIANS" if radians else ":DEGREES"]
    first = draw(st.integers(0, 3))
    for t in range(count):
        frame = {"scale": np.pi / 180, "root": [draw(shift) if c.startswith("T") else draw(angle) * scale for c in spec["root_order"]]}
        for bone in spec["bones"]:
            frame[bone["name"]] = [draw(angle) * scale for _ in bone["dof"]]
        lines = [f"{bone} {' '.join(repr(v) for v in values)}".rstrip() for bone, values in frame.items()
                 if bone != "scale" and (values or draw(st.booleans()))]
        text += [str(first + t)] + draw(st.permutations(lines))
        frame["scale"] = 1.0 if radians else np.pi / 180
        # the reference wants angles in the AMC's unit times "scale"
        frames.append(frame)
    return spec, "\n".join(text) + "\n", frames


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(clips())
def test_random_valid_files_parse_and_match_the_reference(clip):
    spec, amc, frames = clip
    asf = asf_text(spec)
    motion = parse_amc(amc, parse_asf(asf))
    assert motion.num_frames == len(frames)
    check_against_reference(motion, asf, frames)
    # nothing changed: the file comes back byte for byte
    assert amc_bytes(motion) == amc.encode()
    # a moved root changes the root's translation only
    moved = motion.replace(root_positions=motion.root_positions + [3.0, -1.0, 2.0])
    again = parse_amc(amc_bytes(moved), parse_asf(asf))
    np.testing.assert_allclose(again.root_positions, moved.root_positions, atol=1e-5)
    np.testing.assert_array_equal(again.rotations, motion.rotations)
    # a turned root is solved back to its three rotation channels; the rest keeps its text
    turned = motion.rotations.copy()
    turned[:, 0] = quat_about("y", 0.3)
    again = parse_amc(amc_bytes(motion.replace(rotations=turned)), parse_asf(asf))
    assert_same_rotation(again.rotations[:, 0], turned[:, 0], 1e-6)
    np.testing.assert_array_equal(again.rotations[:, 1:], motion.rotations[:, 1:])


def quat_about(axis, angle):
    return Rotation.from_euler(axis, angle).as_quat(scalar_first=True)


# -- writing ---------------------------------------------------------------------------------------


@pytest.fixture
def tiny_files(tmp_path):
    (tmp_path / "tiny.asf").write_bytes(TINY_ASF.encode())
    amc = tmp_path / "tiny_01.amc"
    amc.write_bytes(TINY_AMC.encode())
    return amc


def test_load_and_save_round_trip(tiny_files, tmp_path):
    motion = rootmotion.load(tiny_files)
    assert motion.name == "tiny_01" and motion.source.asf_path.endswith("tiny.asf") and motion.units == "cm"
    out = tmp_path / "out.amc.gz"
    motion.save(out)
    assert gzip.decompress(out.read_bytes()) == TINY_AMC.encode()  # byte for byte
    again = rootmotion.load(out, asf=tmp_path / "tiny.asf")
    np.testing.assert_array_equal(again.source.values, motion.source.values)
    np.testing.assert_array_equal(again.rotations, motion.rotations)
    assert (tmp_path / "tiny.asf").read_bytes() == TINY_ASF.encode()  # the ASF is never written


def test_moved_root_rewrites_only_its_translation(tiny_files, tmp_path):
    motion = rootmotion.load(tiny_files)
    moved = motion.replace(root_positions=motion.root_positions + [100, 0, -50])
    moved.save(tmp_path / "moved.amc")
    written = (tmp_path / "moved.amc").read_bytes().decode()
    old_lines, new_lines = TINY_AMC.split("\r\n"), written.split("\r\n")
    assert len(old_lines) == len(new_lines)
    for old, new in zip(old_lines, new_lines):
        if not old.startswith("root"):
            assert new == old
            continue
        old_tokens, new_tokens = old.split(), new.split()
        assert new_tokens[4:] == old_tokens[4:]  # rotations, character for character
        np.testing.assert_allclose([float(t) for t in new_tokens[1:4]], np.array([float(t) for t in old_tokens[1:4]]) + np.array([100, 0, -50]) / UNIT, atol=1e-6)
    again = rootmotion.load(tmp_path / "moved.amc", asf=tiny_files.parent / "tiny.asf")
    np.testing.assert_allclose(again.root_positions, moved.root_positions, atol=1e-5)


def test_changed_rotations_are_solved_back_to_the_dofs():
    motion = tiny()
    turned = motion.rotations.copy()
    turned[:, 4] = Rotation.from_euler("xyz", [[40, -30, 60]] * 3, degrees=True).as_quat(scalar_first=True)  # the spine
    turned[:, 2] = quat_about("y", np.deg2rad(-170))  # the femur: rx -170 (C turns X to Y)
    turned[:, 0] = Rotation.from_euler("xyz", [[0, 1070, 0]] * 3, degrees=True).as_quat(scalar_first=True)
    again = parse_amc(amc_bytes(motion.replace(rotations=turned)), parse_asf(TINY_ASF))
    np.testing.assert_allclose(again.source.values[:, 7:10], [[40, -30, 60]] * 3, atol=1e-6)
    # each angle lands nearest the value read: 190 rather than -170 where 90 was read
    np.testing.assert_allclose(again.source.values[:, 6], [190, -170, -170], atol=1e-6)
    # the root's angle lands nearest the value read: 1070 where 1080 was read, -10 where 90 was
    np.testing.assert_allclose(again.source.values[:, 3:6], [[0, -10, 0], [0, -10, 0], [0, 1070, 0]], atol=1e-6)
    assert_same_rotation(again.rotations, turned, 1e-7)
    np.testing.assert_array_equal(again.source.values[:, :3], motion.source.values[:, :3])


def test_resampled_motion_is_written_whole(tiny_files, tmp_path):
    from rootmotion.kinematics import resample

    motion = rootmotion.load(tiny_files)
    slow = resample(motion, 240)
    assert slow.num_frames == 5
    slow.save(tmp_path / "slow.amc")
    text = (tmp_path / "slow.amc").read_bytes().decode()
    assert text.startswith("#!OML:ASF tiny.asf\r\n:FULLY-SPECIFIED\r\n:DEGREES\r\n1\r\nroot ")
    again = rootmotion.load(tmp_path / "slow.amc", asf=tiny_files.parent / "tiny.asf", fps=240)
    assert again.num_frames == 5 and again.fps == 240
    np.testing.assert_allclose(again.global_positions(), slow.global_positions(), atol=1e-5)


def test_writing_refuses_what_an_amc_cannot_hold(tiny_files, tmp_path):
    motion = rootmotion.load(tiny_files)
    cases = {
        "not from ASF/AMC": motion.replace(source=None),
        "offsets differ": motion.replace(offsets=motion.offsets * 2),
        "non-finite": motion.replace(root_positions=motion.root_positions * np.nan),
        "no dof": motion.replace(rotations=np.concatenate([motion.rotations[:, :1], np.broadcast_to(quat_about("x", 0.5), (3, 1, 4)), motion.rotations[:, 2:]], axis=1)),
    }
    for expected, bad in cases.items():
        with pytest.raises(InputError, match=expected.split()[0]) as error:
            bad.save(tmp_path / "bad.amc")
        assert str(error.value).startswith(str(tmp_path / "bad.amc")) and "\n" not in str(error.value)
    assert not (tmp_path / "bad.amc").exists()
    # an AMC motion converts to BVH like any other
    motion.save(tmp_path / "tiny.bvh")
    np.testing.assert_allclose(rootmotion.load(tmp_path / "tiny.bvh").global_positions(), motion.global_positions(), atol=1e-4)


def test_an_amc_written_elsewhere_takes_its_asf_along(tiny_files, tmp_path):
    motion = rootmotion.load(tiny_files)
    moved = motion.replace(root_positions=motion.root_positions + [10, 0, 0])
    out = tmp_path / "out" / "tiny_01-root.amc.gz"
    out.parent.mkdir()
    moved.save(out)
    assert (out.parent / "tiny.asf").read_bytes() == TINY_ASF.encode()  # copied as it is, under its own name
    np.testing.assert_allclose(rootmotion.load(out).root_positions, moved.root_positions, atol=1e-5)  # reads back alone
    moved.save(out.parent / "tiny_02.amc")  # the copy is found: nothing more written
    assert sorted(p.name for p in out.parent.iterdir()) == ["tiny.asf", "tiny_01-root.amc.gz", "tiny_02.amc"]
    (tmp_path / "subject").mkdir()
    (tmp_path / "subject" / "other.asf").write_text(TINY_ASF.replace("length 9\r\n", "length 8\r\n"))
    other_subject = rootmotion.load(tiny_files, asf=tmp_path / "subject" / "other.asf")
    other_subject.save(out.parent / "other_01.amc")  # another subject's beside it, each found by its name
    assert (out.parent / "other.asf").exists() and not np.allclose(rootmotion.load(out.parent / "other_01.amc").offsets, motion.offsets)
    np.testing.assert_array_equal(rootmotion.load(out.parent / "tiny_02.amc").offsets, motion.offsets)
    other = tmp_path / "other"
    other.mkdir()
    (other / "tiny.asf").write_text(TINY_ASF.replace("length 9\r\n", "length 8\r\n"))  # another body, found first
    with pytest.raises(InputError, match="another skeleton") as error:
        moved.save(other / "tiny_01.amc")
    assert str(error.value).startswith(str(other / "tiny_01.amc")) and not (other / "tiny_01.amc").exists()


def test_in_place_writes_back_as_amc(tiny_files, tmp_path):
    from rootmotion.estimation.rootbone import to_in_place

    motion = rootmotion.load(tiny_files)
    still = to_in_place(motion.replace(root_positions=motion.root_positions + np.arange(3)[:, None] * [5.0, 1.0, 0.0]))
    still.save(tmp_path / "still.amc")
    again = rootmotion.load(tmp_path / "still.amc")
    np.testing.assert_allclose(again.root_positions[:, [0, 2]], motion.root_positions[:1, [0, 2]].repeat(3, 0), atol=1e-5)
    np.testing.assert_allclose(again.root_positions[:, 1], motion.root_positions[:, 1] + np.arange(3), atol=1e-5)  # heights kept


def test_a_clip_the_estimate_refuses_is_named_by_its_file(tiny_files, tmp_path, capsys):
    from rootmotion.cli import main
    from rootmotion.estimation.rootbone import to_root_motion

    assert main(["estimate", str(tiny_files), "-o", str(tmp_path / "out.bvh")]) == 2  # no arms: not the model's skeleton
    message = capsys.readouterr().err.strip().splitlines()[-1]
    assert message.startswith(f"{tiny_files}: skeleton is not the model's") and not (tmp_path / "out.bvh").exists()
    with pytest.raises(InputError, match="the clip's joint 'root' is the hips themselves: .*--root-bone NAME"):
        to_root_motion(rootmotion.load(tiny_files), "root")  # ASF's hips are called root


def test_interrupted_write_leaves_nothing(tiny_files, tmp_path, monkeypatch):
    motion = rootmotion.load(tiny_files)
    folder = tmp_path / "out"
    folder.mkdir()

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        motion.save(folder / "out.amc")
    assert list(folder.iterdir()) == []


# -- finding the ASF ------------------------------------------------------------------------------


def touch(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(TINY_ASF)
    return path


def test_finder_rules(tmp_path):
    amc = tmp_path / "data" / "amc" / "hop" / "HDM_mm_hop_001_120.amc"
    amc.parent.mkdir(parents=True)
    amc.write_text(TINY_AMC)
    with pytest.raises(InputError) as error:
        find_asf(amc)
    message = str(error.value)
    assert message.startswith(str(amc)) and "HDM_mm.asf" in message and "HDM_mm_hop_001_120.asf" in message and "\n" not in message
    # a sibling asf/ of an ancestor (the HDM05 layout)
    far = touch(tmp_path / "data" / "asf" / "HDM_mm.asf.gz")
    assert find_asf(amc) == str(far)
    # ../asf/ comes before it
    near = touch(tmp_path / "data" / "amc" / "asf" / "HDM_MM.ASF")
    assert find_asf(amc) == str(near)
    # the same folder before both; a longer prefix before a shorter one
    here = touch(amc.parent / "HDM_mm.asf")
    assert find_asf(amc) == str(here)
    longer = touch(amc.parent / "HDM_mm_hop.asf")
    assert find_asf(amc) == str(longer)
    # CMU naming: 02_01.amc -> 02.asf; else the only ASF in the folder
    cmu = tmp_path / "cmu" / "02_01.amc"
    cmu.parent.mkdir()
    cmu.write_text(TINY_AMC)
    lone = touch(cmu.parent / "skeleton.asf")
    assert find_asf(cmu) == str(lone)
    subject = touch(cmu.parent / "02.asf")
    assert find_asf(cmu) == str(subject)
    touch(cmu.parent / "other.asf")
    os.unlink(subject)
    with pytest.raises(InputError, match="02.asf"):
        find_asf(cmu)  # two ASF files, neither named for it
    # load() uses the finder; asf= overrides it
    motion = rootmotion.load(amc)
    assert motion.source.asf_path == str(longer)
    assert rootmotion.load(amc, asf=far).source.asf_path == str(far)
    with pytest.raises(InputError, match="no ASF skeleton found"):
        rootmotion.load(cmu)


def test_motion_suffixes():
    from rootmotion.datasets.sources import is_motion_file
    from rootmotion.formats import strip_motion_suffix

    assert is_motion_file("a/HDM_mm_x.amc.gz") and is_motion_file("02_01.AMC") and not is_motion_file("02.asf")
    assert strip_motion_suffix("walk.amc.gz") == "walk"
    with pytest.raises(InputError, match="only a skeleton"):
        rootmotion.load("02.asf")


def test_gzip_detected_by_content(tmp_path):
    (tmp_path / "tiny.asf").write_bytes(gzip.compress(TINY_ASF.encode()))
    (tmp_path / "tiny_02.amc").write_bytes(gzip.compress(TINY_AMC.encode()))
    assert rootmotion.load(tmp_path / "tiny_02.amc").num_frames == 3


def test_fps_override():
    assert parse_amc(TINY_AMC, parse_asf(TINY_ASF), fps=60).fps == 60
    with pytest.raises(InputError, match="fps"):
        parse_amc(TINY_AMC, parse_asf(TINY_ASF), fps=0)


# -- bad input ----------------------------------------------------------------------------------------

BAD_AMC = {
    "empty": ("", "empty file"),
    "whitespace": ("\n \n", "empty file"),
    "binary": ("\x00\x01\x02garbage", "binary"),
    "not amc": ("hello world\n", "line 1: 'hello' before the first frame number (no frame numbers"),
    "header only": (":FULLY-SPECIFIED\r\n:DEGREES\r\n", "no frames"),
    "unknown bone": (TINY_AMC.replace("femur 0", "knee 0"), "line 11: unknown bone 'knee'"),
    "too few values": (TINY_AMC.replace("spine 10 -20 30", "spine 10 -20"), "line 15: spine has 2 values, the ASF gives it 3 (rx ry rz)"),
    "too many values": (TINY_AMC.replace("femur 90", "femur 90 1"), "line 6: femur has 2 values"),
    "root values": (TINY_AMC.replace("root 1 2 3 0 90 0", "root 1 2 3 0 90"), "line 5: root has 5 values"),
    "nan": (TINY_AMC.replace("femur -45", "femur nan"), "line 14: NaN or infinite value 'nan'"),
    "inf": (TINY_AMC.replace("femur -45", "femur -inf"), "line 14: NaN or infinite"),
    "overflow": (TINY_AMC.replace("femur -45", "femur 1e400"), "line 14: value 1e400 is out of range"),
    "absurd": (TINY_AMC.replace("femur -45", "femur 1e308"), "line 14: value 1e308 is out of range (magnitude over 1e+07 in file units)"),
    "not a number": (TINY_AMC.replace("femur -45", "femur 4x5"), "line 14: not a number: '4x5'"),
    "underscore": (TINY_AMC.replace("femur -45", "femur 4_5"), "line 14: not a number: '4_5'"),
    "two signs": (TINY_AMC.replace("femur -45", "femur 4-5"), "line 14: not a number: '4-5'"),
    "out of order": (TINY_AMC.replace("\r\n3\r\n", "\r\n5\r\n"), "line 12: frame number 5 after 2"),
    "backwards": (TINY_AMC.replace("\r\n2\r\n", "\r\n0\r\n"), "line 8: frame number 0 after 1"),
    "duplicate bone": (TINY_AMC.replace("femur 0\r\n", "femur 0\r\nfemur 1\r\n"), "line 12: femur appears twice in frame 2"),
    "missing bone": (TINY_AMC.replace("femur 0\r\n", ""), "line 8: frame 2 has no line for femur"),
    "truncated": (TINY_AMC.rsplit("spine", 1)[0], "line 12: frame 3 has no line for spine (truncated file?)"),
    "bone before frame": (TINY_AMC.replace(":DEGREES\r\n", ":DEGREES\r\nroot 1 2 3 4 5 6\r\n"), "line 4: 'root' before the first frame number"),
    "frame with values": (TINY_AMC.replace("\r\n2\r\n", "\r\n2 5\r\n"), "line 8: a frame number must be alone"),
    "fraction frame": (TINY_AMC.replace("\r\n2\r\n", "\r\n2.5\r\n"), "line 8: expected a frame number (a whole number) or a bone name, found '2.5'"),
}


@pytest.mark.parametrize("case", sorted(BAD_AMC))
def test_bad_amc_names_file_line_and_problem(case, tmp_path):
    text, expected = BAD_AMC[case]
    (tmp_path / "tiny.asf").write_text(TINY_ASF)
    path = tmp_path / "tiny_bad.amc"
    path.write_bytes(text.encode("latin-1"))
    with pytest.raises(InputError) as error:
        rootmotion.load(path)
    message = str(error.value)
    assert message.startswith(str(path)), message
    assert expected in message, message
    assert "\n" not in message


BAD_ASF = {
    "empty": ("", "empty file"),
    "binary": ("\x00\x01garbage", "binary"),
    "no bonedata": (TINY_ASF.split(":bonedata")[0], "no :bonedata section"),
    "no hierarchy": (TINY_ASF.split(":hierarchy")[0], "no :hierarchy section"),
    "no root": (TINY_ASF.replace(":root", ":rot"), "no :root section"),
    "unfinished bone": (TINY_ASF.split("  end\r\n  begin\r\n     id 3")[0] + "\r\n", "line 30: bone starting on line 23 has no 'end'"),
    "no length": (TINY_ASF.replace("     length 9\r\n", ""), "bone starting on line 23 has no length"),
    "bad direction": (TINY_ASF.replace("direction 1 0 0", "direction 1 0"), "line 26: direction needs 3 numbers, found 2"),
    "nan length": (TINY_ASF.replace("length 9", "length nan"), "line 27: length has a NaN or infinite value"),
    "absurd length": (TINY_ASF.replace("length 9", "length 1e308"), "line 27: length: value 1e308 is out of range"),
    "not a number": (TINY_ASF.replace("length 9", "length nine"), "line 27: length has a value that is not a number: 'nine'"),
    "bad axis order": (TINY_ASF.replace("0 0 90 XYZ", "0 0 90 XXZ"), "line 28: axis order must be three distinct axes"),
    "translation dof": (TINY_ASF.replace("dof rx\r\n", "dof rx tx\r\n"), "line 29: dof tx (bone translation or stretch) is not supported"),
    "unknown dof": (TINY_ASF.replace("dof rx\r\n", "dof rw\r\n"), "line 29: unknown dof 'rw'"),
    "unknown hierarchy bone": (TINY_ASF.replace("hip femur", "hip knee"), "line 46: unknown bone 'knee' in :hierarchy"),
    "two parents": (TINY_ASF.replace("hip femur", "hip femur\r\n    spine femur"), "line 47: bone 'femur' has two parents"),
    "orphan": (TINY_ASF.replace("    hip femur\r\n", ""), "bone 'femur' is not below the root"),
    "duplicate name": (TINY_ASF.replace("name spine", "name femur"), "bone name 'femur' is used twice"),
    "bone named root": (TINY_ASF.replace("name spine", "name root"), "bone name 'root' is reserved"),
    "unknown root channel": (TINY_ASF.replace("order TX TY TZ RX RY RZ", "order TX TY TZ RX RY RW"), "line 11: root order has an unknown channel 'rw'"),
    "bad units": (TINY_ASF.replace("length 0.45", "length -1"), "line 6: units length must be positive"),
    "bad angle unit": (TINY_ASF.replace("angle deg", "angle grad"), "line 7: angle unit must be deg or rad"),
    "open hierarchy": (TINY_ASF.rsplit("  end", 1)[0], "the :hierarchy section has no 'end'"),
}


@pytest.mark.parametrize("case", sorted(BAD_ASF))
def test_bad_asf_names_file_line_and_problem(case, tmp_path):
    text, expected = BAD_ASF[case]
    asf = tmp_path / "tiny.asf"
    asf.write_bytes(text.encode("latin-1"))
    (tmp_path / "tiny_01.amc").write_text(TINY_AMC)
    with pytest.raises(InputError) as error:
        rootmotion.load(tmp_path / "tiny_01.amc")
    message = str(error.value)
    assert message.startswith(str(asf)), message
    assert expected in message, message
    assert "\n" not in message


def mutations(text):
    """Byte-level damage to a valid file: cuts, insertions, replacements, deletions."""
    data = text.encode()
    position = st.integers(0, len(data))
    junk = st.binary(min_size=1, max_size=8) | st.sampled_from([b"nan", b"\n", b"-", b"e", b"1e308", b"root", b"femur", b"7\n", b"_", b":", b"#", b"begin", b"end", b"dof rx"])
    cut = position.map(lambda i: data[:i])
    insert = st.tuples(position, junk).map(lambda a: data[: a[0]] + a[1] + data[a[0]:])
    replace = st.tuples(position, junk).map(lambda a: data[: a[0]] + a[1] + data[a[0] + len(a[1]):])
    delete = st.tuples(position, st.integers(1, 20)).map(lambda a: data[: a[0]] + data[a[0] + a[1]:])
    return cut | insert | replace | delete | st.binary(max_size=200)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutations(TINY_AMC))
def test_fuzz_amc_only_input_errors_escape(data):
    skeleton = parse_asf(TINY_ASF)
    try:
        motion = parse_amc(data, skeleton)
    except InputError as error:
        assert str(error) and "\n" not in str(error)
        return
    assert amc_bytes(motion) == data  # whatever parses writes back as it was
    again = parse_amc(amc_bytes(motion.replace(root_positions=motion.root_positions + 1.0)), skeleton)
    assert again.num_frames == motion.num_frames


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutations(TINY_ASF))
def test_fuzz_asf_only_input_errors_escape(data):
    try:
        skeleton = parse_asf(data)
        motion = parse_amc(TINY_AMC, skeleton)
    except InputError as error:
        assert str(error) and "\n" not in str(error)
        return
    assert np.isfinite(motion.global_positions()).all()


# -- the shared HDM05 clips ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def hdm05():
    rows = list(csv.DictReader(open(HDM05 / "labels.csv")))
    started = time.perf_counter()
    motions = [rootmotion.load(HDM05 / row["file"], fps=float(row["fps"])) for row in rows]
    seconds = time.perf_counter() - started
    return rows, motions, seconds


@needs_hdm05
def test_hdm05_every_clip_reads(hdm05):
    rows, motions, seconds = hdm05
    assert len(rows) == 287
    size = 0
    for row, motion in zip(rows, motions):
        assert motion.num_frames == int(row["frames"]), row["file"]
        assert motion.fps == 120.0
        assert motion.source.cm_per_unit == pytest.approx(float(row["cm_per_unit"]), abs=1e-4)
        assert os.path.basename(motion.source.asf_path) == os.path.basename(row["asf_file"])
        assert len(motion.joint_names) == 38 and np.isfinite(motion.rotations).all()
        assert amc_bytes(motion) == motion.source.header + motion.source.body == gzip.decompress((HDM05 / row["file"]).read_bytes())
        size += len(motion.source.header) + len(motion.source.body)
    assert size > 50e6  # about 56 MB of AMC text, all of it read


@needs_hdm05
def test_hdm05_standing_height_and_gravity(hdm05):
    rows, motions, _ = hdm05
    standing, accelerations = [], []
    for row, motion in zip(rows, motions):
        positions = motion.global_positions()
        feet = [j for j, name in enumerate(motion.joint_names) if "foot" in name or "toe" in name]
        lowest = positions[:, feet, 1].min(axis=1)
        if row["content"] in ("exercise", "everyday", "sports"):  # each begins standing
            standing.append(positions[0, 0, 1] - lowest[0])
        if row["content"] == "jump":  # flight phases: both feet 5 cm above the floor for 12 frames or more
            airborne = lowest > np.percentile(lowest, 2) + 5.0
            edges = np.flatnonzero(np.diff(np.concatenate([[0], airborne.astype(int), [0]])))
            for start, stop in zip(edges[::2], edges[1::2]):
                if stop - start >= 12:
                    height = positions[start + 2 : stop - 2, 0, 1] / 100.0
                    accelerations.append(-2 * np.polyfit(np.arange(len(height)) / motion.fps, height, 2)[0])
    assert np.median(standing) == pytest.approx(95.1, abs=2.0)  # README: 95.1 cm; measured 94.7
    assert len(accelerations) >= 30  # README: 38 flight phases; found 39
    assert np.median(accelerations) == pytest.approx(9.81, rel=0.15)  # measured 9.27 m/s² at 120 fps


@needs_hdm05
def test_hdm05_matches_the_reference_and_writes_back(hdm05, tmp_path):
    rows, motions, _ = hdm05
    index = next(i for i, row in enumerate(rows) if row["content"] == "jump")
    motion = motions[index]
    asf = gzip.decompress(open(motion.source.asf_path, "rb").read()).decode("latin-1")
    skeleton = motion.source.skeleton
    frames = []
    for t in range(0, motion.num_frames, 37):
        frame = {"scale": np.pi / 180}
        for (bone, _), value in zip(motion.source.columns, motion.source.values[t]):
            frame.setdefault(bone, []).append(value)
        frames.append(frame)
    picked = motion.frames(0, motion.num_frames)
    picked = picked.replace(rotations=motion.rotations[::37], root_positions=motion.root_positions[::37])
    check_against_reference(picked, asf, frames)
    assert skeleton.cm_per_unit == pytest.approx(5.6444, abs=1e-4)
    # the estimate's kind of change: the root moves, nothing else does
    moved = motion.replace(root_positions=motion.root_positions * [1, 0, 1] + [0, 90, 0])
    moved.save(tmp_path / "moved.amc.gz")
    again = rootmotion.load(tmp_path / "moved.amc.gz", asf=motion.source.asf_path)
    np.testing.assert_allclose(again.root_positions, moved.root_positions, atol=1e-4)
    np.testing.assert_array_equal(again.source.values[:, 3:], motion.source.values[:, 3:])


def test_an_amc_away_from_its_asf_is_read_with_asf_on_every_command(tiny_files, tmp_path, capsys):
    """Where no ASF is found, the refusal names --asf FILE; inspect, in-place, plot and render take it."""
    from rootmotion.cli import main

    away = tmp_path / "elsewhere" / "take.amc"
    away.parent.mkdir()
    away.write_bytes(tiny_files.read_bytes())
    (tmp_path / "tiny.asf").rename(tmp_path / "skeleton.asf")  # a lone ASF beside the first would be found
    assert main(["inspect", str(away)]) == 2
    assert "--asf FILE" in capsys.readouterr().err
    asf = str(tmp_path / "skeleton.asf")
    assert main(["inspect", str(away), "--asf", asf]) == 0
    assert "3 frames" in capsys.readouterr().out
    assert main(["in-place", str(away), "--asf", asf, "-o", str(tmp_path / "still.amc")]) == 0
    assert rootmotion.load(tmp_path / "still.amc", asf=asf).num_frames == 3
    pytest.importorskip("matplotlib")
    assert main(["plot", str(away), "--asf", asf, "--compare", str(away), "-o", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").stat().st_size > 0
    assert main(["render", str(away), "--asf", asf, "-o", str(tmp_path / "r.gif"), "--quiet"]) == 0
    assert (tmp_path / "r.gif").stat().st_size > 0


@needs_hdm05
def test_estimate_takes_asf_for_an_amc_away_from_its_skeleton(tmp_path, capsys):
    from rootmotion.cli import main

    row = next(csv.DictReader(open(HDM05 / "labels.csv")))
    amc = tmp_path / os.path.basename(row["file"])
    amc.write_bytes((HDM05 / row["file"]).read_bytes())
    assert main(["estimate", str(amc), "-o", str(tmp_path / "out.bvh")]) == 2
    assert "--asf FILE" in capsys.readouterr().err
    asf = str(HDM05 / row["asf_file"])
    assert main(["estimate", str(amc), "--asf", asf, "-o", str(tmp_path / "out.bvh"), "--fps", row["fps"]]) == 0
    estimated = rootmotion.load(tmp_path / "out.bvh")
    assert estimated.num_frames == int(row["frames"]) and np.isfinite(estimated.root_positions).all()
