import numpy as np
import pytest

from rootmotion import InputError, procedural
from rootmotion.features.skeletons import body_chains, match_joints
from rootmotion.formats import smpl

MIXAMO = {
    "Hips": "mixamorig:Hips", "Spine": "mixamorig:Spine", "Chest": "mixamorig:Spine1", "Neck": "mixamorig:Neck",
    "Head": "mixamorig:Head", "Shoulder_L": "mixamorig:LeftShoulder", "UpperArm_L": "mixamorig:LeftArm",
    "LowerArm_L": "mixamorig:LeftForeArm", "Hand_L": "mixamorig:LeftHand", "Shoulder_R": "mixamorig:RightShoulder",
    "UpperArm_R": "mixamorig:RightArm", "LowerArm_R": "mixamorig:RightForeArm", "Hand_R": "mixamorig:RightHand",
    "UpperLeg_L": "mixamorig:LeftUpLeg", "LowerLeg_L": "mixamorig:LeftLeg", "Foot_L": "mixamorig:LeftFoot",
    "Toes_L": "mixamorig:LeftToeBase", "UpperLeg_R": "mixamorig:RightUpLeg", "LowerLeg_R": "mixamorig:RightLeg",
    "Foot_R": "mixamorig:RightFoot", "Toes_R": "mixamorig:RightToeBase", "joint_Root": "Armature",
}


def subtree(motion):
    joints = motion.descendants()
    position = {int(j): i for i, j in enumerate(joints)}
    names = [motion.joint_names[j] for j in joints]
    parents = [position.get(int(motion.parents[j]), -1) for j in joints]
    return names, parents, np.linalg.norm(motion.offsets[joints], axis=-1)


def test_smpl_maps_onto_the_bandai_skeleton():
    names, parents, lengths = subtree(procedural.walk(seconds=0.2))
    match = match_joints(names, parents, lengths, list(smpl.JOINT_NAMES), list(smpl.PARENTS), np.linalg.norm(smpl.OFFSETS, axis=-1))
    pairs = {names[i]: smpl.JOINT_NAMES[match.first[i]] for i in range(len(names)) if match.weights[i] == 0}
    assert pairs["Hips"] == "pelvis" and pairs["Foot_L"] == "left_ankle" and pairs["Toes_R"] == "right_foot"
    assert pairs["Hand_L"] == "left_wrist" and pairs["Shoulder_R"] == "right_collar" and pairs["Head"] == "head"
    spine = names.index("Chest")  # two spine joints against SMPL's three: a point between two
    assert 0 < match.weights[spine] < 1


def test_chains_need_feet_and_sides():
    names, parents, lengths = subtree(procedural.walk(seconds=0.2))
    assert set(body_chains(names, parents)) == {"spine", "leg_left", "leg_right", "arm_left", "arm_right"}
    no_feet = [n.replace("Foot", "Paw").replace("Toes", "Claw") for n in names]
    with pytest.raises(ValueError, match="no leg left, leg right"):
        match_joints(names, parents, lengths, no_feet, parents, lengths)


def test_a_renamed_rig_is_estimated_like_the_original(tiny_dataset, tmp_path):
    from rootmotion.estimation import estimate
    from rootmotion.models.estimator import load_estimator
    from rootmotion.training import TrainConfig, train

    common = dict(model="attention", data=[str(tiny_dataset)], window=32, stride=8, batch_size=4, epochs=1,
                  model_options={"hidden": 16, "heads": 2}, threads=1)
    heading = load_estimator(train(TrainConfig(**common, out=str(tmp_path / "h"), representation="heading"), progress=False))
    paper = load_estimator(train(TrainConfig(**common, out=str(tmp_path / "p")), progress=False))
    clip = procedural.run(seconds=1.0, fps=30.0)
    renamed = clip.replace(joint_names=[MIXAMO[n] for n in clip.joint_names])
    np.testing.assert_allclose(estimate(renamed, heading).root_positions, estimate(clip, heading).root_positions, atol=1e-4)
    with pytest.raises(InputError, match="skeleton does not match"):
        estimate(renamed, paper)


def test_a_rotation_model_refuses_another_rest_pose(tiny_dataset, tmp_path):
    from rootmotion.estimation import estimate
    from rootmotion.kinematics import quaternions as quat
    from rootmotion.models.estimator import load_estimator
    from rootmotion.training import TrainConfig, train

    paper = load_estimator(train(TrainConfig(model="attention", data=[str(tiny_dataset)], window=32, stride=8, batch_size=4,
                                             epochs=1, model_options={"hidden": 16, "heads": 2}, threads=1,
                                             out=str(tmp_path / "p")), progress=False))
    clip = procedural.walk(seconds=0.5, fps=30.0)
    estimate(clip, paper)  # its own rig: fine
    # the same names on a rig whose bones lie along X at rest (as Bandai-Namco's do)
    turn = quat.about_axis("Z", np.array(np.pi / 2))
    other = clip.replace(offsets=quat.rotate(np.broadcast_to(turn, clip.offsets.shape[:-1] + (4,)), clip.offsets))
    with pytest.raises(InputError, match="rest pose is not the model's"):
        estimate(other, paper)
