import types

import numpy as np
import pytest
import torch

import rootmotion
from rootmotion import procedural
from rootmotion.estimation import estimate, stitch_windows
from rootmotion.features import window_targets
from rootmotion.models.baselines import KinematicBaseline


def oracle(truth, length, offsets=None):
    """A perfect per-window estimator, optionally with a per-window height offset."""
    def predict(windows, masks):
        # windows carry the frame index in channel 0
        out = []
        for window, mask in zip(windows, masks):
            frames = window[:, 0].astype(int)
            roots = window_targets(truth[frames][None])[0]
            if offsets is not None:
                roots = roots + offsets[frames[0]]
            out.append(np.where(mask[:, None], roots, 0.0))
        return np.stack(out)
    return predict


def test_stitching_a_perfect_estimator_gives_the_truth():
    frames = 1000
    truth = np.cumsum(np.random.default_rng(0).normal(size=(frames, 3)), axis=0)
    features = np.arange(frames, dtype=np.float64)[:, None]
    stitched = stitch_windows(oracle(truth, 64), features, 64, 16, batch_size=7)
    np.testing.assert_allclose(stitched[:, [0, 2]] - stitched[0, [0, 2]], truth[:, [0, 2]] - truth[0, [0, 2]], atol=1e-9)
    np.testing.assert_allclose(stitched[:, 1], truth[:, 1], atol=1e-9)


def test_stitched_windows_have_no_seams():
    frames = 2000
    t = np.arange(frames) / 60
    truth = np.stack([150 * t, 90 + 3 * np.sin(2 * np.pi * 2 * t), 20 * np.sin(t)], axis=1)  # walking forward
    offsets = np.random.default_rng(1).normal(scale=5.0, size=(frames, 3))  # each window a bit wrong
    features = np.arange(frames, dtype=np.float64)[:, None]
    stitched = stitch_windows(oracle(truth, 256, offsets), features, 256, 128)
    steps = np.linalg.norm(np.diff(stitched, axis=0), axis=1)
    true_steps = np.linalg.norm(np.diff(truth, axis=0), axis=1)
    # no seam: the cross-fade spreads a window's 5 cm disagreement over 128 frames
    assert steps.max() <= 1.05 * true_steps.max()
    drift = np.linalg.norm((stitched - stitched[0] - truth + truth[0])[:, [0, 2]], axis=1)
    assert drift.max() < 60  # windows are placed where the trajectory already is


@pytest.fixture(scope="module")
def walk_clips():
    clip = procedural.walk(seconds=2.0)
    from rootmotion.features import motion_features

    features, roots = motion_features(clip)

    class Clips:  # what KinematicBaseline.fit reads
        _, joint_names, parents = clip.skeleton_below_root()
        fps = clip.fps

    Clips.features, Clips.root_positions = features, roots
    return Clips


@pytest.fixture(scope="module")
def kinematic(walk_clips):
    return KinematicBaseline.fit(walk_clips, window=128)


def test_the_solver_told_a_models_floor_stands_on_it_and_not_on_the_clips_own(walk_clips, kinematic):
    from rootmotion.models.baselines import floor_in_legs, median_leg

    own = floor_in_legs(walk_clips)
    assert KinematicBaseline.fit(walk_clips, 128, own).contact_height == pytest.approx(kinematic.contact_height)
    lower = KinematicBaseline.fit(walk_clips, 128, own - 0.01)
    assert lower.contact_height == pytest.approx(kinematic.contact_height - 0.01 * median_leg(walk_clips))


@pytest.mark.parametrize("seconds", [0.5, 12.0])  # one padded window; many stitched windows
def test_planted_walk_is_recovered_exactly_by_the_kinematic_baseline(kinematic, seconds):
    clip = procedural.walk_clip(seconds=seconds)
    wrong = clip.motion.replace(root_positions=np.zeros_like(clip.motion.root_positions))
    estimated = estimate(wrong.replace(root_positions=wrong.root_positions + [0, 0, 0]), kinematic, keep_start=False)
    truth = clip.motion.global_positions()[:, 1]
    roots = estimated.global_positions()[:, 1]
    np.testing.assert_allclose(roots[:, [0, 2]] - roots[0, [0, 2]], truth[:, [0, 2]] - truth[0, [0, 2]], atol=1e-3)
    np.testing.assert_allclose(roots[:, 1], truth[:, 1], atol=1e-3)
    # only the root translation changed
    np.testing.assert_array_equal(estimated.rotations, clip.motion.rotations)


