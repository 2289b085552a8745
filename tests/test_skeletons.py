import pathlib

import numpy as np
import pytest

import rootmotion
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
    with pytest.raises(ValueError, match="no left leg or right leg"):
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


# -- naming conventions ------------------------------------------------------------------
# Each builds a hierarchy as the convention has it (cm, Y up, facing +Z: the left is +X):
# central rows (name, parent, offset), then limb rows with {s} / {c} for the side's long and
# short spelling, given for the left and mirrored for the right.

from rootmotion.features.skeletons import load_joint_map, read_body, rest_positions  # noqa: E402


def humanoid(central, limbs, sides, prefix=""):
    rows = [(prefix + n, p and prefix + p, o) for n, p, o in central]
    for side, flip in zip(sides, (1.0, -1.0)):
        rows += [(prefix + n.format(**side), prefix + p.format(**side), (flip * o[0], o[1], o[2])) for n, p, o in limbs]
    names = [n for n, _, _ in rows]
    parents = [names.index(p) if p else -1 for _, p, _ in rows]
    return names, parents, np.array([o for _, _, o in rows], dtype=float)


def check_body(rig, sides, hips, spine, leg, arm, parts, neck=None, prefix=""):
    """The chains and parts read from ``rig``, with names alone and with the rest pose, are
    the expected ones (templates as in :func:`humanoid`), and the Bandai-Namco skeleton of
    the shipped model matches onto it joint for joint at the feet, knees, hips and hands."""
    names, parents, offsets = rig
    name = lambda template, side: prefix + template.format(**side)
    for positions in (None, rest_positions(offsets, parents)):
        body = read_body(names, parents, positions)
        got = {key: [names[j] for j in chain] for key, chain in body.chains.items()}
        expected = {"spine": [prefix + n for n in spine]}
        for key, side in zip(("left", "right"), sides):
            expected[f"leg_{key}"] = [name(n, side) for n in leg]
            expected[f"arm_{key}"] = [name(n, side) for n in arm]
            for part, template in parts.items():
                assert names[body.parts[f"{key}_{part}"]] == name(template, side), (key, part)
            assert f"{key}_toe" in body.parts or "toe" not in parts
        assert got == expected
        assert names[body.parts["hips"]] == prefix + hips
        assert (names[body.parts["neck"]] if "neck" in body.parts else None) == (neck and prefix + neck)
    model, model_parents, model_lengths = subtree(procedural.walk(seconds=0.2))
    match = match_joints(model, model_parents, model_lengths, names, parents, np.linalg.norm(offsets, axis=-1),
                         rest_positions(offsets, parents))
    exact = {model[i]: names[match.first[i]] for i in range(len(model)) if match.weights[i] == 0}
    assert exact["Hips"] == prefix + hips
    for key, side in zip("LR", sides):
        for model_joint, part in (("UpperLeg", "thigh"), ("LowerLeg", "shin"), ("Foot", "foot"), ("Toes", "toe"),
                                  ("UpperArm", "upper_arm"), ("LowerArm", "forearm"), ("Hand", "hand")):
            if part in parts:
                assert exact[f"{model_joint}_{key}"] == name(parts[part], side), (model_joint, key)
    return match


def test_bandai_namco():
    central = [("joint_Root", None, (0, 0, 0)), ("Hips", "joint_Root", (0, 95, 0)), ("Spine", "Hips", (0, 15, 0)),
               ("Chest", "Spine", (0, 9, 0)), ("Neck", "Chest", (0, 16, 0)), ("Head", "Neck", (0, 6, 0))]
    limbs = [("Shoulder_{c}", "Chest", (3, 12, 0)), ("UpperArm_{c}", "Shoulder_{c}", (11, 0, 0)),
             ("LowerArm_{c}", "UpperArm_{c}", (26, 0, 0)), ("Hand_{c}", "LowerArm_{c}", (24, 0, 0)),
             ("UpperLeg_{c}", "Hips", (9, -4, 0)), ("LowerLeg_{c}", "UpperLeg_{c}", (0, -40, 0)),
             ("Foot_{c}", "LowerLeg_{c}", (0, -41, 0)), ("Toes_{c}", "Foot_{c}", (0, -8, 12))]
    sides = [{"c": "L"}, {"c": "R"}]
    check_body(humanoid(central, limbs, sides), sides, "Hips", ["Hips", "Spine", "Chest", "Neck", "Head"],
               ["Hips", "UpperLeg_{c}", "LowerLeg_{c}", "Foot_{c}", "Toes_{c}"],
               ["Chest", "Shoulder_{c}", "UpperArm_{c}", "LowerArm_{c}", "Hand_{c}"],
               {"thigh": "UpperLeg_{c}", "shin": "LowerLeg_{c}", "foot": "Foot_{c}", "toe": "Toes_{c}",
                "clavicle": "Shoulder_{c}", "upper_arm": "UpperArm_{c}", "forearm": "LowerArm_{c}", "hand": "Hand_{c}"}, neck="Neck")


def test_bandai_namco_onto_itself_is_the_identity():
    """The shipped model's own rig keeps every joint where it is: its clips' features do not change."""
    from rootmotion.estimation import resolve_estimator

    model = resolve_estimator()
    lengths = np.asarray(model.bone_lengths)
    match = match_joints(model.joint_names, model.parents, lengths, model.joint_names, model.parents, lengths)
    assert match.first.tolist() == match.second.tolist() == list(range(len(model.joint_names)))
    assert not match.weights.any()
    clip = procedural.walk(seconds=0.5)
    names, parents, lengths = subtree(clip)
    assert names == model.joint_names
    match = match_joints(names, parents, lengths, names, parents, lengths, rest_positions(clip.offsets[clip.descendants()], parents))
    positions = clip.global_positions()[:, clip.descendants()]
    np.testing.assert_array_equal(match.apply(positions), positions)


def test_cmu_cgspeed():
    central = [("Hips", None, (0, 95, 0)), ("LowerBack", "Hips", (0, 2, 0)), ("Spine", "LowerBack", (0, 12, 0)),
               ("Spine1", "Spine", (0, 12, 0)), ("Neck", "Spine1", (0, 10, 0)), ("Neck1", "Neck", (0, 4, 0)), ("Head", "Neck1", (0, 5, 0))]
    limbs = [("{c}HipJoint", "Hips", (0, 0, 0)), ("{s}UpLeg", "{c}HipJoint", (9, -5, 2)), ("{s}Leg", "{s}UpLeg", (0, -42, 0)),
             ("{s}Foot", "{s}Leg", (0, -40, 0)), ("{s}ToeBase", "{s}Foot", (0, -5, 12)), ("{s}Shoulder", "Spine1", (2, 8, 0)),
             ("{s}Arm", "{s}Shoulder", (14, 0, 0)), ("{s}ForeArm", "{s}Arm", (27, 0, 0)), ("{s}Hand", "{s}ForeArm", (24, 0, 0)),
             ("{s}FingerBase", "{s}Hand", (4, 0, 0)), ("{s}HandIndex1", "{s}FingerBase", (3, 0, 0)), ("{c}Thumb", "{s}Hand", (2, 0, 3))]
    sides = [{"s": "Left", "c": "L"}, {"s": "Right", "c": "R"}]
    check_body(humanoid(central, limbs, sides), sides, "Hips", ["Hips", "LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head"],
               ["Hips", "{c}HipJoint", "{s}UpLeg", "{s}Leg", "{s}Foot", "{s}ToeBase"],
               ["Spine1", "{s}Shoulder", "{s}Arm", "{s}ForeArm", "{s}Hand"],
               {"thigh": "{s}UpLeg", "shin": "{s}Leg", "foot": "{s}Foot", "toe": "{s}ToeBase",
                "clavicle": "{s}Shoulder", "upper_arm": "{s}Arm", "forearm": "{s}ForeArm", "hand": "{s}Hand"}, neck="Neck")


