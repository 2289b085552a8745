"""Bodies that cannot be draw a warning naming the frames; bodies that can draw none."""

import pathlib
import warnings

import numpy as np
import pytest

import rootmotion
from rootmotion import InputError, InputWarning, procedural
from rootmotion.estimation import estimate
from rootmotion.estimation.plausibility import describe, implausible, on_frames

FEET = ["Foot_L", "Toes_L", "Foot_R", "Toes_R"]


def check(motion, roots=None, ground=0.0, sides=True):
    """:func:`implausible` of a procedural clip's body (its Hips the root), ``roots`` in place of its own."""
    positions = motion.global_positions()
    hips = positions[:, motion.index("Hips")]
    relative = positions - hips[:, None]
    roots = hips if roots is None else roots
    pick = lambda *names: relative[:, [motion.index(n) for n in names]]
    extra = (pick("UpperLeg_L", "UpperLeg_R"), pick("Foot_L", "Foot_R"), pick("Toes_L", "Toes_R")) if sides else ()
    return implausible(roots, np.minimum(relative[..., 1].min(axis=-1), 0.0), pick(*FEET), motion.fps, ground, *extra)


@pytest.fixture(scope="module")
def walk():
    return procedural.walk_clip(seconds=6.0, fps=60.0)


def test_a_walk_a_run_and_standing_are_plausible(walk):
    run = procedural.run(seconds=4.0)  # 30 % of it in flight
    standing = walk.motion.frames(0, 1)
    standing = standing.replace(rotations=standing.rotations.repeat(120, 0), root_positions=standing.root_positions.repeat(120, 0))
    assert check(walk.motion) == [] and check(run) == [] and check(standing) == []
    assert check(procedural.walk(seconds=6.0, turn_deg_per_s=40.0)) == []


def test_a_body_under_the_floor_is_named_with_its_frames(walk):
    roots = walk.root_positions.copy()
    roots[100:224, 1] -= 60.0  # the feet 47 cm and more under the floor for 124 frames
    found = check(walk.motion, roots)
    assert [f.what for f in found] == ["under the floor"]
    assert found[0].spans == ((100, 223),) and found[0].frames == 124
    line = describe(found[0])
    assert "\n" not in line and "under the floor in frames 100-223 (124 frames;" in line and "cm below it" in line


def test_a_body_held_above_the_ground_floats_where_a_jump_of_that_height_would_not(walk):
    one = walk.motion.frames(0, 1)
    found = check(one, walk.root_positions[:1] + [0.0, 64.0, 0.0])
    assert [f.what for f in found] == ["floating above the ground"] and found[0].spans == ((0, 0),)
    assert "frame 0 (1 frame;" in describe(found[0])
    # a jump: the body thrown up 40 cm, ballistic, is no float; the same height held for half a second is
    t = np.arange(walk.motion.num_frames) / walk.motion.fps
    flight = (t > 2.0) & (t < 2.0 + 2 * np.sqrt(2 * 40.0 / 981.0))
    thrown = walk.root_positions.copy()
    thrown[flight, 1] += 40.0 - 981.0 / 2 * (t[flight] - 2.0 - np.sqrt(2 * 40.0 / 981.0)) ** 2
    assert not [f for f in check(walk.motion, thrown) if f.what.startswith("floating")]
    held = walk.root_positions.copy()
    held[(t > 2.0) & (t < 3.0), 1] += 40.0
    assert [f.spans for f in check(walk.motion, held) if f.what.startswith("floating")] == [((121, 179),)]


def test_travel_while_the_feet_stay_in_place_is_sliding(walk):
    """Stepping on the spot sent 1.3 m/s forward (a treadmill) slides in every frame; the
    stepping itself and the walk do not (a walk held in place does not either: each swing
    foot stands still for a moment as it turns back, which a treadmill's feet never do)."""
    on_the_spot = procedural.walk_clip(seconds=6.0, step_length_cm=1.0, speed_cm_s=1.8).motion
    hips = on_the_spot.global_positions()[:, on_the_spot.index("Hips")]
    away = hips + np.arange(len(hips))[:, None] / on_the_spot.fps * [0.0, 0.0, 130.0]
    found = check(on_the_spot, away)
    assert [f.what for f in found] == ["sliding over the ground, as on a treadmill"]
    assert found[0].frames > 0.9 * len(hips) and "the root travelling 7.9 m" in found[0].detail
    assert check(on_the_spot) == [] and check(walk.motion) == []