def test_other_frame_rates_come_back_on_their_own_frames(kinematic):
    clip = procedural.walk_clip(seconds=3.0, fps=30.0)
    estimated = estimate(clip.motion, kinematic)
    assert estimated.num_frames == clip.motion.num_frames and estimated.fps == 30.0
    truth = clip.motion.global_positions()[:, 1]
    np.testing.assert_allclose(estimated.global_positions()[0, 1, [0, 2]], truth[0, [0, 2]], atol=1e-9)  # keep_start
    assert np.abs(estimated.global_positions()[:, 1] - truth).max() < 1.0


def test_keep_height_and_skeleton_mismatch(kinematic, sample_bvh):
    clip = procedural.walk_clip(seconds=1.0)
    raised = clip.motion.replace(root_positions=clip.motion.root_positions + [0, 50, 0])
    kept = estimate(raised, kinematic, keep_height=True)
    np.testing.assert_allclose(kept.root_positions[:, 1], raised.root_positions[:, 1])
    with pytest.raises(rootmotion.InputError, match="skeleton does not match"):
        estimate(rootmotion.load(sample_bvh), kinematic)


def test_hop_must_leave_an_overlap():
    with pytest.raises(ValueError, match="hop"):
        stitch_windows(lambda w, m: np.zeros((*w.shape[:2], 3)), np.zeros((20, 1)), 8, 8)


@pytest.mark.parametrize("frames", [1, 2, 3])
def test_clips_of_a_few_frames(kinematic, frames):
    clip = procedural.walk(seconds=1.0)
    short = clip.replace(rotations=clip.rotations[:frames], root_positions=clip.root_positions[:frames], fps=24.0)
    estimated = estimate(short, kinematic)
    assert estimated.num_frames == frames and np.isfinite(estimated.root_positions).all()


def test_features_are_computed_a_block_at_a_time(kinematic):
    from rootmotion.estimation.estimate import ClipFeatures, clip_features

    clip = procedural.walk(seconds=3.0, fps=50.0)  # resampled to the estimator's 60 fps
    blocks, whole = ClipFeatures(clip, kinematic), clip_features(clip, kinematic)
    assert len(blocks) == len(whole) == 181
    np.testing.assert_allclose(blocks[50:130], whole[50:130], atol=1e-9)
    np.testing.assert_allclose(blocks[170:400], whole[170:], atol=1e-9)


def test_the_shipped_default_model_estimates_a_walk_it_never_saw():
    from rootmotion.demo import demo_metrics

    clip = procedural.walk_clip(seconds=4.0).motion  # our own proportions and gait, not captured
    metrics = demo_metrics(clip, None)  # None: the model that ships in the package
    # measured about 17 cm of horizontal error over 5 m of walking; a broken model drifts by metres
    assert metrics["horizontal_error_cm"] < 60 and metrics["vertical_error_cm"] < 15


@pytest.mark.parametrize("frames", [1, 2, 3])
def test_the_default_model_estimates_a_clip_of_a_few_frames(frames):
    clip = procedural.walk_clip(seconds=1.0).motion.frames(0, frames)  # at 60 fps, the model's rate
    estimated = estimate(clip)  # one frame has no step to plant: the network's root, on its floor
    assert estimated.num_frames == frames and np.isfinite(estimated.root_positions).all()
    assert 50 < estimated.root_positions[0, 1] < 150  # hips at a body's height, not at the floor or NaN