def test_cmu_asf():
    central = [("root", None, (0, 95, 0)), ("lowerback", "root", (0, 2, 0)), ("upperback", "lowerback", (0, 12, 0)),
               ("thorax", "upperback", (0, 12, 0)), ("lowerneck", "thorax", (0, 10, 0)), ("upperneck", "lowerneck", (0, 4, 0)),
               ("head", "upperneck", (0, 5, 0))]
    limbs = [("{c}hipjoint", "root", (0, 0, 0)), ("{c}femur", "{c}hipjoint", (9, -5, 2)), ("{c}tibia", "{c}femur", (0, -42, 0)),
             ("{c}foot", "{c}tibia", (0, -40, 0)), ("{c}toes", "{c}foot", (0, -5, 12)), ("{c}clavicle", "thorax", (2, 8, 0)),
             ("{c}humerus", "{c}clavicle", (14, 0, 0)), ("{c}radius", "{c}humerus", (27, 0, 0)), ("{c}wrist", "{c}radius", (24, 0, 0)),
             ("{c}hand", "{c}wrist", (4, 0, 0)), ("{c}fingers", "{c}hand", (4, 0, 0)), ("{c}thumb", "{c}hand", (2, 0, 3))]
    sides = [{"c": "l"}, {"c": "r"}]
    check_body(humanoid(central, limbs, sides), sides, "root", ["root", "lowerback", "upperback", "thorax", "lowerneck", "upperneck", "head"],
               ["root", "{c}hipjoint", "{c}femur", "{c}tibia", "{c}foot", "{c}toes"],
               ["thorax", "{c}clavicle", "{c}humerus", "{c}radius", "{c}wrist"],
               {"thigh": "{c}femur", "shin": "{c}tibia", "foot": "{c}foot", "toe": "{c}toes",
                "clavicle": "{c}clavicle", "upper_arm": "{c}humerus", "forearm": "{c}radius", "hand": "{c}wrist"}, neck="lowerneck")


def test_daz_poser():
    central = [("hip", None, (0, 95, 0)), ("abdomen", "hip", (0, 20, -1)), ("chest", "abdomen", (0, 12, 0)),
               ("neck", "chest", (0, 22, -2)), ("head", "neck", (0, 7, 1)), ("leftEye", "head", (4, 8, 8)), ("rightEye", "head", (-4, 8, 8))]
    limbs = [("{c}Collar", "chest", (3, 19, -5)), ("{c}Shldr", "{c}Collar", (9, -2, 1)), ("{c}ForeArm", "{c}Shldr", (28, -2, 0)),
             ("{c}Hand", "{c}ForeArm", (22, 1, 0)), ("{c}Thumb1", "{c}Hand", (1, 0, 3)), ("{c}Index1", "{c}Hand", (8, 1, 5)),
             ("{c}Buttock", "hip", (9, 4, 1)), ("{c}Thigh", "{c}Buttock", (0, -2, -2)), ("{c}Shin", "{c}Thigh", (0, -37, 1)),
             ("{c}Foot", "{c}Shin", (1, -45, -5)), ("{c}Toe", "{c}Foot", (0, -4, 12))]
    sides = [{"c": "l"}, {"c": "r"}]
    check_body(humanoid(central, limbs, sides), sides, "hip", ["hip", "abdomen", "chest", "neck", "head"],
               ["hip", "{c}Buttock", "{c}Thigh", "{c}Shin", "{c}Foot", "{c}Toe"],
               ["chest", "{c}Collar", "{c}Shldr", "{c}ForeArm", "{c}Hand"],
               {"thigh": "{c}Thigh", "shin": "{c}Shin", "foot": "{c}Foot", "toe": "{c}Toe",
                "clavicle": "{c}Collar", "upper_arm": "{c}Shldr", "forearm": "{c}ForeArm", "hand": "{c}Hand"}, neck="neck")


@pytest.mark.parametrize("prefix", ["mixamorig:", "mixamorig1:", "Character1_", ""])
def test_mixamo(prefix):
    central = [("Hips", None, (0, 95, 0)), ("Spine", "Hips", (0, 10, 0)), ("Spine1", "Spine", (0, 12, 0)),
               ("Spine2", "Spine1", (0, 12, 0)), ("Neck", "Spine2", (0, 15, 0)), ("Head", "Neck", (0, 8, 2)),
               ("HeadTop_End", "Head", (0, 18, 0))]
    limbs = [("{s}UpLeg", "Hips", (9, -6, 0)), ("{s}Leg", "{s}UpLeg", (0, -42, 0)), ("{s}Foot", "{s}Leg", (0, -40, 0)),
             ("{s}ToeBase", "{s}Foot", (0, -6, 12)), ("{s}Toe_End", "{s}ToeBase", (0, 0, 8)), ("{s}Shoulder", "Spine2", (6, 10, 0)),
             ("{s}Arm", "{s}Shoulder", (11, 0, 0)), ("{s}ForeArm", "{s}Arm", (27, 0, 0)), ("{s}Hand", "{s}ForeArm", (25, 0, 0)),
             ("{s}HandIndex1", "{s}Hand", (9, 0, 2))]
    sides = [{"s": "Left"}, {"s": "Right"}]
    check_body(humanoid(central, limbs, sides, prefix), sides, "Hips", ["Hips", "Spine", "Spine1", "Spine2", "Neck", "Head"],
               ["Hips", "{s}UpLeg", "{s}Leg", "{s}Foot", "{s}ToeBase", "{s}Toe_End"],
               ["Spine2", "{s}Shoulder", "{s}Arm", "{s}ForeArm", "{s}Hand"],
               {"thigh": "{s}UpLeg", "shin": "{s}Leg", "foot": "{s}Foot", "toe": "{s}ToeBase",
                "clavicle": "{s}Shoulder", "upper_arm": "{s}Arm", "forearm": "{s}ForeArm", "hand": "{s}Hand"}, neck="Neck", prefix=prefix)


@pytest.mark.parametrize("spelling", ["SMPL-X", "smpl"])
def test_smpl(spelling):
    """SMPL's ankle is the foot and its foot the toes; its collar the clavicle, its shoulder the upper arm."""
    if spelling == "SMPL-X":
        hips, spine, neck, head = "Pelvis", ["Spine1", "Spine2", "Spine3"], "Neck", "Head"
        sides, part = [{"c": "L"}, {"c": "R"}], lambda n: "{c}_" + n.capitalize()
    else:
        hips, spine, neck, head = "pelvis", ["spine1", "spine2", "spine3"], "neck", "head"
        sides, part = [{"c": "left"}, {"c": "right"}], lambda n: "{c}_" + n
    central = [(hips, None, (0, 95, 0)), (spine[0], hips, (0, 11, -1)), (spine[1], spine[0], (0, 13, 0)),
               (spine[2], spine[1], (0, 6, 0)), (neck, spine[2], (0, 21, -3)), (head, neck, (0, 7, 5))]
    limbs = [(part("hip"), hips, (6, -9, 0)), (part("knee"), part("hip"), (4, -38, 0)), (part("ankle"), part("knee"), (-1, -40, -4)),
             (part("foot"), part("ankle"), (1, -6, 12)), (part("collar"), spine[2], (7, 11, -3)),
             (part("shoulder"), part("collar"), (11, 3, -1)), (part("elbow"), part("shoulder"), (26, -1, -2)),
             (part("wrist"), part("elbow"), (25, 1, 0)), (part("hand"), part("wrist"), (8, -1, -1))]
    check_body(humanoid(central, limbs, sides), sides, hips, [hips, *spine, neck, head],
               [hips, part("hip"), part("knee"), part("ankle"), part("foot")],
               [spine[2], part("collar"), part("shoulder"), part("elbow"), part("wrist")],
               {"thigh": part("hip"), "shin": part("knee"), "foot": part("ankle"), "toe": part("foot"),
                "clavicle": part("collar"), "upper_arm": part("shoulder"), "forearm": part("elbow"), "hand": part("wrist")}, neck=neck)


