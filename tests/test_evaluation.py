import numpy as np
import pytest

from rootmotion import procedural
from rootmotion.datasets import WindowDataset, preprocess
from rootmotion.estimation.estimate import on_clip_frames
from rootmotion.evaluation import evaluate
from rootmotion.evaluation.metrics import jitter, jitter_step, native_jitter
from rootmotion.models.baselines import KinematicBaseline


def test_jitter_is_measured_on_the_clips_own_frames_not_the_resampled_ones(tmp_path):
    """A 30 fps walk resampled to 60 by linear interpolation has a spike in its third
    difference at every source frame; the reported jitter is the clip's own at 30 fps."""
    walk = procedural.walk(seconds=6.0, fps=30.0)
    walk.save(tmp_path / "walk.bvh")
    clips = preprocess([tmp_path / "walk.bvh"], 60.0, progress=False)
    assert clips.native_fps.tolist() == [30.0]
    np.testing.assert_allclose(clips.native_roots(0), walk.root_positions, atol=1e-3)
    own = native_jitter(walk.root_positions, 30.0)
    resampled = float(jitter(clips.root_positions[None].astype(np.float64), np.ones((1, len(clips.root_positions)), bool), 60.0)[0])
    assert resampled > 3 * own  # what a 60 fps measure of this clip would say: mostly the interpolation
    dataset = WindowDataset(clips, 128, 32)
    solver = KinematicBaseline.fit(clips, 128)
    for whole_clips in (False, True):
        result = evaluate(solver, dataset, whole_clips=whole_clips)["overall"]
        assert 0.8 * own < result["jitter_true_m_s3"] < 1.25 * own
        assert result["jitter_m_s3"] < 0.5 * resampled


def test_a_path_brought_onto_a_finer_rate_does_not_vibrate_at_the_coarse_rates_frames():
    """The estimate is made at 60 fps and written on a 120 fps clip's frames: a smooth path
    must stay smooth there (linear interpolation's third difference spikes every other frame)."""
    t = np.arange(121) / 60.0
    path = np.stack([130 * t, 90 + 3 * np.sin(2 * np.pi * 2 * t), 10 * np.sin(2 * np.pi * 0.5 * t)], axis=1)
    fine = on_clip_frames(path, 60.0, 120.0, 241)
    np.testing.assert_allclose(fine[::2], path, atol=1e-9)  # through every source frame
    t120 = np.arange(241) / 120.0
    exact = np.stack([130 * t120, 90 + 3 * np.sin(2 * np.pi * 2 * t120), 10 * np.sin(2 * np.pi * 0.5 * t120)], axis=1)
    assert native_jitter(fine[6:-6], 120.0) < 1.1 * native_jitter(exact[6:-6], 120.0)


def test_a_fine_clips_jitter_is_taken_on_the_frames_a_60_fps_estimate_has():
    """On a 120 fps capture the frames between the model's carry vibration no 60 fps estimate
    can make: the truth itself, through 60 fps and back, would score under half its jitter.
    Taken every second frame, it scores exactly the truth's."""
    assert (jitter_step(120.0, 60.0), jitter_step(30.0, 60.0), jitter_step(60.0, 60.0), jitter_step(100.0, 60.0)) == (2, 1, 1, 2)
    t = np.arange(481) / 120.0
    truth = np.stack([130 * t, 90 + 3 * np.sin(2 * np.pi * 2 * t), np.zeros_like(t)], axis=1)
    truth[:, 1] += 0.05 * np.where(np.arange(len(t)) % 2, 1.0, -1.0)  # a marker's vibration at 120 fps
    through = on_clip_frames(truth[::2], 60.0, 120.0, len(t))
    assert native_jitter(through, 120.0) < 0.5 * native_jitter(truth, 120.0)
    assert native_jitter(through, 120.0, 2) == pytest.approx(native_jitter(truth, 120.0, 2), rel=1e-9)