def test_smoothing_removes_vibration_and_keeps_the_path():
    from rootmotion.estimation.stitch import smooth_trajectory

    t = np.arange(600) / 60
    path = np.stack([150 * t, 90 + 3 * np.sin(2 * np.pi * 2 * t), 20 * np.sin(t)], axis=1)
    noisy = path + np.random.default_rng(0).normal(scale=0.5, size=path.shape)
    smoothed = smooth_trajectory(noisy, 1.0)
    jitter = lambda p: np.linalg.norm(np.diff(p, n=3, axis=0), axis=1).mean()
    assert jitter(smoothed) < 0.2 * jitter(noisy)
    assert np.abs(smoothed - path).max() < np.abs(noisy - path).max()
    np.testing.assert_allclose(smooth_trajectory(path[:, :1] * 0 + 5.0, 2.0), path[:, :1] * 0 + 5.0)  # still stays still
    assert smooth_trajectory(noisy, 0) is noisy


def _walk_and_its_feet(seconds: float = 6.0):
    from rootmotion.features import foot_joints, motion_features, split_features
    from rootmotion.features.contacts import contact_labels

    clip = procedural.walk_clip(seconds=seconds).motion
    features, truth = motion_features(clip)
    joints = [clip.joint_names[j] for j in clip.descendants()]
    feet = split_features(features, len(joints))[1][:, [j - 1 for j in foot_joints(joints)]]
    labels = contact_labels((truth[:, None] + feet)[None], clip.fps, 80.0)[0]
    return clip, truth, feet, labels


def test_planting_holds_feet_that_a_drifting_estimate_lets_slide():
    from rootmotion.estimation.contacts import plant_feet
    from rootmotion.evaluation.metrics import foot_sliding
    from rootmotion.features.contacts import foot_contacts

    clip, truth, feet, _ = _walk_and_its_feet()
    t = np.arange(len(truth))[:, None] / clip.fps
    drifting = truth + t * [6.0, 0.0, -4.0] + np.sin(3 * t) * [5.0, 0.0, 0.0]  # feet creep at 3 to 16 cm/s
    leg = 80.0  # cm: the contact speed is 20 cm/s
    planted = plant_feet(drifting, feet, clip.fps, leg)
    in_contact = foot_contacts((truth[:, None] + feet)[None], clip.fps, leg)
    sliding = lambda roots: foot_sliding((roots[:, None] + feet)[None], in_contact)[0]
    # a point at v cm/s keeps v/20 of its step (the ramp): measured 45 % of the sliding left
    assert sliding(truth) < 1e-6 and sliding(planted) < 0.55 * sliding(drifting)
    np.testing.assert_array_equal(planted[:, 1], drifting[:, 1])  # heights are the estimate's
    np.testing.assert_allclose(plant_feet(truth, feet, clip.fps, leg), truth, atol=0.5)  # a right path stays right


def test_floor_puts_another_rigs_feet_on_its_ground():
    from rootmotion.features.contacts import floor_under

    clip = procedural.walk_clip(seconds=5.0).motion  # this rig's toes stand at height 0, the model's rig's 4 cm up
    own, grounded, raised = (estimate(clip, None, floor=floor) for floor in (None, 0.0, 5.0))
    feet = [clip.index(name) for name in ("Foot_L", "Toes_L", "Foot_R", "Toes_R")]
    standing = lambda motion: np.median(floor_under(motion.global_positions()[None, :, feet, 1], clip.fps)[0].min(axis=-1))
    assert standing(own) > 0.5 and abs(standing(grounded)) < 0.5  # measured 1.4 and ~0 (on the clip's frames, not the model's)
    vertical_error = lambda motion: np.abs(motion.root_positions[:, 1] - clip.root_positions[:, 1]).mean()
    assert vertical_error(grounded) < 0.8 * vertical_error(own)  # measured 4.8 -> 3.4 cm
    np.testing.assert_allclose(raised.root_positions - grounded.root_positions, np.broadcast_to([0, 5.0, 0], clip.root_positions.shape), atol=1e-6)
    with pytest.raises(ValueError, match="keep-height"):
        estimate(clip, None, keep_height=True, floor=0.0)