def test_unreal_mannequin():
    """Unreal's root stands on the floor above the pelvis; twist bones hang beside the limbs."""
    spine = ["pelvis", "spine_01", "spine_02", "spine_03", "spine_04", "spine_05", "neck_01", "neck_02", "head"]
    central = [("root", None, (0, 0, 0)), ("pelvis", "root", (0, 95, 0))] + [(n, p, (0, 8, 0)) for p, n in zip(spine, spine[1:])]
    limbs = [("thigh_{c}", "pelvis", (9, -4, 0)), ("thigh_twist_01_{c}", "thigh_{c}", (0, -20, 0)), ("calf_{c}", "thigh_{c}", (0, -42, 0)),
             ("calf_twist_01_{c}", "calf_{c}", (0, -20, 0)), ("foot_{c}", "calf_{c}", (0, -40, 0)), ("ball_{c}", "foot_{c}", (0, -5, 12)),
             ("clavicle_{c}", "spine_05", (3, 5, 0)), ("upperarm_{c}", "clavicle_{c}", (14, 0, 0)),
             ("upperarm_twist_01_{c}", "upperarm_{c}", (12, 0, 0)), ("lowerarm_{c}", "upperarm_{c}", (27, 0, 0)),
             ("hand_{c}", "lowerarm_{c}", (24, 0, 0)), ("index_01_{c}", "hand_{c}", (5, 0, 2))]
    sides = [{"c": "l"}, {"c": "r"}]
    check_body(humanoid(central, limbs, sides), sides, "pelvis", spine,
               ["pelvis", "thigh_{c}", "calf_{c}", "foot_{c}", "ball_{c}"],
               ["spine_05", "clavicle_{c}", "upperarm_{c}", "lowerarm_{c}", "hand_{c}"],
               {"thigh": "thigh_{c}", "shin": "calf_{c}", "foot": "foot_{c}", "toe": "ball_{c}",
                "clavicle": "clavicle_{c}", "upper_arm": "upperarm_{c}", "forearm": "lowerarm_{c}", "hand": "hand_{c}"}, neck="neck_01")


def test_unity_rokoko_humanoid():
    central = [("Hips", None, (0, 95, 0)), ("Spine", "Hips", (0, 10, 0)), ("Chest", "Spine", (0, 12, 0)),
               ("UpperChest", "Chest", (0, 12, 0)), ("Neck", "UpperChest", (0, 15, 0)), ("Head", "Neck", (0, 8, 0))]
    limbs = [("{s}UpperLeg", "Hips", (9, -6, 0)), ("{s}LowerLeg", "{s}UpperLeg", (0, -42, 0)), ("{s}Foot", "{s}LowerLeg", (0, -40, 0)),
             ("{s}Toes", "{s}Foot", (0, -6, 12)), ("{s}Shoulder", "UpperChest", (4, 10, 0)), ("{s}UpperArm", "{s}Shoulder", (12, 0, 0)),
             ("{s}LowerArm", "{s}UpperArm", (27, 0, 0)), ("{s}Hand", "{s}LowerArm", (25, 0, 0))]
    sides = [{"s": "Left"}, {"s": "Right"}]
    check_body(humanoid(central, limbs, sides), sides, "Hips", ["Hips", "Spine", "Chest", "UpperChest", "Neck", "Head"],
               ["Hips", "{s}UpperLeg", "{s}LowerLeg", "{s}Foot", "{s}Toes"],
               ["UpperChest", "{s}Shoulder", "{s}UpperArm", "{s}LowerArm", "{s}Hand"],
               {"thigh": "{s}UpperLeg", "shin": "{s}LowerLeg", "foot": "{s}Foot", "toe": "{s}Toes",
                "clavicle": "{s}Shoulder", "upper_arm": "{s}UpperArm", "forearm": "{s}LowerArm", "hand": "{s}Hand"}, neck="Neck")


def test_xsens_mvn():
    """L5, L3, T12 and T8 are vertebrae, not left joints."""
    central = [("Pelvis", None, (0, 95, 0)), ("L5", "Pelvis", (0, 10, 0)), ("L3", "L5", (0, 10, 0)), ("T12", "L3", (0, 10, 0)),
               ("T8", "T12", (0, 10, 0)), ("Neck", "T8", (0, 20, 0)), ("Head", "Neck", (0, 9, 0))]
    limbs = [("{s}UpperLeg", "Pelvis", (9, -3, 0)), ("{s}LowerLeg", "{s}UpperLeg", (0, -42, 0)), ("{s}Foot", "{s}LowerLeg", (0, -42, 0)),
             ("{s}Toe", "{s}Foot", (0, -6, 15)), ("{s}Shoulder", "T8", (3, 15, 0)), ("{s}UpperArm", "{s}Shoulder", (14, 0, 0)),
             ("{s}ForeArm", "{s}UpperArm", (28, 0, 0)), ("{s}Hand", "{s}ForeArm", (25, 0, 0))]
    sides = [{"s": "Left"}, {"s": "Right"}]
    check_body(humanoid(central, limbs, sides), sides, "Pelvis", ["Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head"],
               ["Pelvis", "{s}UpperLeg", "{s}LowerLeg", "{s}Foot", "{s}Toe"],
               ["T8", "{s}Shoulder", "{s}UpperArm", "{s}ForeArm", "{s}Hand"],
               {"thigh": "{s}UpperLeg", "shin": "{s}LowerLeg", "foot": "{s}Foot", "toe": "{s}Toe",
                "clavicle": "{s}Shoulder", "upper_arm": "{s}UpperArm", "forearm": "{s}ForeArm", "hand": "{s}Hand"}, neck="Neck")