def test_left_and_right_swapped_are_crossed(walk):
    motion = walk.motion
    swapped = [n.replace("_L", "_X").replace("_R", "_L").replace("_X", "_R") for n in motion.joint_names]
    found = check(motion.replace(joint_names=swapped))
    assert [f.what for f in found] == ["left and right crossed"] and found[0].spans == ((0, motion.num_frames - 1),)
    turned = procedural.walk(seconds=6.0, turn_deg_per_s=60.0)  # a full turn: facing every way
    assert check(turned) == []


def test_frames_are_named_on_the_clips_own_rate(walk):
    roots = walk.root_positions.copy()
    roots[100:224, 1] -= 60.0
    found = on_frames(check(walk.motion, roots)[0], 0.5, 181)  # a 30 fps clip checked at 60
    assert found.spans == ((50, 111),)


# -- end to end: the estimate warns, --strict refuses -------------------------------------

SWAP = {f"{side}_{part}": f"{joint}_{other}" for side, other in (("left", "R"), ("right", "L"))
        for part, joint in (("thigh", "UpperLeg"), ("shin", "LowerLeg"), ("foot", "Foot"), ("toe", "Toes"),
                            ("clavicle", "Shoulder"), ("upper_arm", "UpperArm"), ("forearm", "LowerArm"), ("hand", "Hand"))}


def warned(clip, **options):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        estimated = estimate(clip, **options)
    return estimated, [str(w.message) for w in caught if issubclass(w.category, InputWarning)]


SHARED = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data"


def test_estimates_of_clips_a_body_can_do_draw_no_warning():
    """The bundled CMU clip, procedural walk and run, and a few captured clips of other
    studios (where the data is here): false alarms are as bad as none."""
    clips = [rootmotion.load(pathlib.Path(rootmotion.__file__).parent / "data" / "cmu-35_01.bvh.gz"),
             procedural.walk(seconds=6.0, fps=30.0), procedural.run(seconds=4.0, fps=30.0)]
    for path in ["bandai-namco/dataset-1/dataset-1_walk_normal_001.bvh.gz", "bandai-namco/dataset-2/dataset-2_run_normal_001.bvh.gz",
                 "bandai-namco/dataset-1/dataset-1_bow_active_001.bvh.gz"]:
        if (SHARED / path).is_file():
            clips.append(rootmotion.load(SHARED / path))
    for clip in clips:
        assert warned(clip)[1] == [], clip.name


def test_an_estimate_with_left_and_right_swapped_warns_and_strict_refuses(tmp_path, capsys):
    from rootmotion.cli import main

    clip = procedural.walk(seconds=4.0, fps=30.0)
    _, lines = warned(clip, joint_map=SWAP)
    assert len(lines) == 1 and lines[0].startswith("procedural-walk: implausible estimate: left and right crossed in frames 0-")
    with pytest.raises(InputError, match="left and right crossed.*--strict"):
        estimate(clip, joint_map=SWAP, strict=True)
    clip.save(tmp_path / "walk.bvh")
    (tmp_path / "swap.json").write_text(__import__("json").dumps(SWAP))
    command = ["estimate", str(tmp_path / "walk.bvh"), "--joint-map", str(tmp_path / "swap.json"), "-o", str(tmp_path / "out.bvh")]
    assert main(command) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"warning: {tmp_path / 'walk.bvh'}: implausible estimate: left and right crossed in frames 0-")
    (tmp_path / "out.bvh").unlink()
    assert main(command + ["--strict"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "left and right crossed" in err[0] and not (tmp_path / "out.bvh").exists()
    assert main(command[:2] + command[4:] + ["--strict"]) == 0  # the right sides: nothing to refuse


def test_a_batchs_warnings_come_in_the_inputs_order_whatever_the_jobs(tmp_path, capsys):
    from rootmotion.cli import main

    for name, turn in (("a", 0.0), ("b", 20.0)):
        procedural.walk(seconds=3.0, fps=30.0, turn_deg_per_s=turn).save(tmp_path / f"{name}.bvh")
    (tmp_path / "swap.json").write_text(__import__("json").dumps(SWAP))
    printed = []
    for jobs in ("1", "2"):
        assert main(["estimate", str(tmp_path / "a.bvh"), str(tmp_path / "b.bvh"), "-o", str(tmp_path / f"out{jobs}"),
                     "--joint-map", str(tmp_path / "swap.json"), "--jobs", jobs]) == 0
        printed.append(capsys.readouterr().err)
    lines = printed[0].strip().splitlines()
    assert printed[0] == printed[1] and len(lines) == 2
    assert lines[0].startswith(f"warning: {tmp_path / 'a.bvh'}: implausible") and lines[1].startswith(f"warning: {tmp_path / 'b.bvh'}: implausible")
