import numpy as np
import pytest

import rootmotion
from rootmotion.datasets import WindowDataset, preprocess
from rootmotion.features import (
    cut_windows,
    motion_features,
    num_features,
    window_starts,
    window_targets,
)


def test_window_starts_cover_every_frame():
    np.testing.assert_array_equal(window_starts(300, 256, 16), [0, 16, 32, 44])
    np.testing.assert_array_equal(window_starts(256, 256, 16), [0])
    np.testing.assert_array_equal(window_starts(288, 256, 16), [0, 16, 32])
    np.testing.assert_array_equal(window_starts(10, 256, 16), [0])  # short clip: one window
    with pytest.raises(ValueError):
        window_starts(10, 0, 16)


def test_short_clip_is_padded_and_masked():
    clip = np.arange(10 * 2, dtype=np.float32).reshape(10, 2) + 1
    windows, mask = cut_windows(clip, window_starts(10, 16, 4), 16)
    assert windows.shape == (1, 16, 2) and mask.shape == (1, 16)
    assert mask[0, :10].all() and not mask[0, 10:].any()
    np.testing.assert_array_equal(windows[0, :10], clip)
    assert (windows[0, 10:] == 0).all()


def test_windows_of_long_clip():
    clip = np.arange(40, dtype=np.float64)[:, None]
    windows, mask = cut_windows(clip, window_starts(40, 16, 8), 16)
    assert mask.all()
    np.testing.assert_array_equal(windows[:, 0, 0], [0, 8, 16, 24])
    np.testing.assert_array_equal(windows[-1, :, 0], np.arange(24, 40))


def test_targets_relative_horizontally_absolute_height():
    roots = np.array([[[10.0, 90.0, -5.0], [12.0, 91.0, -4.0]]])
    np.testing.assert_allclose(window_targets(roots), [[[0, 90, 0], [2, 91, 1]]])


def test_features_shape_and_content(sample_bvh):
    motion = rootmotion.load(sample_bvh)
    features, roots = motion_features(motion)
    joints = motion.num_joints
    assert features.shape == (3, 4 * joints + 3 * (joints - 1)) == (3, num_features(joints))
    # rotations first: the root's global orientation, unit quaternions
    np.testing.assert_allclose(np.linalg.norm(features[:, :4 * joints].reshape(3, joints, 4), axis=-1), 1.0)
    # then positions relative to the root, in world axes
    positions = motion.global_positions()
    np.testing.assert_allclose(features[:, 4 * joints:].reshape(3, joints - 1, 3), positions[:, 1:] - positions[:, :1])
    np.testing.assert_allclose(roots, positions[:, 0])


def test_features_skip_static_joints_above_the_root():
    text = (
        "HIERARCHY\nROOT top\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        "JOINT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        "JOINT Leg\n{\nOFFSET 0 -40 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
        "End Site\n{\nOFFSET 0 -40 0\n}\n}\n}\n}\nMOTION\nFrames: 2\nFrame Time: 0.01\n"
        "0 0 0 0 0 0 1 90 0 5 0 0 10 0 0\n0 0 0 0 0 0 2 91 0 6 0 0 20 0 0\n"
    )
    from rootmotion.formats.bvh import parse_bvh

    features, roots = motion_features(parse_bvh(text))
    assert features.shape == (2, num_features(2))
    np.testing.assert_allclose(roots[:, 1], [90, 91])


def test_quaternion_signs_are_continuous(sample_bvh):
    motion = rootmotion.load(sample_bvh)
    rotations = motion.rotations.copy()
    rotations[1] *= -1  # the same rotations with flipped signs in one frame
    features, _ = motion_features(motion.replace(rotations=rotations))
    quats = features[:, :4 * motion.num_joints].reshape(3, -1, 4)
    assert ((quats[1:] * quats[:-1]).sum(-1) > 0).all()


def test_window_dataset_and_cache(sample_bvh, tmp_path, monkeypatch):
    monkeypatch.setenv("ROOTMOTION_CACHE", str(tmp_path / "cache"))
    clips = preprocess([sample_bvh], fps=60, progress=False)
    assert clips.lengths().tolist() == [5] and clips.fps == 60
    assert len(list((tmp_path / "cache").glob("clips-*.npz"))) == 1
    again = preprocess([sample_bvh], fps=60, progress=False)  # from the cache
    np.testing.assert_array_equal(again.features, clips.features)
    assert again.files == clips.files and again.joint_names == clips.joint_names
    dataset = WindowDataset(clips, length=8, stride=4)
    features, target, mask = dataset[0]
    assert features.shape == (8, clips.features.shape[1]) and target.shape == (8, 3)
    assert mask.tolist() == [True] * 5 + [False] * 3
    assert float(target[0, 0]) == 0 and float(target[0, 2]) == 0
    assert (target[5:] == 0).all()


