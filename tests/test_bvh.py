import gzip
import warnings

import numpy as np
import pytest
from conftest import SAMPLE_BVH, assert_same_rotation
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import rootmotion
from rootmotion import InputError
from rootmotion.formats.bvh import format_bvh, parse_bvh


def test_reads_mixed_layout(sample_bvh):
    motion = rootmotion.load(sample_bvh)
    assert motion.joint_names == ["mixamorig:Hips", "Left Leg", "Spine"]
    assert list(motion.parents) == [-1, 0, 0]
    assert motion.root == 0 and motion.num_frames == 3 and motion.fps == 30.0
    assert motion.name == "sample"
    np.testing.assert_allclose(motion.root_positions, [[1, 90, 2], [2, 91, 3], [3, 92, 4]])
    # Spine's position channels (Z X Y order) replace its OFFSET
    np.testing.assert_allclose(motion.offsets[2], [0, 20, 0])
    # root: Z X Y intrinsic; Left Leg: X Y Z; Spine: Y Z X
    expected_root = Rotation.from_euler("ZXY", [10, 20, 30], degrees=True).as_quat(scalar_first=True)
    assert_same_rotation(motion.rotations[0, 0], expected_root, 1e-12)
    expected_leg = Rotation.from_euler("XYZ", [5, 1, 0], degrees=True).as_quat(scalar_first=True)
    assert_same_rotation(motion.rotations[1, 1], expected_leg, 1e-12)
    expected_spine = Rotation.from_euler("YZX", [15, 2, 1], degrees=True).as_quat(scalar_first=True)
    assert_same_rotation(motion.rotations[1, 2], expected_spine, 1e-12)
    # FK of the leg joint, by hand
    root = Rotation.from_quat(motion.rotations[0, 0], scalar_first=True)
    np.testing.assert_allclose(motion.global_positions()[0, 1], [1, 90, 2] + root.apply([10, -40, 0]), atol=1e-9)


def test_round_trip_keeps_hierarchy_and_channels(sample_bvh, tmp_path):
    motion = rootmotion.load(sample_bvh)
    out = tmp_path / "out.bvh.gz"
    motion.save(out)
    assert gzip.decompress(out.read_bytes()).startswith(b"HIERARCHY")
    again = rootmotion.load(out)
    assert again.joint_names == motion.joint_names
    assert again.source.channels == motion.source.channels
    np.testing.assert_array_equal(again.source.values, motion.source.values)
    np.testing.assert_allclose(again.global_positions(), motion.global_positions(), atol=1e-4)
    assert [len(s) for s in again.source.end_sites.values()] == [1, 1]


def test_writing_changes_only_what_changed(sample_bvh, tmp_path):
    motion = rootmotion.load(sample_bvh)
    moved = motion.replace(root_positions=motion.root_positions + [100, 0, -50])
    moved.save(tmp_path / "moved.bvh")
    values = rootmotion.load(tmp_path / "moved.bvh").source.values
    original = motion.source.values
    np.testing.assert_allclose(values[:, :3], original[:, :3] + [100, 0, -50])
    np.testing.assert_array_equal(values[:, 3:], original[:, 3:])
    # a changed rotation is written in the joint's own channel order
    turned = motion.rotations.copy()
    turned[:, 1] = Rotation.from_euler("XYZ", [[40, -30, 60]] * 3, degrees=True).as_quat(scalar_first=True)
    motion.replace(rotations=turned).save(tmp_path / "turned.bvh")
    values = rootmotion.load(tmp_path / "turned.bvh").source.values
    np.testing.assert_allclose(values[:, 6:9], [[40, -30, 60]] * 3, atol=1e-6)
    np.testing.assert_array_equal(values[:, 9:], original[:, 9:])


def test_motion_without_bvh_source_writes(sample_bvh, tmp_path):
    motion = rootmotion.load(sample_bvh).replace(source=None)
    motion.save(tmp_path / "plain.bvh")
    again = rootmotion.load(tmp_path / "plain.bvh")
    np.testing.assert_allclose(again.global_positions(), motion.global_positions(), atol=1e-4)