def test_3ds_max_biped():
    """Bip01 carries the motion above the pelvis; the thighs hang from the first spine link,
    the clavicles from the neck."""
    central = [("Bip01", None, (0, 95, 0)), ("Bip01 Pelvis", "Bip01", (0, 0, 0)), ("Bip01 Spine", "Bip01 Pelvis", (0, 8, 0)),
               ("Bip01 Spine1", "Bip01 Spine", (0, 15, 0)), ("Bip01 Neck", "Bip01 Spine1", (0, 22, 0)), ("Bip01 Head", "Bip01 Neck", (0, 8, 0))]
    limbs = [("Bip01 {c} Thigh", "Bip01 Spine", (9, -12, 0)), ("Bip01 {c} Calf", "Bip01 {c} Thigh", (0, -42, 0)),
             ("Bip01 {c} Foot", "Bip01 {c} Calf", (0, -40, 0)), ("Bip01 {c} Toe0", "Bip01 {c} Foot", (0, -6, 12)),
             ("Bip01 {c} Clavicle", "Bip01 Neck", (3, 0, 0)), ("Bip01 {c} UpperArm", "Bip01 {c} Clavicle", (14, 0, 0)),
             ("Bip01 {c} Forearm", "Bip01 {c} UpperArm", (27, 0, 0)), ("Bip01 {c} Hand", "Bip01 {c} Forearm", (25, 0, 0)),
             ("Bip01 {c} Finger0", "Bip01 {c} Hand", (3, 0, 3))]
    sides = [{"c": "L"}, {"c": "R"}]
    check_body(humanoid(central, limbs, sides), sides, "Bip01 Pelvis",
               ["Bip01 Pelvis", "Bip01 Spine", "Bip01 Spine1", "Bip01 Neck", "Bip01 Head"],
               ["Bip01 Pelvis", "Bip01 Spine", "Bip01 {c} Thigh", "Bip01 {c} Calf", "Bip01 {c} Foot", "Bip01 {c} Toe0"],
               ["Bip01 Neck", "Bip01 {c} Clavicle", "Bip01 {c} UpperArm", "Bip01 {c} Forearm", "Bip01 {c} Hand"],
               {"thigh": "Bip01 {c} Thigh", "shin": "Bip01 {c} Calf", "foot": "Bip01 {c} Foot", "toe": "Bip01 {c} Toe0",
                "clavicle": "Bip01 {c} Clavicle", "upper_arm": "Bip01 {c} UpperArm", "forearm": "Bip01 {c} Forearm",
                "hand": "Bip01 {c} Hand"}, neck="Bip01 Neck")


@pytest.mark.parametrize("prefix", ["DEF-", "ORG-", "MCH-"])
@pytest.mark.parametrize("suffix", [".{c}", "_{c}", " {c}"])
def test_blender_rigify(prefix, suffix):
    """Rigify names no neck or head (spine.004 to spine.006) and splits limbs into twist bones (thigh.L.001)."""
    spine = ["spine"] + [f"spine.00{i}" for i in range(1, 7)]
    central = [("spine", None, (0, 95, 0))] + [(n, p, (0, 10, 0)) for p, n in zip(spine, spine[1:])]
    x = lambda n: n + suffix
    limbs = [(x("pelvis"), "spine", (5, 0, 5)), (x("thigh"), "spine", (9, -3, 0)), (x("thigh") + ".001", x("thigh"), (0, -21, 0)),
             (x("shin"), x("thigh") + ".001", (0, -21, 0)), (x("shin") + ".001", x("shin"), (0, -20, 0)),
             (x("foot"), x("shin") + ".001", (0, -20, 0)), (x("toe"), x("foot"), (0, -5, 12)),
             (x("shoulder"), "spine.003", (2, 8, 2)), (x("upper_arm"), x("shoulder"), (14, 0, 0)),
             (x("upper_arm") + ".001", x("upper_arm"), (14, 0, 0)), (x("forearm"), x("upper_arm") + ".001", (13, 0, 0)),
             (x("forearm") + ".001", x("forearm"), (12, 0, 0)), (x("hand"), x("forearm") + ".001", (0, 0, 0))]
    sides = [{"c": "L"}, {"c": "R"}]
    rig = humanoid(central, limbs, sides, prefix)
    match = check_body(
        rig, sides, "spine", spine,
        ["spine", x("thigh"), x("thigh") + ".001", x("shin"), x("shin") + ".001", x("foot"), x("toe")],
        ["spine.003", x("shoulder"), x("upper_arm"), x("upper_arm") + ".001", x("forearm"), x("forearm") + ".001", x("hand")],
        {"thigh": x("thigh"), "shin": x("shin"), "foot": x("foot"), "toe": x("toe"),
         "clavicle": x("shoulder"), "upper_arm": x("upper_arm"), "forearm": x("forearm"), "hand": x("hand")}, prefix=prefix)
    assert rig[0][match.first[4]] == prefix + "spine.006" and match.weights[4] == 0  # the model's head


@pytest.mark.parametrize("turn", [False, True])
@pytest.mark.parametrize("left, right", [(1, 2), (2, 1)])
def test_sides_from_the_rest_pose_where_names_tell_none(left, right, turn):
    """Names with no side: of two legs (arms), the one with ((a - b) x up) . facing > 0 is the
    left, facing being where the toes point; the same whichever way the rig faces."""
    central = [("Hips", None, (0, 95, 0)), ("Spine", "Hips", (0, 15, 0)), ("Chest", "Spine", (0, 10, 0)),
               ("Neck", "Chest", (0, 15, 0)), ("Head", "Neck", (0, 8, 0))]
    limbs = [("thigh_{k}", "Hips", (9, -4, 0)), ("shin_{k}", "thigh_{k}", (0, -42, 0)), ("foot_{k}", "shin_{k}", (0, -40, 0)),
             ("toe_{k}", "foot_{k}", (0, -5, 12)), ("clavicle_{k}", "Chest", (3, 12, 0)), ("upperarm_{k}", "clavicle_{k}", (12, 0, 0)),
             ("forearm_{k}", "upperarm_{k}", (27, 0, 0)), ("hand_{k}", "forearm_{k}", (25, 0, 0))]
    names, parents, offsets = humanoid(central, limbs, [{"k": left}, {"k": right}])  # the first at +X: facing +Z, the left
    if turn:  # the whole rig turned to face -Z
        offsets = offsets * [-1.0, 1.0, -1.0]
    assert set(body_chains(names, parents)) == {"spine"}  # names alone: no sides
    chains = body_chains(names, parents, rest_positions(offsets, parents))
    assert [names[chains[key][-1]] for key in ("leg_left", "leg_right", "arm_left", "arm_right")] == \
        [f"toe_{left}", f"toe_{right}", f"hand_{left}", f"hand_{right}"]
    model, model_parents, model_lengths = subtree(procedural.walk(seconds=0.2))
    with pytest.raises(ValueError, match="no left leg or right leg"):
        match_joints(model, model_parents, model_lengths, names, parents, np.linalg.norm(offsets, axis=-1))
    match = match_joints(model, model_parents, model_lengths, names, parents, np.linalg.norm(offsets, axis=-1),
                         rest_positions(offsets, parents))
    assert names[match.first[model.index("Foot_L")]] == f"foot_{left}"


# -- joint maps and refusals -------------------------------------------------------------

