"""A file's unit is told from its skeleton, estimated in centimetres, written back in its own."""

import numpy as np
import pytest

from rootmotion import InputError, procedural
from rootmotion.cli import main
from rootmotion.estimation import estimate, estimate_file, resolve_estimator
from rootmotion.formats.bvh import read_bvh
from rootmotion.units import UNITS, cm_per_unit, detect_units, rest_leg_length, scaled


@pytest.fixture(scope="module")
def walk():
    return procedural.walk_clip(seconds=5.0).motion


@pytest.mark.parametrize("unit", sorted(UNITS))
def test_every_unit_is_told_from_the_skeleton(walk, unit):
    assert 70 < rest_leg_length(walk) < 100  # an adult's leg, in cm
    assert detect_units(scaled(walk, 1.0 / UNITS[unit])) == unit


def test_bodies_from_a_child_to_a_giant_stay_centimetres(walk):
    for size in (0.45, 1.0, 1.55):
        assert detect_units(scaled(walk, size)) == "cm"


def test_a_unit_the_reader_knew_is_kept_whatever_the_bodys_size(walk):
    """A reader that converted to cm (ASF/AMC, AMASS, Blender) is believed: a 25-cm leg stays
    centimetres, where in a BVH the same numbers read as inches; scaling forgets it."""
    small = scaled(walk, 0.3)
    assert cm_per_unit(small) == UNITS["inch"] and cm_per_unit(small.replace(units="cm")) == 1.0
    assert scaled(small.replace(units="cm"), 2.0).units is None


def test_a_body_no_unit_makes_human_is_refused_naming_the_option(walk):
    with pytest.raises(InputError, match="--units"):
        detect_units(scaled(walk, 1e-4))


def test_units_given_override_the_rule(walk):
    assert cm_per_unit(walk, "inch") == 2.54 and cm_per_unit(walk, 1.279) == 1.279 and cm_per_unit(walk, "1.279") == 1.279
    for bad in ("furlong", -1.0, "0"):
        with pytest.raises(InputError, match="units"):
            cm_per_unit(walk, bad)


def test_a_clip_in_metres_comes_back_in_metres_with_the_centimetre_estimate(walk, tmp_path):
    """In memory and streamed, a clip in metres is estimated as the same clip in cm and
    written in metres; --floor stays in cm, so a wrong unit puts the feet elsewhere."""
    model = resolve_estimator(None)
    in_cm = estimate(walk, model, precision="float32", floor=5.0)
    metres = scaled(walk, 0.01)
    np.testing.assert_allclose(estimate(metres, model, precision="float32", floor=5.0).root_positions * 100, in_cm.root_positions, atol=1e-6)
    metres.save(tmp_path / "metres.bvh")
    written = estimate_file(tmp_path / "metres.bvh", tmp_path / "metres-root.bvh", model, block_bytes=4000, precision="float32", floor=5.0)
    # against the clip as the file holds it, which differs from it in float32's last digits (5e-9 in the rotations)
    read_in_cm = estimate(read_bvh(tmp_path / "metres.bvh"), model, precision="float32", floor=5.0).root_positions * 100
    np.testing.assert_allclose(read_bvh(tmp_path / "metres-root.bvh").root_positions * 100, read_in_cm, atol=1e-3)
    np.testing.assert_allclose(written.root_positions, read_in_cm, atol=1e-3)  # reported in cm
    np.testing.assert_allclose(read_in_cm, in_cm.root_positions, atol=1e-3)  # heel and toe standing level stay a tie
    wrong = estimate(metres, model, precision="float32", floor=5.0, units="inch").root_positions
    assert np.abs(np.median(wrong[:, 1] * 100 - in_cm.root_positions[:, 1]) - 5.0 * (100 / 2.54 - 1)) < 0.1


def test_estimate_takes_units_on_the_command_line(walk, tmp_path, capsys):
    scaled(walk, 1 / 2.54).save(tmp_path / "inches.bvh")
    assert main(["estimate", str(tmp_path / "inches.bvh"), "-o", str(tmp_path / "told.bvh"), "--units", "inch"]) == 0
    assert main(["estimate", str(tmp_path / "inches.bvh"), "-o", str(tmp_path / "found.bvh")]) == 0
    np.testing.assert_allclose(read_bvh(tmp_path / "told.bvh").root_positions, read_bvh(tmp_path / "found.bvh").root_positions)
    assert main(["estimate", str(tmp_path / "inches.bvh"), "-o", str(tmp_path / "bad.bvh"), "--units", "furlong"]) == 2
    assert "units must be one of" in capsys.readouterr().err and not (tmp_path / "bad.bvh").exists()


def mixamo_giant(hips_height):
    """A Mixamo-named rig (no joint_Root) whose hips stand ``hips_height`` units high, walking."""
    clip = procedural.walk(seconds=2.0, fps=30.0)
    keep = [j for j, n in enumerate(clip.joint_names) if n != "joint_Root"]
    names = ["mixamorig:" + n for n in ("Hips", "Spine", "Spine1", "Neck", "Head", "LeftShoulder", "LeftArm", "LeftForeArm",
                                         "LeftHand", "RightShoulder", "RightArm", "RightForeArm", "RightHand", "LeftUpLeg",
                                         "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase")]
    parents = [max(int(clip.parents[j]) - 1, -1) for j in keep]
    factor = hips_height / clip.offsets[1, 1]
    return clip.replace(joint_names=names, parents=parents, offsets=clip.offsets[keep] * factor, rotations=clip.rotations[:, keep],
                        root_positions=clip.root_positions * factor, root=0, source=None, name="giant.bvh")


def test_a_rig_with_unusual_proportions_is_read_in_the_nearest_unit_with_a_warning_naming_its_leg(tmp_path, capsys):
    """Hips at 201 units: a leg of 179, human in no unit (cm ends at 130, mm starts at 350):
    read as centimetres, a warning naming the leg and --units; the estimate is the clip's own
    in that unit. A leg no unit brings within a factor of 2 of a human's is refused."""
    from rootmotion import InputWarning

    giant = mixamo_giant(201.0)
    assert 170 < rest_leg_length(giant) < 180
    with pytest.warns(InputWarning, match=r"giant.bvh: the rest pose's leg \(hip to ankle\) is 17\d\.?\d* long.*read as cm.*--units"):
        assert detect_units(giant) == "cm"
    with pytest.warns(InputWarning, match="read as m"):
        assert detect_units(scaled(giant, 0.012)) == "m"  # a 2.2-unit leg: a 2.2 m leg, not 12 cm of cgspeed units
    with pytest.raises(InputError, match=r"cannot tell the file's units: the rest pose's leg \(hip to ankle\) is 0.01\d+ long.*--units"):
        detect_units(scaled(giant, 1e-4))
    giant.save(tmp_path / "giant.bvh")
    assert main(["estimate", str(tmp_path / "giant.bvh"), "-o", str(tmp_path / "out.bvh")]) == 0
    err = capsys.readouterr().err
    assert "warning: " in err and "read as cm" in err and "--units" in err
    told = estimate(read_bvh(tmp_path / "giant.bvh"), units="cm").root_positions
    np.testing.assert_allclose(read_bvh(tmp_path / "out.bvh").root_positions, told, atol=1e-3)
    assert np.isfinite(told).all() and np.ptp(told[:, 2]) > 100  # a giant's walk goes somewhere