def test_bfloat16_arithmetic_moves_the_default_model_by_little():
    from rootmotion.estimation import resolve_estimator, root_trajectory

    clip = procedural.walk_clip(seconds=5.0).motion
    model = resolve_estimator(None)
    exact = root_trajectory(clip, model, precision="float32")
    fast = root_trajectory(clip, model, precision="bfloat16")
    assert 0 < np.abs(fast - exact).max() < 2.0  # cm; the model's own error here is ~17 cm
    from rootmotion.estimation.estimate import network_for

    network = network_for(model, "bfloat16")  # the network's weights in bfloat16, made once; the model's own untouched
    assert network is network_for(model, "bfloat16") and network_for(model, "float32") is model
    assert next(network.model.parameters()).dtype == torch.bfloat16 and next(model.model.parameters()).dtype == torch.float32
    with pytest.raises(rootmotion.InputError, match="precision"):
        root_trajectory(clip, model, precision="float16")


def test_the_default_hop_leaves_every_window_an_overlap_to_stitch_on():
    from rootmotion.estimation.stitch import default_hop

    assert default_hop(256) == 128  # the default model's window: every frame in two windows
    assert all(0 < default_hop(length) < length for length in range(2, 5000))


def test_whole_clip_evaluation_scores_windows_of_the_stitched_estimate(kinematic, tmp_path):
    from rootmotion.datasets import WindowDataset, preprocess
    from rootmotion.evaluation import evaluate

    for seconds in (5.0, 7.0):
        procedural.walk_clip(seconds=seconds).motion.save(tmp_path / f"walk-{seconds:g}.bvh")
    dataset = WindowDataset(preprocess(sorted(tmp_path.glob("*.bvh")), 60.0, cache=False, progress=False), 128, 32)
    whole = evaluate(kinematic, dataset, whole_clips=True)
    alone = evaluate(kinematic, dataset)
    assert whole["windows"] == alone["windows"] == len(dataset)
    # planted feet: the kinematic path is exact, so any misaligned window would show
    assert whole["overall"]["mse_cm2"] < 1e-6 and alone["overall"]["mse_cm2"] < 1e-6
    shifted = evaluate(kinematic, dataset, whole_clips=True, hop=100)
    assert shifted["overall"]["mse_cm2"] < 1e-6


def test_a_root_on_the_floor_under_the_hips_gets_the_hips_estimate(tmp_path):
    """Unreal's ``root`` stands on the floor and turns; the pelvis (here Hips) moves under it.
    The model estimates the hips, and the root goes where it was from them: the hips' path is
    the one estimated on the rig with the hips as the root, in memory and streamed."""
    from rootmotion.estimation import estimate_file
    from rootmotion.estimation.estimate import estimated_joint, resolve_estimator
    from rootmotion.kinematics import quaternions as quat

    clip = procedural.walk(seconds=2.0, fps=30.0, turn_deg_per_s=20.0)
    rotations, positions = clip.forward_kinematics()
    hips = clip.index("Hips")
    floor = positions[:, hips] * [1.0, 0.0, 1.0]
    turn = quat.about_axis("Y", np.linspace(0.0, 0.5, clip.num_frames))  # the root's own yaw
    local = clip.rotations.copy()
    local[:, 0], local[:, hips] = turn, quat.multiply(quat.conjugate(turn), rotations[:, hips])
    offsets = np.broadcast_to(clip.offsets, (clip.num_frames, *clip.offsets.shape)).copy()
    offsets[:, hips] = quat.rotate(quat.conjugate(turn), positions[:, hips] - floor)
    unreal = clip.replace(root=0, root_positions=floor, rotations=local, offsets=offsets)
    np.testing.assert_allclose(unreal.global_positions()[:, 1:], positions[:, 1:], atol=1e-6)  # all but the root
    model = resolve_estimator()
    assert estimated_joint(unreal, model) == hips and estimated_joint(clip, model) == clip.root
    expected = estimate(clip, model, precision="float32").global_positions()[:, hips]
    got = estimate(unreal, model, precision="float32")
    np.testing.assert_allclose(got.global_positions()[:, hips], expected, atol=1e-2)  # float32 features from other sums
    assert np.abs(got.root_positions[:, 1]).max() < 20  # near the floor (off by the estimate's error and the rigs' floors), not at hip height (90)
    unreal.save(tmp_path / "unreal.bvh")
    streamed = estimate_file(tmp_path / "unreal.bvh", tmp_path / "unreal-root.bvh", model, block_bytes=1 << 14, precision="float32")
    assert streamed.root == "joint_Root"
    written = rootmotion.load(tmp_path / "unreal-root.bvh")
    np.testing.assert_allclose(written.global_positions()[:, hips], expected, atol=1e-2)