def test_a_motion_whose_joints_are_not_depth_first_writes_each_joint_with_its_own_channels(tmp_path):
    # parents first but breadth-first: Hips, both thighs, both shins, both feet
    names = ["Hips", "UpperLeg_L", "UpperLeg_R", "LowerLeg_L", "LowerLeg_R", "Foot_L", "Foot_R"]
    parents = np.array([-1, 0, 0, 1, 2, 3, 4])
    offsets = np.array([[0, 90, 0], [10, 0, 0], [-10, 0, 0], [0, -40, 0], [0, -40, 0], [0, -40, 5], [0, -40, 5]], float)
    rng = np.random.default_rng(0)
    rotations = Rotation.from_rotvec(rng.normal(scale=0.5, size=(5 * 7, 3))).as_quat(scalar_first=True).reshape(5, 7, 4)
    root_positions = rng.normal(scale=10, size=(5, 3)) + [0, 90, 0]
    motion = rootmotion.Motion(fps=30.0, joint_names=names, parents=parents, offsets=offsets, rotations=rotations,
                               root_positions=root_positions)
    motion.save(tmp_path / "breadth.bvh")
    again = rootmotion.load(tmp_path / "breadth.bvh")
    assert again.joint_names == ["Hips", "UpperLeg_L", "LowerLeg_L", "Foot_L", "UpperLeg_R", "LowerLeg_R", "Foot_R"]
    order = [names.index(name) for name in again.joint_names]
    np.testing.assert_allclose(again.global_positions(), motion.global_positions()[:, order], atol=1e-4)


def test_resampled_motion_writes_with_same_layout(sample_bvh, tmp_path):
    from rootmotion.kinematics import resample

    up = resample(rootmotion.load(sample_bvh), 60)
    up.save(tmp_path / "up.bvh")
    again = rootmotion.load(tmp_path / "up.bvh")
    assert again.num_frames == 5 and again.fps == 60
    np.testing.assert_allclose(again.global_positions(), up.global_positions(), atol=1e-4)


def test_root_below_static_top_joint():
    text = (
        "HIERARCHY\nROOT top\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        "JOINT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        "End Site\n{\nOFFSET 0 10 0\n}\n}\n}\nMOTION\nFrames: 2\nFrame Time: 0.01\n"
        "0 0 0 0 0 0 1 90 0 5 0 0\n0 0 0 0 0 0 2 91 0 6 0 0\n"
    )
    motion = parse_bvh(text)
    assert motion.root == 1 and motion.fps == 100
    np.testing.assert_allclose(motion.root_positions[:, 1], [90, 91])


def test_gzip_detected_by_content(tmp_path):
    path = tmp_path / "plain-name.bvh"
    path.write_bytes(gzip.compress(SAMPLE_BVH.encode()))
    assert rootmotion.load(path).num_frames == 3