NAMELESS = (
    [("Hips", None, (0, 95, 0)), ("Spine", "Hips", (0, 15, 0)), ("Chest", "Spine", (0, 10, 0)), ("Neck", "Chest", (0, 15, 0)),
     ("Head", "Neck", (0, 8, 0))],
    [("Leg1_{c}", "Hips", (9, -4, 0)), ("Leg2_{c}", "Leg1_{c}", (0, -42, 0)), ("Leg3_{c}", "Leg2_{c}", (0, -40, 0)),
     ("Leg4_{c}", "Leg3_{c}", (0, -5, 12)), ("Arm1_{c}", "Chest", (3, 12, 0)), ("Arm2_{c}", "Arm1_{c}", (12, 0, 0)),
     ("Arm3_{c}", "Arm2_{c}", (27, 0, 0)), ("Arm4_{c}", "Arm3_{c}", (25, 0, 0))],
)
NAMELESS_MAP = {f"{side}_{part}": f"{limb}{i}_{side[0].upper()}" for side in ("left", "right")
                for limb, limb_parts in (("Leg", ("thigh", "shin", "foot", "toe")), ("Arm", ("clavicle", "upper_arm", "forearm", "hand")))
                for i, part in enumerate(limb_parts, 1)}


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_a_joint_map_file_names_what_names_do_not_tell(tmp_path, suffix):
    import json

    names, parents, offsets = humanoid(*NAMELESS, [{"c": "L"}, {"c": "R"}])
    assert set(body_chains(names, parents)) == {"spine"}  # no foot, no hand: no limbs
    path = tmp_path / f"map{suffix}"
    path.write_text(json.dumps(NAMELESS_MAP) if suffix == ".json" else "".join(f'{k} = "{v}"\n' for k, v in NAMELESS_MAP.items()))
    joint_map = load_joint_map(path)
    assert joint_map == NAMELESS_MAP
    body = read_body(names, parents, joint_map=joint_map)
    assert [names[j] for j in body.chains["leg_left"]] == ["Hips", "Leg1_L", "Leg2_L", "Leg3_L", "Leg4_L"]
    assert [names[j] for j in body.chains["arm_right"]] == ["Chest", "Arm1_R", "Arm2_R", "Arm3_R", "Arm4_R"]
    assert all(names[body.parts[key]] == value for key, value in joint_map.items())
    model, model_parents, model_lengths = subtree(procedural.walk(seconds=0.2))
    match = match_joints(model, model_parents, model_lengths, names, parents, np.linalg.norm(offsets, axis=-1), joint_map=joint_map)
    assert names[match.first[model.index("Foot_L")]] == "Leg3_L" and names[match.first[model.index("Hand_R")]] == "Arm4_R"


def test_a_joint_map_that_does_not_fit_is_refused(tmp_path):
    from rootmotion.features.skeletons import JointMapError

    names, parents, _ = humanoid(*NAMELESS, [{"c": "L"}, {"c": "R"}])
    (tmp_path / "bad.json").write_text('{"left_knee": "Leg2_L"}')
    with pytest.raises(InputError, match="unknown joint map key 'left_knee'.*left_shin"):
        load_joint_map(tmp_path / "bad.json")
    with pytest.raises(JointMapError, match="no joint named left_foot \\('Foot_L'\\)"):
        read_body(names, parents, joint_map={"left_foot": "Foot_L"})
    with pytest.raises(JointMapError, match="not in this order"):
        read_body(names, parents, joint_map={"left_thigh": "Leg3_L", "left_foot": "Leg2_L"})
    with pytest.raises(JointMapError, match="left_thigh \\(Leg1_R\\) not on the left leg"):
        read_body(names, parents, joint_map={"left_thigh": "Leg1_R", "left_foot": "Leg3_L"})


def test_an_unmatched_skeleton_is_refused_in_one_line_naming_the_joint_map(tmp_path):
    """Feet named Paw and Claw: no legs. The refusal says what is missing and how to name it;
    a map naming only the feet is enough (the thighs and shins are found by name)."""
    from rootmotion.estimation import estimate

    clip = procedural.walk(seconds=1.0, fps=30.0)
    clip = clip.replace(joint_names=[n.replace("Foot", "Paw").replace("Toes", "Claw") for n in clip.joint_names], name="paws.bvh")
    with pytest.raises(InputError) as refused:
        estimate(clip)
    message = str(refused.value)
    assert "\n" not in message and message.startswith("paws.bvh: ")
    assert "no left leg or right leg" in message and "--joint-map FILE" in message
    feet = {"left_foot": "Paw_L", "left_toe": "Claw_L", "right_foot": "Paw_R", "right_toe": "Claw_R"}
    (tmp_path / "paws.json").write_text(__import__("json").dumps(feet))
    original = procedural.walk(seconds=1.0, fps=30.0)
    np.testing.assert_allclose(estimate(clip, joint_map=tmp_path / "paws.json").root_positions,
                               estimate(original).root_positions, atol=1e-3)


# -- CMU clips on the Daz/Poser rig ------------------------------------------------------

SHARED = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data"
CMU_FOLDERS = [SHARED / "cmu" / "cmu-daz", SHARED / "cmu-train" / "cmu-daz"]
needs_cmu = pytest.mark.skipif(not (SHARED / "cmu").is_dir(), reason=f"CMU data not found at {SHARED / 'cmu'}")


def first_block(path):
    """The clip's skeleton and first frames, without reading the whole file."""
    from rootmotion.formats.bvh import BVHFrames

    with BVHFrames(path, 1 << 16) as frames:
        return next(frames.motions())


@needs_cmu
def test_every_cmu_clip_on_the_daz_rig_is_matched():
    from rootmotion.estimation import estimate, resolve_estimator

    model = resolve_estimator()
    files = sorted(f for folder in CMU_FOLDERS for f in folder.glob("*.bvh.gz"))
    assert len(files) >= 45
    for path in files:
        clip = first_block(path)
        names, parents, lengths = subtree(clip)
        positions = rest_positions(clip.rest_offsets()[clip.descendants()], parents)
        chains = {key: [names[j] for j in chain] for key, chain in body_chains(names, parents, positions).items()}
        assert chains == {"leg_left": ["hip", "lButtock", "lThigh", "lShin", "lFoot"],
                          "leg_right": ["hip", "rButtock", "rThigh", "rShin", "rFoot"],
                          "spine": ["hip", "abdomen", "chest", "neck", "head"],
                          "arm_left": ["chest", "lCollar", "lShldr", "lForeArm", "lHand"],
                          "arm_right": ["chest", "rCollar", "rShldr", "rForeArm", "rHand"]}, path.name
        match_joints(model.joint_names, model.parents, np.asarray(model.bone_lengths), names, parents, lengths, positions)
    clip = rootmotion.load(files[1])
    estimated = estimate(clip.frames(1, 361), model)
    assert estimated.num_frames == 360 and np.isfinite(estimated.root_positions).all()
    assert estimated.distance_travelled() > 100  # a walk: the root moves


def test_the_estimate_command_takes_a_joint_map(tmp_path, capsys):
    from rootmotion.cli import EXIT_BAD_INPUT, main

    clip = procedural.walk(seconds=1.0, fps=30.0)
    clip.replace(joint_names=[n.replace("Foot", "Paw").replace("Toes", "Claw") for n in clip.joint_names]).save(tmp_path / "paws.bvh")
    assert main(["estimate", str(tmp_path / "paws.bvh"), "-o", str(tmp_path / "out.bvh")]) == EXIT_BAD_INPUT
    refusal = capsys.readouterr().err.strip()
    assert "\n" not in refusal and "no left leg or right leg" in refusal and "--joint-map FILE" in refusal
    (tmp_path / "paws.toml").write_text('left_foot = "Paw_L"\nleft_toe = "Claw_L"\nright_foot = "Paw_R"\nright_toe = "Claw_R"\n')
    assert main(["estimate", str(tmp_path / "paws.bvh"), "--joint-map", str(tmp_path / "paws.toml"), "-o", str(tmp_path / "out.bvh")]) == 0
    assert rootmotion.load(tmp_path / "out.bvh").distance_travelled() > 50
    (tmp_path / "bad.toml").write_text('left_ankle = "Paw_L"\n')
    assert main(["estimate", str(tmp_path / "paws.bvh"), "--joint-map", str(tmp_path / "bad.toml")]) == EXIT_BAD_INPUT
    assert "unknown joint map key 'left_ankle'" in capsys.readouterr().err