def test_fusing_with_a_networks_contacts_holds_the_feet_it_says_are_down():
    """Contacts read from the pose hold the stance foot where the estimate's own speed could
    not tell it (a root far off): with the true contacts, sliding on them is all but gone,
    and the rule on the estimate does not see them."""
    from rootmotion.estimation.contacts import CONFIDENCE_RAMP, plant_feet, plant_on_contacts
    from rootmotion.evaluation.metrics import foot_sliding
    from rootmotion.features.contacts import foot_contacts

    clip, truth, feet, labels = _walk_and_its_feet()
    t = np.arange(len(truth))[:, None] / clip.fps
    far_off = truth + t * [60.0, 0.0, -40.0]  # 72 cm/s too fast: a rule on the estimate sees no foot at rest
    fused = plant_on_contacts(far_off, feet, clip.fps, labels)
    by_rule = plant_feet(far_off, feet, clip.fps, 80.0)
    in_contact = foot_contacts((truth[:, None] + feet)[None], clip.fps, 80.0)
    sliding = lambda roots: foot_sliding((roots[:, None] + feet)[None], in_contact)[0]
    assert sliding(fused) < 0.1 * sliding(far_off) and sliding(by_rule) > 0.5 * sliding(far_off)
    horizontal_error = lambda roots: np.linalg.norm((roots - truth)[:, [0, 2]], axis=1).mean()
    assert horizontal_error(fused) < 0.1 * horizontal_error(far_off)
    unsure = labels * CONFIDENCE_RAMP[0]  # no more than the gate's bottom: untouched
    np.testing.assert_allclose(plant_on_contacts(far_off, feet, clip.fps, unsure), far_off, atol=1e-9)


def test_heights_stand_on_the_stance_foot_at_the_networks_level():
    """Where the stance foot is down the root's height comes from it, at the level the
    network puts it: a height that wobbles comes back to the clip's own, one that is off by
    a constant stays off by it (the floor is the network's to know, or --floor's)."""
    from rootmotion.estimation.contacts import plant_on_contacts

    clip, truth, feet, labels = _walk_and_its_feet()
    wobble = np.random.default_rng(0).normal(scale=[0.0, 2.0, 0.0], size=truth.shape)
    error = lambda roots: np.abs(roots[:, 1] - truth[:, 1]).mean()
    assert error(plant_on_contacts(truth + wobble, feet, clip.fps, labels)) < 0.3 * error(truth + wobble)
    raised = plant_on_contacts(truth + wobble + [0.0, 5.0, 0.0], feet, clip.fps, labels)
    assert abs(np.median(raised[:, 1] - truth[:, 1]) - 5.0) < 0.5