BAD_FILES = {
    "truncated MOTION": (SAMPLE_BVH.rsplit("\r\n", 2)[0][:-6], "truncated"),
    "wrong value count": (SAMPLE_BVH.replace("2 91 3 11", "2 91 3"), "line 28: frame has 14 values, expected 15"),
    "NaN": (SAMPLE_BVH.replace("2 91 3", "2 nan 3"), "line 28: NaN or infinite"),
    "infinite": (SAMPLE_BVH.replace("2 91 3", "2 inf 3"), "line 28"),
    "not a number": (SAMPLE_BVH.replace("2 91 3", "2 9x1 3"), "line 28: not a number: '9x1'"),
    "zero frames": (SAMPLE_BVH.replace("Frames: 3", "Frames: 0").split("Frame Time")[0] + "Frame Time: 0.03\r\n", "zero frames"),
    "unknown channel": (SAMPLE_BVH.replace("Xrotation Yrotation Zrotation", "Xrotation Yrotation Wrotation"), "line 9: unknown channel name 'Wrotation'"),
    "unbalanced open": (SAMPLE_BVH.replace("\t}\r\n}\r\nMOTION", "\t}\r\nMOTION"), "unbalanced braces"),
    "unbalanced close": (SAMPLE_BVH.replace("\t}\r\n}\r\n", "\t}\r\n}\r\n}\r\n"), "line 24: unbalanced braces"),
    "empty": ("", "empty file"),
    "whitespace only": ("  \n\n", "empty file"),
    "binary": ("\x00\x01\x02garbage", "binary"),
    "not bvh": ("hello world\n", "not a BVH file"),
    "no motion": (SAMPLE_BVH.split("MOTION")[0], "no MOTION"),
    "frames not a number": (SAMPLE_BVH.replace("Frames: 3", "Frames: three"), "line 25: Frames is not a whole number"),
    "bad frame time": (SAMPLE_BVH.replace("0.0333333", "-1"), "line 26: Frame Time must be positive"),
    "no frame lines": (SAMPLE_BVH.split("1 90 2")[0], "line 27: no frame lines after Frame Time (3 announced)"),
    "huge value": (SAMPLE_BVH.replace("2 91 3", "2 1e308 3"), "line 28: value 1e308 is beyond ±1e+07"),
    "huge offset": (SAMPLE_BVH.replace("OFFSET 10 -40 0", "OFFSET 10 -4e9 0"), "line 8: OFFSET has a value beyond"),
    "joint in an End Site": (SAMPLE_BVH.replace("\t\t\tOFFSET 0 -45 0", "\t\t\tJOINT x"), "line 12: JOINT inside an End Site"),
    "bad offset": (SAMPLE_BVH.replace("OFFSET 10 -40 0", "OFFSET 10 -40"), "line 8: OFFSET needs 3 numbers"),
    "channel count": (SAMPLE_BVH.replace("CHANNELS 3 X", "CHANNELS 4 X"), "line 9"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_input_names_file_line_and_problem(case, tmp_path):
    text, expected = BAD_FILES[case]
    path = tmp_path / "bad.bvh"
    path.write_bytes(text.encode("latin-1"))
    with pytest.raises(InputError) as error:
        rootmotion.load(path)
    message = str(error.value)
    assert message.startswith(str(path)), message
    assert expected in message, message
    assert "\n" not in message


def test_missing_file_and_unknown_extension(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        rootmotion.load(tmp_path / "nope.bvh")
    with pytest.raises(InputError, match="unknown motion format"):
        rootmotion.load(tmp_path / "clip.c3d")


def mutations():
    """Byte-level damage to a valid file: cuts, insertions, replacements, deletions."""
    data = SAMPLE_BVH.encode()
    position = st.integers(0, len(data))
    junk = st.binary(min_size=1, max_size=8) | st.sampled_from([b"{", b"}", b"nan", b"\n", b"\n\n", b"-", b"e", b"JOINT", b"CHANNELS 2",
                                                              b"1e308", b"9e9", b"Frames: 999999999"])
    cut = position.map(lambda i: data[:i])
    insert = st.tuples(position, junk).map(lambda a: data[: a[0]] + a[1] + data[a[0]:])
    replace = st.tuples(position, junk).map(lambda a: data[: a[0]] + a[1] + data[a[0] + len(a[1]):])
    delete = st.tuples(position, st.integers(1, 20)).map(lambda a: data[: a[0]] + data[a[0] + a[1]:])
    return cut | insert | replace | delete | st.binary(max_size=200)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutations())
def test_fuzz_only_input_errors_escape(data):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rootmotion.InputWarning)
            motion = parse_bvh(data)
    except InputError as error:
        assert str(error) and "\n" not in str(error)
        return
    # whatever parses has finite kinematics, and writes and reads back
    assert np.isfinite(motion.global_positions()).all()
    again = parse_bvh(format_bvh(motion))
    assert again.num_frames == motion.num_frames


BLENDER_READS = {  # files Blender's importer reads that a strict reader refuses
    "blank line after MOTION": (SAMPLE_BVH.replace("MOTION\r\n", "MOTION\r\n\r\n"), 3, None),
    "blank lines around Frame Time": (SAMPLE_BVH.replace("Frame Time", "\r\n \r\nFrame Time"), 3, None),
    "top-level JOINT": (SAMPLE_BVH.replace("ROOT mixamorig:Hips", "JOINT mixamorig:Hips"), 3, None),
    "Frames one less than the lines": (SAMPLE_BVH.replace("Frames: 3", "Frames: 2"), 3, "line 25: Frames says 2 but the file has 3 frame lines; read 3"),
    "Frames more than the lines": (SAMPLE_BVH.replace("Frames: 3", "Frames: 999999999"), 3, "Frames says 999999999"),
}


@pytest.mark.parametrize("case", sorted(BLENDER_READS))
def test_reads_what_blender_reads(case, sample_bvh, tmp_path):
    text, frames, warning = BLENDER_READS[case]
    path = tmp_path / "tolerated.bvh"
    path.write_bytes(text.encode())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        motion = rootmotion.load(path)
    found = [str(w.message) for w in caught if issubclass(w.category, rootmotion.InputWarning)]
    assert len(found) == (warning is not None)
    if warning:
        assert warning in found[0] and found[0].startswith(str(path)) and "\n" not in found[0]
    expected = rootmotion.load(sample_bvh)
    assert motion.num_frames == frames and motion.joint_names == expected.joint_names
    np.testing.assert_array_equal(motion.global_positions(), expected.global_positions())


def test_animated_offsets_survive_a_save_without_a_layout(sample_bvh, tmp_path):
    motion = rootmotion.load(sample_bvh)
    offsets = np.repeat(motion.offsets[None], motion.num_frames, axis=0)
    offsets[:, 1, 1] = [-40, -42, -44]  # the leg stretches
    stretched = motion.replace(offsets=offsets, source=None)
    stretched.save(tmp_path / "stretched.bvh")
    again = rootmotion.load(tmp_path / "stretched.bvh")
    np.testing.assert_allclose(again.global_positions(), stretched.global_positions(), atol=1e-6)


def test_no_file_is_written_with_non_finite_values(sample_bvh, tmp_path):
    motion = rootmotion.load(sample_bvh)
    broken = motion.root_positions.copy()
    broken[1, 0] = np.nan
    with pytest.raises(InputError, match="the root positions has non-finite values"):
        motion.replace(root_positions=broken).save(tmp_path / "out.bvh")
    assert list(tmp_path.iterdir()) == [sample_bvh]


def test_outputs_honour_the_umask(sample_bvh, tmp_path):
    import os

    previous = os.umask(0o027)
    try:
        rootmotion.load(sample_bvh).save(tmp_path / "out.bvh")
    finally:
        os.umask(previous)
    assert (tmp_path / "out.bvh").stat().st_mode & 0o777 == 0o640


def test_interrupted_write_leaves_nothing(sample_bvh, tmp_path, monkeypatch):
    import os

    motion = rootmotion.load(sample_bvh)
    tmp_path = tmp_path / "out"
    tmp_path.mkdir()
    target = tmp_path / "out.bvh"

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        motion.save(target)
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    target.write_text("previous content")
    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        motion.save(target)
    assert target.read_text() == "previous content" and len(list(tmp_path.iterdir())) == 1


def test_rotation_only_root_gets_position_channels_when_moved():
    text = (
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 90 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
        "JOINT Leg\n{\nOFFSET 0 -40 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 -40 0\n}\n}\n}\n"
        "MOTION\nFrames: 2\nFrame Time: 0.01\n0 0 0 5 0 0\n0 0 0 6 0 0\n"
    )
    motion = parse_bvh(text)
    assert format_bvh(motion).count("Xposition") == 0  # unmoved: the layout stays
    moved = motion.replace(root_positions=motion.root_positions + [[0, 0, 0], [50, 0, 0]])
    again = parse_bvh(format_bvh(moved))
    assert again.source.channels[0] == ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
    np.testing.assert_allclose(again.root_positions, [[0, 90, 0], [50, 90, 0]])
    np.testing.assert_array_equal(again.source.values[:, 3:], motion.source.values)


def test_unchanged_values_keep_their_text(sample_bvh):
    motion = rootmotion.load(sample_bvh)
    original = SAMPLE_BVH.split("Frame Time: 0.0333333\r\n")[1]
    assert format_bvh(motion).endswith(original)  # nothing changed: the frames as they were
    moved = motion.replace(root_positions=motion.root_positions + [100, 0, 0.5])
    written = format_bvh(moved).split("Frame Time: 0.0333333\n")[1].splitlines()
    for old, new in zip(original.splitlines(), written):
        old_tokens, new_tokens = old.split(), new.split()
        assert new_tokens[3:] == old_tokens[3:]  # every other value, character for character
        assert [float(t) for t in new_tokens[:3]] == [float(old_tokens[0]) + 100, float(old_tokens[1]), float(old_tokens[2]) + 0.5]


def test_joint_with_one_rotation_channel():
    text = (
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 4 Xposition Yposition Zposition Yrotation\n"
        "End Site\n{\nOFFSET 0 10 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.01\n1 2 3 90\n"
    )
    motion = parse_bvh(text)
    assert_same_rotation(motion.rotations[0, 0], Rotation.from_euler("Y", 90, degrees=True).as_quat(scalar_first=True), 1e-12)
    turned = motion.replace(rotations=quat_about_y(45.0))
    values = parse_bvh(format_bvh(turned)).source.values
    np.testing.assert_allclose(values, [[1, 2, 3, 45]], atol=1e-6)


def quat_about_y(degrees):
    return Rotation.from_euler("Y", [[degrees]], degrees=True).as_quat(scalar_first=True)[None]


def test_an_estimate_of_a_root_without_position_channels_keeps_every_offsets_text(tmp_path):
    """The root gets position channels, so the header is written anew: each OFFSET line
    still says what the file said (2.59720, not 2.5972)."""
    import re

    from rootmotion import procedural
    from rootmotion.estimation import estimate_file

    procedural.walk(seconds=2.0, fps=30.0).save(tmp_path / "walk.bvh")
    text = (tmp_path / "walk.bvh").read_text()
    header, motion = text.split("MOTION\n")
    header = header.replace("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
                            "CHANNELS 3 Zrotation Xrotation Yrotation", 1)  # the Hips, after joint_Root's 3 rotations
    header = re.sub(r"OFFSET (\S+) (\S+) (\S+)", lambda m: "OFFSET " + " ".join(f"{float(v) + 0.0002:.5f}" for v in m.groups()), header)
    lines = motion.splitlines()
    frames = [" ".join(v for i, v in enumerate(line.split()) if i not in (3, 4, 5)) for line in lines[2:]]
    (tmp_path / "rotations.bvh").write_text(header + "MOTION\n" + "\n".join(lines[:2] + frames) + "\n")
    assert "OFFSET 0.00020 90.75020 0.00020" in header
    estimate_file(tmp_path / "rotations.bvh", tmp_path / "out.bvh")
    written = (tmp_path / "out.bvh").read_text()
    assert re.findall(r"OFFSET .*", written) == re.findall(r"OFFSET .*", header)
    assert "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" in written  # the root moves now