def test_names_are_read_as_body_parts_and_sides():
    from rootmotion.features import foot_joints
    from rootmotion.features.bodyparts import read_name

    names = ["Hips", "ltoes", "Bip01 L Toe0", "foot_l", "ball_r", "left_ankle", "mixamorig:LeftToeBase", "LeftFoot", "Spine",
             "lowerback", "Hand_L", "L5"]
    assert foot_joints(names) == [1, 2, 3, 4, 5, 6, 7]
    sides = {"lThigh": "left", "lfemur": "left", "LHipJoint": "left", "thigh.L.001": "left", "DEF-shin.R": "right",
             "Bip01 R Calf": "right", "calf_r": "right", "R_Knee": "right", "mixamorig1:RightForeArm": "right", "HandL": "left",
             "rButtock": "right", "L5": None, "T12": None, "root": None, "radius": None, "lowerneck": None, "Hips": None}
    assert {name: read_name(name)[0] for name in sides} == sides
    assert [read_name(n)[1] for n in ("Character1_LeftUpLeg", "DEF-upper_arm.L", "Bip01 L Toe0", "CC_Base_L_Thigh")] == \
        ["upleg", "upperarm", "toe", "thigh"]


# -- rigs whose legs hang from a pelvis beside the spine (Daz Genesis 8/9, Reallusion CC3/CC4) --
# Each row: (name, parent, where at rest, the procedural joint whose rotation it follows), with
# {c} for the side. "Where" is a procedural joint, (joint, joint, fraction) between two, or
# (joint, (dx, dy, dz)) a few cm from one (X mirrored on the right). The procedural walk put on
# such a rig keeps every procedural joint where it was, in every frame.

GENESIS_8 = [
    ("hip", None, "Hips", "Hips"), ("pelvis", "hip", ("Hips", (0, -2, -1)), "Hips"),
    ("abdomenLower", "hip", ("Hips", "Spine", 0.3), "Hips"), ("abdomenUpper", "abdomenLower", "Spine", "Spine"),
    ("chestLower", "abdomenUpper", ("Spine", "Chest", 0.5), "Spine"), ("chestUpper", "chestLower", "Chest", "Chest"),
    ("neckLower", "chestUpper", "Neck", "Neck"), ("neckUpper", "neckLower", ("Neck", "Head", 0.5), "Neck"),
    ("head", "neckUpper", "Head", "Head"), ("lEye", "head", ("Head", (3, 8, 8)), "Head"), ("rEye", "head", ("Head", (-3, 8, 8)), "Head"),
    ("{c}Pectoral", "chestUpper", ("Chest", (8, -6, 9)), "Chest"), ("{c}Collar", "chestUpper", "Shoulder_{C}", "Shoulder_{C}"),
    ("{c}ShldrBend", "{c}Collar", "UpperArm_{C}", "UpperArm_{C}"),
    ("{c}ShldrTwist", "{c}ShldrBend", ("UpperArm_{C}", "LowerArm_{C}", 0.5), "UpperArm_{C}"),
    ("{c}ForearmBend", "{c}ShldrTwist", "LowerArm_{C}", "LowerArm_{C}"),
    ("{c}ForearmTwist", "{c}ForearmBend", ("LowerArm_{C}", "Hand_{C}", 0.5), "LowerArm_{C}"),
    ("{c}Hand", "{c}ForearmTwist", "Hand_{C}", "Hand_{C}"), ("{c}Thumb1", "{c}Hand", ("Hand_{C}", (2, -1, 3)), "Hand_{C}"),
    ("{c}Carpal1", "{c}Hand", ("Hand_{C}", (3, 0, 2)), "Hand_{C}"), ("{c}Index1", "{c}Carpal1", ("Hand_{C}", (9, 0, 2)), "Hand_{C}"),
    ("{c}ThighBend", "pelvis", "UpperLeg_{C}", "UpperLeg_{C}"),
    ("{c}ThighTwist", "{c}ThighBend", ("UpperLeg_{C}", "LowerLeg_{C}", 0.4), "UpperLeg_{C}"),
    ("{c}Shin", "{c}ThighTwist", "LowerLeg_{C}", "LowerLeg_{C}"), ("{c}Foot", "{c}Shin", "Foot_{C}", "Foot_{C}"),
    ("{c}Metatarsals", "{c}Foot", ("Foot_{C}", "Toes_{C}", 0.5), "Foot_{C}"), ("{c}Toe", "{c}Metatarsals", "Toes_{C}", "Toes_{C}"),
    ("{c}BigToe", "{c}Toe", ("Toes_{C}", (-1, 0, 3)), "Toes_{C}"), ("{c}BigToe_2", "{c}BigToe", ("Toes_{C}", (-1, 0, 5)), "Toes_{C}"),
    ("{c}SmallToe1", "{c}Toe", ("Toes_{C}", (2, 0, 2)), "Toes_{C}"),
]
GENESIS_9 = [
    ("hip", None, "Hips", "Hips"), ("pelvis", "hip", ("Hips", (0, -2, -1)), "Hips"),
    ("spine1", "hip", ("Hips", "Spine", 0.3), "Hips"), ("spine2", "spine1", "Spine", "Spine"),
    ("spine3", "spine2", ("Spine", "Chest", 0.5), "Spine"), ("spine4", "spine3", "Chest", "Chest"),
    ("neck1", "spine4", "Neck", "Neck"), ("neck2", "neck1", ("Neck", "Head", 0.5), "Neck"), ("head", "neck2", "Head", "Head"),
    ("{c}_shoulder", "spine4", "Shoulder_{C}", "Shoulder_{C}"), ("{c}_upperarm", "{c}_shoulder", "UpperArm_{C}", "UpperArm_{C}"),
    ("{c}_upperarmtwist1", "{c}_upperarm", ("UpperArm_{C}", "LowerArm_{C}", 0.3), "UpperArm_{C}"),
    ("{c}_forearm", "{c}_upperarm", "LowerArm_{C}", "LowerArm_{C}"),
    ("{c}_forearmtwist1", "{c}_forearm", ("LowerArm_{C}", "Hand_{C}", 0.3), "LowerArm_{C}"),
    ("{c}_hand", "{c}_forearm", "Hand_{C}", "Hand_{C}"), ("{c}_index1", "{c}_hand", ("Hand_{C}", (9, 0, 2)), "Hand_{C}"),
    ("{c}_thigh", "pelvis", "UpperLeg_{C}", "UpperLeg_{C}"),
    ("{c}_thightwist1", "{c}_thigh", ("UpperLeg_{C}", "LowerLeg_{C}", 0.3), "UpperLeg_{C}"),
    ("{c}_shin", "{c}_thigh", "LowerLeg_{C}", "LowerLeg_{C}"), ("{c}_foot", "{c}_shin", "Foot_{C}", "Foot_{C}"),
    ("{c}_metatarsal", "{c}_foot", ("Foot_{C}", "Toes_{C}", 0.5), "Foot_{C}"), ("{c}_toes", "{c}_metatarsal", "Toes_{C}", "Toes_{C}"),
    ("{c}_bigtoe1", "{c}_toes", ("Toes_{C}", (-1, 0, 3)), "Toes_{C}"),
]
# CC3/CC4 (Character Creator, iClone): a static root on the floor, the hip above it, the pelvis
# at the hip's own place (a zero offset), twist bones beside the limb bones
CC = [
    ("CC_Base_BoneRoot", None, ("Hips", (0, -95, 0)), "joint_Root"), ("CC_Base_Hip", "CC_Base_BoneRoot", "Hips", "Hips"),
    ("CC_Base_Pelvis", "CC_Base_Hip", "Hips", "Hips"), ("CC_Base_Waist", "CC_Base_Hip", ("Hips", "Spine", 0.5), "Hips"),
    ("CC_Base_Spine01", "CC_Base_Waist", "Spine", "Spine"), ("CC_Base_Spine02", "CC_Base_Spine01", "Chest", "Chest"),
    ("CC_Base_NeckTwist01", "CC_Base_Spine02", "Neck", "Neck"),
    ("CC_Base_NeckTwist02", "CC_Base_NeckTwist01", ("Neck", "Head", 0.5), "Neck"), ("CC_Base_Head", "CC_Base_NeckTwist02", "Head", "Head"),
    ("CC_Base_FacialBone", "CC_Base_Head", ("Head", (0, 4, 3)), "Head"),
    ("CC_Base_{C}_Eye", "CC_Base_FacialBone", ("Head", (3, 8, 8)), "Head"),
    ("CC_Base_{C}_Breast", "CC_Base_Spine02", ("Chest", (9, -6, 9)), "Chest"),
    ("CC_Base_{C}_Clavicle", "CC_Base_Spine02", "Shoulder_{C}", "Shoulder_{C}"),
    ("CC_Base_{C}_Upperarm", "CC_Base_{C}_Clavicle", "UpperArm_{C}", "UpperArm_{C}"),
    ("CC_Base_{C}_UpperarmTwist01", "CC_Base_{C}_Upperarm", ("UpperArm_{C}", "LowerArm_{C}", 0.3), "UpperArm_{C}"),
    ("CC_Base_{C}_Forearm", "CC_Base_{C}_Upperarm", "LowerArm_{C}", "LowerArm_{C}"),
    ("CC_Base_{C}_ForearmTwist01", "CC_Base_{C}_Forearm", ("LowerArm_{C}", "Hand_{C}", 0.5), "LowerArm_{C}"),
    ("CC_Base_{C}_Hand", "CC_Base_{C}_Forearm", "Hand_{C}", "Hand_{C}"),
    ("CC_Base_{C}_Thumb1", "CC_Base_{C}_Hand", ("Hand_{C}", (2, -1, 3)), "Hand_{C}"),
    ("CC_Base_{C}_Index1", "CC_Base_{C}_Hand", ("Hand_{C}", (9, 0, 2)), "Hand_{C}"),
    ("CC_Base_{C}_Thigh", "CC_Base_Pelvis", "UpperLeg_{C}", "UpperLeg_{C}"),
    ("CC_Base_{C}_ThighTwist01", "CC_Base_{C}_Thigh", ("UpperLeg_{C}", "LowerLeg_{C}", 0.3), "UpperLeg_{C}"),
    ("CC_Base_{C}_Calf", "CC_Base_{C}_Thigh", "LowerLeg_{C}", "LowerLeg_{C}"),
    ("CC_Base_{C}_CalfTwist01", "CC_Base_{C}_Calf", ("LowerLeg_{C}", "Foot_{C}", 0.3), "LowerLeg_{C}"),
    ("CC_Base_{C}_Foot", "CC_Base_{C}_Calf", "Foot_{C}", "Foot_{C}"),
    ("CC_Base_{C}_ToeBase", "CC_Base_{C}_Foot", "Toes_{C}", "Toes_{C}"),
    ("CC_Base_{C}_BigToe1", "CC_Base_{C}_ToeBase", ("Toes_{C}", (-1, 0, 3)), "Toes_{C}"),
]
PELVIS_RIGS = {"genesis8": (GENESIS_8, ("l", "r")), "genesis9": (GENESIS_9, ("l", "r")), "cc": (CC, ("L", "R"))}