def test_on_flat_ground_planted_feet_stand_on_the_floor_and_the_networks_level_follows_a_step_up():
    """Given the floor (the model's training data's), a planted stance foot stands on it
    whatever level the network puts it at; without, the network's level is followed, a
    step up onto a platform included."""
    from rootmotion.estimation.contacts import plant_on_contacts

    clip, truth, feet, labels = _walk_and_its_feet()
    floor = float(np.median((truth[:, None, 1] + feet[..., 1]).min(axis=1)))
    later = np.arange(len(truth)) >= len(truth) // 2
    stepped_up = truth + later[:, None] * [0.0, 20.0, 0.0]  # the network's answer: a platform halfway
    planted = labels.max(axis=1) > 0.9
    flat = plant_on_contacts(stepped_up + [0.0, 5.0, 0.0], feet, clip.fps, labels, floor=floor)
    assert np.abs(flat - truth)[planted & later, 1].mean() < 1.0 and np.abs(flat - truth)[planted & ~later, 1].mean() < 1.0
    followed = plant_on_contacts(stepped_up, feet, clip.fps, labels)
    assert 12.0 < np.median((followed - truth)[planted & later][-len(truth) // 8:, 1]) <= 20.0  # its level a 3-s mean


def test_smoothing_the_steps_keeps_the_start_the_travel_and_a_steady_walk():
    """Whittaker's smoother on the steps: a steady walk passes unchanged, a noisy one
    vibrates less the stronger it is, and its first position and whole travel stay exact."""
    from rootmotion.estimation.stitch import smooth_steps

    steady = np.arange(200)[:, None] * np.array([1.5, 0.0, -0.5]) + [3.0, 90.0, 1.0]
    np.testing.assert_allclose(smooth_steps(steady, 50.0), steady, atol=1e-9)
    noisy = steady + np.random.default_rng(2).normal(scale=0.5, size=steady.shape)
    third = lambda roots: np.linalg.norm(np.diff(roots, n=3, axis=0), axis=-1).mean()
    weak, strong = smooth_steps(noisy, 1.0), smooth_steps(noisy, 100.0)
    assert third(strong) < third(weak) < 0.5 * third(noisy)
    for smoothed in (weak, strong):
        np.testing.assert_allclose(smoothed[[0, -1]], noisy[[0, -1]], atol=1e-9)
    assert smooth_steps(noisy, 0.0) is noisy


def test_smoothing_keeps_the_steps_on_a_held_foot_closer_to_their_values():
    """Steps whose foot is held down move less than half as far from their value (the foot
    slides less), while the network's steps away from them are smoothed as before; the
    height is smoothed alike, and nothing held is the smoothing without it."""
    from rootmotion.estimation.stitch import smooth_steps

    rng = np.random.default_rng(3)
    path = np.cumsum(np.tile([1.0, 0.0, 0.2], (300, 1)) + rng.normal(scale=0.4, size=(300, 3)), axis=0)
    held = np.zeros(299)
    held[100:200] = 1.0
    plain, kept = smooth_steps(path, 0.5), smooth_steps(path, 0.5, held=held)
    moved = lambda smoothed: np.abs(np.diff(smoothed, axis=0) - np.diff(path, axis=0))[:, [0, 2]]
    inside = slice(110, 190)
    assert moved(kept)[inside].mean() < 0.5 * moved(plain)[inside].mean()
    np.testing.assert_allclose(moved(kept)[:90].mean(), moved(plain)[:90].mean(), rtol=1e-3)  # the rest smoothed as before
    np.testing.assert_allclose(kept[:, 1], plain[:, 1])
    np.testing.assert_allclose(smooth_steps(path, 0.5, held=np.zeros(299)), plain, atol=1e-9)


def test_smoothing_follows_the_bodys_own_jitter():
    """The same noisy path is smoothed more under a calm body than under a jittery one, and
    comes out vibrating as much as the rule allows, to 2 % (found, not picked from a grid);
    a path calmer than that is untouched, and none is smoothed beyond the strongest strength."""
    from rootmotion.estimation.stitch import STRENGTH_RANGE, root_to_body_jitter, smooth_like_body, smooth_steps

    _, truth, _, _ = _walk_and_its_feet()
    noisy = truth + np.random.default_rng(1).normal(scale=0.3, size=truth.shape)
    third = lambda roots: np.linalg.norm(np.diff(roots, n=3, axis=0), axis=-1).mean()
    calm, jittery = smooth_like_body(noisy, 0.2), smooth_like_body(noisy, 0.8)
    for smoothed, jitter in ((calm, 0.2), (jittery, 0.8)):
        assert 0.98 * root_to_body_jitter(1) * jitter <= third(smoothed) <= root_to_body_jitter(1) * jitter
    assert third(calm) < third(jittery)
    np.testing.assert_array_equal(smooth_like_body(truth, 10 * third(truth)), truth)
    # a body calmer than any capture (a clean keyframed clip's hips) asks for no more than the strongest strength
    np.testing.assert_allclose(smooth_like_body(noisy, 1e-4), smooth_steps(noisy, STRENGTH_RANGE[1]))


def test_the_smoothers_penalty_is_the_fourth_difference_of_the_path_on_the_clips_frames():
    """The banded D'D that smooth_steps solves with is that of the path's fourth difference
    at the stride, the path built from the steps, at every stride."""
    from rootmotion.estimation.stitch import penalty_bands

    count = 30
    path_of_steps = np.tril(np.ones((count + 1, count)), -1)  # positions from the steps, the first at 0
    for stride in (1, 2, 3):
        fourth = np.zeros((count + 1 - 4 * stride, count + 1))
        for k, c in enumerate([1.0, -4.0, 6.0, -4.0, 1.0]):
            fourth[:, k * stride : k * stride + len(fourth)] += c * np.eye(len(fourth))
        expected = (fourth @ path_of_steps).T @ (fourth @ path_of_steps)
        bands = penalty_bands(count, stride)
        width = len(bands)
        rows, columns = np.triu_indices(count)
        inside = columns - rows < width
        rebuilt = np.zeros((count, count))
        rebuilt[rows[inside], columns[inside]] = bands[width - 1 + rows[inside] - columns[inside], columns[inside]]
        np.testing.assert_allclose(rebuilt + np.triu(rebuilt, 1).T, expected, atol=1e-9)
        assert np.abs(np.triu(expected, width)).max() == 0.0  # nothing outside the bands


def test_smoothing_a_30_fps_clip_spends_nothing_between_its_frames():
    """Penalised on the clip's own frames (every second model frame of a 30 fps clip), the
    smoother leaves a vibration that only the model's in-between frames carry as it is (the
    clip never shows it), and brings the vibration on the clip's frames to the bound there,
    which is the coarser rate's (the captured root shakes more against its body at 30 fps)."""
    from rootmotion.estimation.stitch import root_to_body_jitter, smooth_like_body, smooth_steps, third_difference

    _, truth, _, _ = _walk_and_its_feet()
    noisy = truth + np.random.default_rng(5).normal(scale=0.3, size=truth.shape)
    between = 0.4 * (-1.0) ** np.arange(len(truth))[:, None] * np.array([1.0, 1.0, 1.0])  # flips every model frame
    np.testing.assert_allclose(smooth_steps(noisy + between, 5.0, stride=2), smooth_steps(noisy, 5.0, stride=2) + between, atol=1e-6)
    moved = np.abs(smooth_steps(noisy + between, 5.0) - smooth_steps(noisy, 5.0) - between).max()
    assert moved > 0.2  # penalised on every model frame instead, the smoother takes it away
    on_frames = lambda roots: np.linalg.norm(third_difference(roots, 2), axis=-1).mean()
    smoothed = smooth_like_body(noisy, 0.5, stride=2)
    bound = root_to_body_jitter(2)
    assert bound > root_to_body_jitter(1) and root_to_body_jitter(4) == bound
    assert 0.98 * bound * 0.5 <= on_frames(smoothed) <= bound * 0.5 < on_frames(noisy)


def test_smoothing_takes_the_vibration_from_the_height_first():
    """The height, where a network's answers vibrate and a captured path moves slowly, is
    smoothed more strongly than the path on the ground: a path vibrating alike in every
    direction comes out with its height calmer than its ground path."""
    from rootmotion.estimation.stitch import VERTICAL_STRENGTH, smooth_steps, third_difference

    assert VERTICAL_STRENGTH > 1.0
    steady = np.arange(300)[:, None] * np.array([1.5, 0.0, -0.5]) + [3.0, 90.0, 1.0]
    noisy = steady + np.random.default_rng(6).normal(scale=0.5, size=steady.shape)
    third = np.abs(third_difference(smooth_steps(noisy, 0.05))).mean(axis=0)
    assert third[1] < 0.5 * min(third[0], third[2])


def test_step_features_mean_the_same_on_any_body_and_follow_the_stance_point():
    from rootmotion.estimation.contacts import STEP_FEATURES, step_features

    generator = np.random.default_rng(0)
    frames = 90
    roots = np.cumsum(generator.normal(0, 1.0, (frames, 3)), axis=0)
    feet = generator.normal(0, 5.0, (frames, 4, 3)) + [0.0, -80.0, 0.0]
    contacts = generator.uniform(0, 1, (frames, 4))
    features = step_features(roots, feet, 60.0, contacts, 80.0)
    assert features.shape == (frames - 1, STEP_FEATURES) and np.isfinite(features).all()
    np.testing.assert_allclose(step_features(roots * 2.5, feet * 2.5, 60.0, contacts, 200.0), features, atol=1e-9)  # a giant
    feet[:, 3, 1] = -100.0  # the right toe far below the rest: the stance point of every step
    features = step_features(roots, feet, 60.0, contacts, 80.0)
    np.testing.assert_allclose(features[:, 0], contacts[:-1, 3])  # its probability
    np.testing.assert_allclose(features[:, 1], contacts[:-1, 2])  # its foot's other point's
    np.testing.assert_allclose(features[:, 2], contacts[:-1, :2].max(axis=1))  # the other foot's surest
    assert (features[:, 3] > 0.1).all()  # the other foot well above it, in legs


def test_a_body_standing_still_gets_the_stance_foot_whole_whatever_the_learned_fusion_says():
    from rootmotion.estimation.contacts import STANDING
    from rootmotion.estimation.estimate import NetworkPass, learned_stance

    frames = 40
    feet = np.tile([[-10.0, -80.0, 0.0], [-10.0, -84.0, 12.0], [10.0, -80.0, 0.0], [10.0, -84.0, 12.0]], (frames, 1, 1))
    feet[:, :, 0] += np.sin(np.arange(frames) / 6.0)[:, None] * 0.5  # the hips sway over still feet
    roots = np.zeros((frames, 3))
    unsure = lambda steps: torch.full(steps.shape[:-1], 0.3)  # a fusion that trusts the network
    for probability, moving, whole in ((0.95, 0.0, True), (STANDING[0] - 0.1, 0.0, False), (0.95, 1.0, False)):
        moved = feet.copy()
        moved[:, :, 2] -= np.arange(frames)[:, None] * moving  # 60 cm/s under the root: walking
        stance, share = learned_stance(unsure, NetworkPass(roots, np.full((frames, 4), probability), moved, 80.0, None), 60.0)
        assert len(share) == frames - 1 and np.allclose(share, 1.0 if whole else 0.3)


def test_every_estimator_has_the_one_estimator_interface_and_a_baseline_answers_as_a_network_without_contacts(walk_clips, kinematic):
    """The shipped models and both baselines carry every attribute estimation reads (no
    getattr with a default of its own), and a baseline called for contacts says it has none."""
    import torch

    from rootmotion.models.baselines import StaticBaseline
    from rootmotion.models.estimator import load_estimator
    from rootmotion.models.interface import Estimator
    from rootmotion.pretrained import SHIPPED, model_path

    static = StaticBaseline.fit(walk_clips, window=128)
    for estimator in [static, kinematic, *(load_estimator(model_path(name)) for name in SHIPPED)]:
        assert isinstance(estimator, Estimator), type(estimator).__name__
    assert not isinstance(types.SimpleNamespace(joint_names=[], fps=60.0), Estimator)
    features = torch.from_numpy(walk_clips.features[None, :128]).float()
    roots, contacts = kinematic(features, None, with_contacts=True)
    assert contacts is None and torch.equal(roots, kinematic(features))
    assert static.plants_feet is False and static.smoothing == 0.0 and kinematic.parents == [int(p) for p in walk_clips.parents]


def test_the_demos_jitter_is_taken_on_the_clips_frames_that_the_model_has():
    """As the reports take it: a 120 fps clip's every second frame for a 60 fps model, so the
    truth scores the same through either; every frame where no model rate is given."""
    from rootmotion.demo import clip_metrics
    from rootmotion.evaluation.metrics import native_jitter
    from rootmotion.features import motion_features

    truth = procedural.walk(seconds=2.0, fps=120.0, speed_cm_s=120.0)
    roots = motion_features(truth)[1]
    on_both, on_every = clip_metrics(truth, truth, 60.0), clip_metrics(truth, truth)
    assert on_both["jitter_true_m_s3"] == on_both["jitter_m_s3"] == pytest.approx(native_jitter(roots, 120.0, 2))
    assert on_every["jitter_true_m_s3"] == pytest.approx(native_jitter(roots, 120.0, 1), rel=1e-6)
    assert on_both["jitter_true_m_s3"] != pytest.approx(on_every["jitter_true_m_s3"], rel=1e-3)