def test_preprocess_skips_bad_files_and_rejects_other_skeletons(sample_bvh, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("ROOTMOTION_CACHE", str(tmp_path / "cache"))
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\n")
    clips = preprocess([sample_bvh, bad], progress=False, cache=False)
    assert len(clips) == 1
    assert "bad.bvh" in capsys.readouterr().err
    other = tmp_path / "other.bvh"
    other.write_text(sample_bvh.read_text().replace("Left Leg", "LeftUpLeg"))
    with pytest.raises(rootmotion.InputError, match="LeftUpLeg"):
        preprocess([sample_bvh, other], progress=False, cache=False)


def test_turning_features_matches_a_turned_clip():
    from rootmotion import procedural
    from rootmotion.features import turn_about_vertical
    from rootmotion.kinematics import quaternions as quat

    clip = procedural.walk(seconds=1.0)
    angle = 0.7
    yaw = quat.about_axis("Y", np.array(angle))
    # turn the whole clip about the vertical through its first root position
    hips = clip.root
    start = clip.root_positions[0] * [1, 0, 1]
    turned_rotations = clip.rotations.copy()
    turned_rotations[:, hips] = quat.multiply(yaw, clip.rotations[:, hips])
    turned = clip.replace(rotations=turned_rotations, root_positions=quat.rotate(yaw, clip.root_positions - start) + start)
    features, roots = motion_features(clip)
    expected_features, expected_roots = motion_features(turned)
    joints = (features.shape[1] + 3) // 7
    got_features, got_targets = turn_about_vertical(features[None], window_targets(roots[None]), np.array([angle]), joints)
    np.testing.assert_allclose(got_features[0], expected_features, atol=1e-9)
    np.testing.assert_allclose(got_targets[0], window_targets(expected_roots[None])[0], atol=1e-9)


def test_scaling_bones_matches_a_clip_on_a_body_of_other_proportions():
    from rootmotion import procedural
    from rootmotion.features import scale_bones
    from rootmotion.features.skeletons import SEGMENTS, body_segments

    clip = procedural.walk(seconds=1.0)
    subtree = clip.descendants().tolist()
    names = [clip.joint_names[j] for j in subtree]
    parents = [subtree.index(clip.parents[j]) if j != clip.root else -1 for j in subtree]
    segments = body_segments(names, parents)
    assert [SEGMENTS[segments[names.index(n)]] for n in ("LowerLeg_L", "Toes_R", "UpperLeg_R", "Head", "Shoulder_L", "Hand_R")] == \
        ["legs", "legs", "hip width", "spine", "arms", "arms"]
    factors = np.array([1.15, 0.8, 1.2, 0.9])  # legs, hip width, spine, arms
    offsets = clip.offsets.copy()
    offsets[subtree[1:]] *= factors[segments[1:], None]
    other = clip.replace(offsets=offsets, root_positions=clip.root_positions * factors[0])
    features, roots = motion_features(clip)
    expected_features, expected_roots = motion_features(other)
    got_features, got_targets = scale_bones(features[None], window_targets(roots[None]), factors[segments][None], factors[:1], parents)
    np.testing.assert_allclose(got_features[0], expected_features, atol=1e-9)
    np.testing.assert_allclose(got_targets[0], window_targets(expected_roots[None])[0], atol=1e-9)


def test_warping_time_reads_the_motion_at_another_tempo():
    import torch

    from rootmotion import procedural
    from rootmotion.features import warp_time

    features, roots = motion_features(procedural.walk(seconds=1.0))
    features, roots = features[:60], roots[:60]
    joints = (features.shape[1] + 3) // 7
    window = torch.zeros(2, 80, features.shape[1], dtype=torch.float64)
    window[:, :60] = torch.from_numpy(features)
    targets = torch.zeros(2, 80, 3, dtype=torch.float64)
    targets[:, :60] = torch.from_numpy(window_targets(roots[None])[0])
    mask = torch.arange(80)[None].expand(2, -1) < 60
    warped, warped_targets, warped_mask = warp_time(window, targets, mask, torch.tensor([2.0, 0.5], dtype=torch.float64), joints)
    # twice as fast: every other frame, and the motion is over after 30 frames
    assert warped_mask[0].sum() == 30
    torch.testing.assert_close(warped[0, :30], window[0, :60:2])
    torch.testing.assert_close(warped_targets[0, :30], targets[0, :60:2])
    assert not warped[0, 30:].any()
    # half as fast: frames in between are halfway (positions, targets; unit quaternions)
    assert warped_mask[1].sum() == 80
    torch.testing.assert_close(warped_targets[1, 1:80:2], (targets[1, :40] + targets[1, 1:41]) / 2)
    torch.testing.assert_close(warped[1, 1:80:2, 4 * joints :], (window[1, :40, 4 * joints :] + window[1, 1:41, 4 * joints :]) / 2)
    norms = warped[1, :, : 4 * joints].unflatten(-1, (joints, 4)).norm(dim=-1)
    torch.testing.assert_close(norms, torch.ones_like(norms))


def test_one_contact_rule_for_numpy_and_torch_at_any_rate_and_size():
    """Contacts in leg lengths and seconds: the same frames at 30, 60 and 120 fps, on a body
    twice the size, and numpy and torch agree."""
    import torch

    from rootmotion import procedural
    from rootmotion.features import foot_joints
    from rootmotion.features.contacts import foot_contacts, leg_chains, leg_length
    from rootmotion.kinematics import resample

    clip = procedural.walk_clip(seconds=4.0, fps=120.0).motion
    below, names, parents = clip.skeleton_below_root()
    feet = [below[j] for j in foot_joints(names)]
    legs = leg_chains(names, parents)

    def planted(motion, scale=1.0):
        positions = motion.global_positions() * scale
        relative = positions[:, below[1:]] - positions[:, below[:1]]
        leg = leg_length(relative[None], legs)
        contacts = foot_contacts(positions[None][:, :, feet], motion.fps, leg)[0]
        assert np.array_equal(contacts, foot_contacts(torch.from_numpy(positions[None][:, :, feet]), motion.fps,
                                                      torch.from_numpy(leg))[0].numpy())
        return contacts.mean(axis=0), leg[0]

    fraction, leg = planted(clip)
    assert 60 < leg < 110 and 0.2 < fraction.mean() < 0.8  # a walk: each foot down part of the time
    np.testing.assert_allclose(planted(clip, 2.0)[0], fraction)  # a giant walks the same walk
    for fps in (30.0, 60.0):
        np.testing.assert_allclose(planted(resample(clip, fps))[0], fraction, atol=0.06)


def test_mirroring_matches_the_mirror_image_of_a_clip():
    """Features of a walk mirrored in the YZ plane (X negated, left and right exchanged)
    are the features of the mirror-image clip, and mirroring twice is nothing."""
    import torch

    from rootmotion import procedural
    from rootmotion.features.paper import mirror_joints, mirror_left_right, split_features

    clip = procedural.walk_clip(seconds=2.0).motion
    below, names, _ = clip.skeleton_below_root()
    mirror = mirror_joints(names)
    assert names[mirror[names.index("Foot_L")]] == "Foot_R" and mirror[names.index("Spine")] == names.index("Spine")
    features, roots = motion_features(clip)
    flip = np.array([True])
    mirrored, mirrored_roots = mirror_left_right(features[None], roots[None], mirror, flip)
    _, relative = split_features(features, len(names))
    _, flipped = split_features(mirrored[0], len(names))
    positions = np.concatenate([np.zeros_like(relative[:, :1]), relative], axis=1)
    expected = positions[:, mirror] * [-1, 1, 1]
    np.testing.assert_allclose(flipped, expected[:, 1:], atol=1e-9)
    np.testing.assert_allclose(mirrored_roots[0], roots * [-1, 1, 1])
    twice = mirror_left_right(*mirror_left_right(torch.from_numpy(features[None]), torch.from_numpy(roots[None]), mirror,
                                                 torch.tensor([True])), mirror, torch.tensor([True]))
    np.testing.assert_allclose(twice[0][0].numpy(), features, atol=1e-12)
    unflipped = mirror_left_right(features[None], roots[None], mirror, np.array([False]))
    np.testing.assert_array_equal(unflipped[0][0], features)


def test_the_feature_layout_reads_the_feet_and_the_leg_length_out_of_the_features_alike_in_numpy_and_torch():
    """One layout per rig: its feet are the named feet's root-relative positions and its leg
    length the hip-to-ankle length measured on the clip's own joint positions."""
    import torch

    from rootmotion import procedural
    from rootmotion.features import FeatureLayout, foot_joints

    clip = procedural.walk_clip(seconds=2.0, fps=30.0).motion
    below, names, parents = clip.skeleton_below_root()
    layout = FeatureLayout.of(names, parents)
    features, _ = motion_features(clip)
    positions = clip.global_positions()[:, below]
    feet = foot_joints(names)
    np.testing.assert_allclose(layout.foot_positions(features), positions[:, feet] - positions[:, :1], atol=1e-4)
    along = [np.linalg.norm(np.diff(positions[:, chain[1:]], axis=1), axis=-1).sum(axis=1) for chain in layout.legs.values()]
    leg = layout.leg_length(features[None])
    assert leg.shape == (1,) and 40 < leg[0] < 120
    np.testing.assert_allclose(leg[0], np.mean(along), rtol=1e-4)
    np.testing.assert_allclose(layout.leg_length(torch.from_numpy(features[None])).numpy(), leg, rtol=1e-5)
    assert FeatureLayout.of(names, feet=[feet[0]]).feet == (feet[0] - 1,) and FeatureLayout.of(names).legs is None