def onto_rig(clip, rig):
    """The procedural ``clip`` on ``rig`` (rows as above, parents first): each joint turns with
    the procedural joint it follows, the rig's rest pose is the clip's (T-pose, facing +Z)."""
    from rootmotion import Motion
    from rootmotion.kinematics import quaternions as quat

    rows, (left, right) = rig
    expanded = []
    for name, parent, where, follows in rows:
        sides = [(left, "L", 1.0), (right, "R", -1.0)] if "{" in name + str(where) + follows else [(None, None, 1.0)]
        for c, side, flip in sides:
            fill = lambda text: text.format(c=c, C=side) if c else text
            expanded.append((fill(name), parent and fill(parent), fill(where) if isinstance(where, str) else
                             tuple(fill(w) if isinstance(w, str) else w for w in where), fill(follows), flip))
    names = [row[0] for row in expanded]
    assert len(set(names)) == len(names)
    order, stack = [], [row[0] for row in expanded if not row[1]][::-1]
    while stack:  # depth first, as a Motion's joints are (motion.py) and a BVH file writes them
        order.append(stack.pop())
        stack += [row[0] for row in expanded if row[1] == order[-1]][::-1]
    expanded = [expanded[names.index(name)] for name in order]
    names = order
    parents = [names.index(row[1]) if row[1] else -1 for row in expanded]
    procedural_names = list(clip.joint_names)
    rest = rest_positions(clip.offsets, list(clip.parents))
    at = lambda joint: rest[procedural_names.index(joint)]
    positions = []
    for _, _, where, _, flip in expanded:
        if isinstance(where, str):
            positions.append(at(where))
        elif len(where) == 3:
            positions.append((1 - where[2]) * at(where[0]) + where[2] * at(where[1]))
        else:
            positions.append(at(where[0]) + np.array(where[1], dtype=float) * [flip, 1.0, 1.0])
    positions = np.array(positions)
    offsets = positions - np.where(np.array(parents)[:, None] >= 0, positions[parents], 0.0)
    global_rotations = clip.forward_kinematics()[0][:, [procedural_names.index(row[3]) for row in expanded]]
    parent_rotations = np.where(np.array(parents)[None, :, None] >= 0, global_rotations[:, parents], quat.identity(global_rotations.shape[:2]))
    rotations = quat.multiply(quat.conjugate(parent_rotations), global_rotations)
    root = names.index([row[0] for row in expanded if row[3] == "Hips"][0])
    root_positions = clip.global_positions()[:, procedural_names.index("Hips")] - positions[0] * (root != 0)
    return Motion(fps=clip.fps, joint_names=names, parents=parents, offsets=offsets, rotations=rotations,
                  root_positions=root_positions, root=root, name=f"{clip.name}-on-rig")


