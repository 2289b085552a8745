"""Data from several studios: named sets with their splits, what labels.csv says about each
clip (true frame rate, frames to drop, unit), and clips on other rigs put onto one skeleton."""

import numpy as np
import pytest

from rootmotion import procedural
from rootmotion.datasets import preprocess, resolve
from rootmotion.datasets.clips import as_labelled, first_rig
from rootmotion.datasets.sources import has_splits, labels_of


def _studio(folder, clips, rows):
    """A data folder laid out like the shared sets: clips/, labels.csv, splits/."""
    (folder / "clips").mkdir(parents=True)
    (folder / "splits").mkdir()
    names = []
    for index, motion in enumerate(clips):
        name = f"clips/take_{index}.bvh"
        motion.save(folder / name)
        names.append(name)
    header = ["file", *rows[0]]
    lines = [",".join(header)] + [",".join([n, *r.values()]) for n, r in zip(names, rows)]
    (folder / "labels.csv").write_text("\n".join(lines) + "\n")
    (folder / "splits" / "train.txt").write_text(names[0] + "\n")
    (folder / "splits" / "val.txt").write_text("\n".join(names[1:]) + "\n")
    (folder / "splits" / "test.txt").write_text("")
    return folder


def test_labels_give_the_true_rate_the_frames_to_drop_and_the_unit(tmp_path):
    walk = procedural.walk(seconds=1.0, fps=30.0)
    in_inches = walk.replace(offsets=walk.offsets / 2.54, root_positions=walk.root_positions / 2.54)
    folder = _studio(tmp_path / "studio", [walk, in_inches],
                     [{"content": "walk", "fps": "60", "drop_first": "1", "cm_per_unit": "1"},
                      {"content": "walk", "fps": "30", "drop_first": "0", "cm_per_unit": "2.54"}])
    files = resolve(str(folder), "val")
    (row,) = labels_of(files)
    assert row["cm_per_unit"] == "2.54"
    restored = as_labelled(in_inches.replace(name="x"), row)
    np.testing.assert_allclose(restored.global_positions(), walk.global_positions(), atol=1e-9)
    (first,) = labels_of(resolve(str(folder), "train"))
    relabelled = as_labelled(walk, first)
    assert relabelled.fps == 60.0 and relabelled.num_frames == walk.num_frames - 1


def test_several_sets_each_with_its_split(tmp_path):
    walk = procedural.walk(seconds=0.5, fps=30.0)
    row = {"content": "walk"}
    a = _studio(tmp_path / "a", [walk, walk, walk], [row] * 3)
    b = _studio(tmp_path / "b", [walk, walk], [row] * 2)
    assert has_splits([str(a), str(b)])
    assert len(resolve([str(a), str(b)], "train")) == 2 and len(resolve([str(a), str(b)], "val")) == 3
    assert not has_splits([str(a), str(a / "clips")])


def test_clips_on_another_rig_are_put_onto_the_first(tmp_path):
    """A Bandai-named walk and the same walk on CMU cgspeed names: one skeleton, the matched
    clip's joints where the body's are."""
    walk = procedural.walk(seconds=1.0, fps=30.0)
    renamed = {"Hips": "Hips", "UpperLeg_L": "LeftUpLeg", "LowerLeg_L": "LeftLeg", "Foot_L": "LeftFoot", "Toes_L": "LeftToeBase",
               "UpperLeg_R": "RightUpLeg", "LowerLeg_R": "RightLeg", "Foot_R": "RightFoot", "Toes_R": "RightToeBase",
               "Spine": "Spine", "Chest": "Spine1", "Neck": "Neck", "Head": "Head", "Shoulder_L": "LeftShoulder",
               "UpperArm_L": "LeftArm", "LowerArm_L": "LeftForeArm", "Hand_L": "LeftHand", "Shoulder_R": "RightShoulder",
               "UpperArm_R": "RightArm", "LowerArm_R": "RightForeArm", "Hand_R": "RightHand"}
    other = walk.replace(joint_names=[renamed.get(n, n) for n in walk.joint_names], source=None)
    folder = _studio(tmp_path / "mixed", [walk, other], [{"content": "walk"}] * 2)
    files = resolve(str(folder), None)
    with pytest.raises(Exception, match="skeleton differs"):
        preprocess(files, 30.0, cache=False, progress=False)
    rig = first_rig(files, 30.0)
    clips = preprocess(files, 30.0, cache=False, progress=False, rig=rig)
    assert clips.joint_names == rig.joint_names and len(clips) == 2
    same, matched = clips.clip(0), clips.clip(1)
    np.testing.assert_allclose(matched[1], same[1], atol=1e-4)  # the root
    np.testing.assert_allclose(matched[0][:, 4 * len(rig.joint_names):], same[0][:, 4 * len(rig.joint_names):], atol=1e-3)  # positions
