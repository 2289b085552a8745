"""Root motion for game engines: the travel on a root bone on the ground, and in place again."""

import numpy as np
import pytest

import rootmotion
from rootmotion import InputError, procedural
from rootmotion.cli import main
from rootmotion.estimation.rootbone import to_in_place, to_root_motion


@pytest.fixture(scope="module")
def walk():
    """A curving walk on the Bandai-Namco rig (joint_Root at the top, above Hips)."""
    return procedural.walk_clip(seconds=6.0, turn_deg_per_s=30.0).motion


def hips_on_top(motion):
    """The same motion with the static joint above the hips taken away: the hips at the top."""
    below = motion.descendants()
    return motion.replace(joint_names=[motion.joint_names[j] for j in below], parents=np.array([-1, *[int(p) - 1 for p in motion.parents[below[1:]]]]),
                          offsets=motion.offsets[below], rotations=motion.rotations[:, below], root=0, source=None)


def test_the_travel_moves_onto_a_root_bone_and_the_body_stays_where_it_was(walk, tmp_path):
    for clip, name in ((walk, "joint_Root"), (hips_on_top(walk), "root")):
        moved = to_root_motion(clip, name, keep_sway=True)
        bone, hips = moved.joint_names.index(name), moved.joint_names.index("Hips")
        assert moved.parents[hips] == bone and moved.parents[bone] == -1
        world = moved.global_positions()
        body = [clip.joint_names.index(n) for n in clip.joint_names if n != name]  # every joint but the bone, which now moves
        same = [moved.joint_names.index(clip.joint_names[j]) for j in body]
        np.testing.assert_allclose(world[:, same], clip.global_positions()[:, body], atol=1e-6)
        np.testing.assert_allclose(world[:, bone, 1], 0.0, atol=1e-9)  # on the ground
        np.testing.assert_allclose(world[:, bone, [0, 2]], world[:, hips, [0, 2]], atol=1e-9)  # under the hips
        yaw_only = moved.forward_kinematics()[0][:, bone]
        np.testing.assert_allclose(yaw_only[:, [1, 3]], 0.0, atol=1e-12)  # a turn about Y, nothing else
        travelled = np.linalg.norm(world[-1, bone] - world[0, bone])
        assert travelled > 300  # the walk's travel is on the bone ...
        local_hips = (moved.root_positions if moved.root == hips else moved.offsets[:, hips])[:, [0, 2]]
        np.testing.assert_allclose(local_hips, 0.0, atol=1e-9)  # ... and no longer on the hips, which keep their height
        moved.save(tmp_path / f"{name}.bvh")
        again = rootmotion.load(tmp_path / f"{name}.bvh")
        np.testing.assert_allclose(again.global_positions()[:, [again.joint_names.index(clip.joint_names[j]) for j in body]],
                                   clip.global_positions()[:, body], atol=0.01)


def test_in_place_to_root_motion_to_in_place_holds(walk):
    in_place = to_in_place(walk)
    hips = in_place.global_positions()[:, in_place.root]
    np.testing.assert_allclose(hips[:, [0, 2]] - hips[:1, [0, 2]], 0.0, atol=1e-9)  # stays put
    np.testing.assert_allclose(hips[:, 1], walk.global_positions()[:, walk.root, 1], atol=1e-9)  # heights kept
    back = to_in_place(to_root_motion(in_place, "joint_Root"), "joint_Root")
    body = in_place.descendants()  # the bone itself now stands under where the hips start
    np.testing.assert_allclose(back.global_positions()[:, body], in_place.global_positions()[:, body], atol=0.01)


def test_the_root_bone_carries_the_travel_without_the_gaits_sway(walk):
    """The hips sway from side to side with each step; the bone under them, by default, does
    not (an engine's capsule follows it), and still ends where the hips end."""
    from rootmotion.estimation.rootbone import lateral_sway

    hips = walk.global_positions()[:, walk.root]
    moved, swaying = to_root_motion(walk, "joint_Root"), to_root_motion(walk, "joint_Root", keep_sway=True)
    bone = moved.global_positions()[:, moved.joint_names.index("joint_Root")]
    hips_sway, bone_sway = lateral_sway(hips, walk.fps), lateral_sway(bone, walk.fps)
    assert hips_sway > 1.0  # the procedural walk sways
    assert bone_sway < 0.1 * hips_sway
    assert lateral_sway(swaying.global_positions()[:, 0], walk.fps) == pytest.approx(hips_sway, rel=1e-6)
    np.testing.assert_allclose(bone[[0, -1]][:, [0, 2]], hips[[0, -1]][:, [0, 2]], atol=5.0)  # the ends kept, but for the sway
    np.testing.assert_allclose(moved.global_positions()[:, 1:], walk.global_positions()[:, 1:], atol=1e-6)  # the body where it was


def test_a_root_bone_must_be_the_hips_parent_at_the_top(walk):
    with pytest.raises(InputError, match="--root-bone joint_Root"):
        to_root_motion(walk, "root")
    with pytest.raises(InputError, match="no root bone"):
        to_in_place(walk, "nowhere")


def test_estimate_writes_root_motion_and_in_place_takes_it_away(walk, tmp_path, capsys):
    still = to_in_place(walk)  # what Mixamo calls in place: no travel to go by
    still.save(tmp_path / "still.bvh")
    assert main(["estimate", str(tmp_path / "still.bvh"), "-o", str(tmp_path / "moving.bvh"), "--root-bone", "joint_Root"]) == 0
    moving = rootmotion.load(tmp_path / "moving.bvh")
    bone = moving.joint_names.index("joint_Root")
    world = moving.global_positions()
    assert np.linalg.norm(world[-1, bone] - world[0, bone]) > 200  # the estimate found the walk's travel, on the bone
    np.testing.assert_allclose(world[:, bone, 1], 0.0, atol=1e-4)
    assert main(["in-place", str(tmp_path / "moving.bvh"), "--root-bone", "joint_Root"]) == 0
    stays = rootmotion.load(tmp_path / "moving-inplace.bvh")
    hips = stays.global_positions()[:, stays.joint_names.index("Hips")]
    assert np.ptp(hips[:, [0, 2]], axis=0).max() < 0.2 * np.ptp(world[:, bone, [0, 2]], axis=0).max()  # the pelvis's sway only
    assert main(["estimate", str(tmp_path / "still.bvh"), "-o", str(tmp_path / "bad.bvh"), "--root-bone", "root"]) == 2
    assert "--root-bone joint_Root" in capsys.readouterr().err and not (tmp_path / "bad.bvh").exists()


def test_in_place_of_a_bvh_changes_only_the_roots_translation_text(walk, tmp_path):
    hips_on_top(walk).save(tmp_path / "walk.bvh")  # the root's translation the first three numbers of a frame
    assert main(["in-place", str(tmp_path / "walk.bvh")]) == 0
    frames = lambda path: [line.split() for line in path.read_text().split("MOTION")[1].strip().splitlines()[2:]]
    before, after = frames(tmp_path / "walk.bvh"), frames(tmp_path / "walk-inplace.bvh")
    assert [line[3:] for line in after] == [line[3:] for line in before]  # every other channel as written
    assert [line[0] for line in after] == [before[0][0]] * len(before) != [line[0] for line in before]