@pytest.mark.parametrize("rig", sorted(PELVIS_RIGS))
def test_legs_from_a_pelvis_beside_the_spine_are_matched_without_a_joint_map(rig):
    """Daz Genesis 8/9 and Reallusion CC3/CC4: hip -> pelvis -> thighs beside hip -> waist or
    abdomen -> spine. The hips are the hip the legs and the spine both hang from."""
    clip = procedural.walk(seconds=0.2)
    on_rig = onto_rig(clip, PELVIS_RIGS[rig])
    np.testing.assert_allclose(on_rig.global_positions()[:, on_rig.index("head" if rig != "cc" else "CC_Base_Head")],
                               clip.global_positions()[:, clip.index("Head")], atol=1e-6)  # the rig carries the walk
    below, names, parents = on_rig.skeleton_below_root()
    offsets = on_rig.offsets[below]
    spelled = {"genesis8": {"hips": "hip", "thigh": "{c}ThighBend", "shin": "{c}Shin", "foot": "{c}Foot", "toe": "{c}Toe",
                            "clavicle": "{c}Collar", "upper_arm": "{c}ShldrBend", "forearm": "{c}ForearmBend", "hand": "{c}Hand",
                            "neck": "neckLower", "head": "head", "spine": ["hip", "abdomenLower", "abdomenUpper", "chestLower", "chestUpper",
                                                                           "neckLower", "neckUpper", "head"],
                            "leg": ["hip", "pelvis", "{c}ThighBend", "{c}ThighTwist", "{c}Shin", "{c}Foot", "{c}Metatarsals", "{c}Toe",
                                    "{c}BigToe", "{c}BigToe_2"],
                            "arm": ["chestUpper", "{c}Collar", "{c}ShldrBend", "{c}ShldrTwist", "{c}ForearmBend", "{c}ForearmTwist", "{c}Hand"]},
               "genesis9": {"hips": "hip", "thigh": "{c}_thigh", "shin": "{c}_shin", "foot": "{c}_foot", "toe": "{c}_toes",
                            "clavicle": "{c}_shoulder", "upper_arm": "{c}_upperarm", "forearm": "{c}_forearm", "hand": "{c}_hand",
                            "neck": "neck1", "head": "head", "spine": ["hip", "spine1", "spine2", "spine3", "spine4", "neck1", "neck2", "head"],
                            "leg": ["hip", "pelvis", "{c}_thigh", "{c}_shin", "{c}_foot", "{c}_metatarsal", "{c}_toes", "{c}_bigtoe1"],
                            "arm": ["spine4", "{c}_shoulder", "{c}_upperarm", "{c}_forearm", "{c}_hand"]},
               "cc": {"hips": "CC_Base_Hip", "thigh": "CC_Base_{c}_Thigh", "shin": "CC_Base_{c}_Calf", "foot": "CC_Base_{c}_Foot",
                      "toe": "CC_Base_{c}_ToeBase", "clavicle": "CC_Base_{c}_Clavicle", "upper_arm": "CC_Base_{c}_Upperarm",
                      "forearm": "CC_Base_{c}_Forearm", "hand": "CC_Base_{c}_Hand", "neck": "CC_Base_NeckTwist01", "head": "CC_Base_Head",
                      "spine": ["CC_Base_Hip", "CC_Base_Waist", "CC_Base_Spine01", "CC_Base_Spine02", "CC_Base_NeckTwist01",
                                "CC_Base_NeckTwist02", "CC_Base_Head"],
                      "leg": ["CC_Base_Hip", "CC_Base_Pelvis", "CC_Base_{c}_Thigh", "CC_Base_{c}_Calf", "CC_Base_{c}_Foot",
                              "CC_Base_{c}_ToeBase", "CC_Base_{c}_BigToe1"],
                      "arm": ["CC_Base_Spine02", "CC_Base_{c}_Clavicle", "CC_Base_{c}_Upperarm", "CC_Base_{c}_Forearm", "CC_Base_{c}_Hand"]}}[rig]
    sides = [{"c": c} for c in PELVIS_RIGS[rig][1]]
    limb_parts = {k: v for k, v in spelled.items() if k in ("thigh", "shin", "foot", "toe", "clavicle", "upper_arm", "forearm", "hand")}
    check_body((names, [int(p) for p in parents], offsets), sides, spelled["hips"], spelled["spine"], spelled["leg"], spelled["arm"],
               limb_parts, neck=spelled["neck"])
    from rootmotion.units import detect_units, rest_leg_length

    assert 70 < rest_leg_length(on_rig) < 100 and detect_units(on_rig) == "cm"


@pytest.mark.parametrize("rig", sorted(PELVIS_RIGS))
def test_a_walk_on_a_pelvis_beside_the_spine_rig_is_estimated_as_on_its_own_rig(rig, tmp_path):
    """End to end with the shipped model: the walk put on the rig gets the root it gets on
    the model's own rig, within what placing the model's two spine joints on the rig's
    three to five by length changes (about a centimetre), and lands near the truth."""
    from rootmotion.estimation import estimate, resolve_estimator

    model = resolve_estimator()
    truth = procedural.walk_clip(seconds=4.0, fps=30.0)
    on_rig = onto_rig(truth.motion, PELVIS_RIGS[rig])
    own = estimate(truth.motion, model).global_positions()[:, truth.motion.index("Hips")]
    estimated = estimate(on_rig, model)
    hips = estimated.global_positions()[:, on_rig.root]
    assert np.abs(hips - own).max() < 3.0
    assert np.abs(hips - truth.root_positions).max() < 1.05 * np.abs(own - truth.root_positions).max() + 1.0
    assert np.linalg.norm(hips[-1, [0, 2]] - truth.root_positions[-1, [0, 2]]) < 0.15 * truth.motion.distance_travelled()
    from rootmotion.cli import main  # the same from a BVH file, on the command line

    on_rig.save(tmp_path / "rig.bvh")
    assert main(["estimate", str(tmp_path / "rig.bvh"), "-o", str(tmp_path / "out.bvh")]) == 0
    written = rootmotion.load(tmp_path / "out.bvh")
    assert written.joint_names[written.root] == on_rig.joint_names[on_rig.root]
    np.testing.assert_allclose(written.global_positions()[:, written.root], hips, atol=0.05)


def test_a_leg_that_ends_at_the_ankle_gets_its_toes_from_the_end_site():
    """CMU's Daz rig has no toe joints: the model's toes go to the foot's End Site, not the ankle."""
    from rootmotion.estimation import resolve_estimator
    from rootmotion.features.layout import FeatureLayout
    from rootmotion.features.rigs import match_to_rig, rig_features, toe_tips
    from rootmotion.units import scaled

    clip = scaled(rootmotion.load(pathlib.Path(rootmotion.__file__).parent / "data" / "cmu-35_01.bvh.gz").frames(1, 61), 1.2791)
    tips = {clip.joint_names[foot]: offset for foot, offset in toe_tips(clip).items()}
    assert sorted(tips) == ["lFoot", "rFoot"]
    np.testing.assert_allclose(tips["lFoot"], np.array([1.1221, -3.69964, 12.103]) * 1.2791)  # in the clip's lengths
    model = resolve_estimator()
    match, _ = match_to_rig(clip, model)
    toes = [model.joint_names.index(name) for name in ("Toes_L", "Toes_R")]
    assert (match.first[toes] >= len(clip.descendants())).all()  # on the added tips, past the clip's own joints
    features = rig_features(clip, model)[0]
    layout = FeatureLayout.of(model.joint_names, model.parents, feet=model.contact_points)
    feet = layout.foot_positions(features)  # (T, 4, 3): each foot's ankle, then its toes
    reach = np.linalg.norm(feet[:, 1] - feet[:, 0], axis=-1)
    np.testing.assert_allclose(reach, np.linalg.norm(tips["lFoot"]), rtol=1e-6)  # 16 cm ahead of and below the ankle
    assert np.median(feet[:, 0, 1] - feet[:, 1, 1]) > 3.0  # the toes stand lower than the ankle (4.7 cm on a flat foot)


def test_a_rig_with_toe_joints_gets_no_added_tips():
    from rootmotion.features.rigs import toe_tips

    from rootmotion.formats.bvh import format_bvh, parse_bvh

    clip = procedural.walk(seconds=0.5, fps=30)
    assert toe_tips(clip) == {}  # not read from BVH: no End Sites
    read = parse_bvh(format_bvh(clip))
    assert read.source.end_sites and toe_tips(read) == {}  # End Sites under the toes, which are joints already
