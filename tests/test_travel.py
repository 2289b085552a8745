"""The network's travel calibration (rootmotion.estimation.travel) and its fit."""

import numpy as np
import pytest

from rootmotion import procedural
from rootmotion.estimation import EstimateOptions, stitched_trajectory
from rootmotion.estimation.travel import calibrated_travel, travel_gains

FPS, LEG = 30.0, 80.0


def _straight(speed_legs_s: float, frames: int = 90) -> np.ndarray:
    roots = np.zeros((frames, 3))
    roots[:, 2] = np.arange(frames) * speed_legs_s * LEG / FPS
    roots[:, 1] = 90.0 + np.sin(np.arange(frames) / 5.0)
    return roots


@pytest.mark.parametrize("speed, gain", [(0.5, 1.05), (2.0, 1.2), (5.0, 1.3)])
def test_the_network_steps_grow_with_its_speed_up_to_the_ceiling(speed, gain):
    roots = _straight(speed)
    np.testing.assert_allclose(travel_gains(roots, FPS, LEG, slope=0.1, largest=1.3), gain)
    scaled = calibrated_travel(roots, FPS, LEG, slope=0.1, largest=1.3)
    np.testing.assert_allclose(np.diff(scaled[:, 2]), gain * np.diff(roots[:, 2]))
    np.testing.assert_array_equal(scaled[0], roots[0])  # the same start
    np.testing.assert_array_equal(scaled[:, 1], roots[:, 1])  # heights as they are
    np.testing.assert_array_equal(calibrated_travel(roots, FPS, LEG, slope=0.0, largest=1.3), roots)


def test_a_model_with_a_calibration_travels_further_and_keeps_it_through_its_checkpoint(tmp_path):
    import torch

    from rootmotion.estimation.estimate import clip_features, resolve_estimator
    from rootmotion.models.estimator import load_estimator

    estimator = load_estimator(_saved(resolve_estimator("open"), tmp_path))  # a copy: the shipped one is cached
    motion = procedural.run(seconds=4.0)
    features = clip_features(motion, estimator)
    travel = lambda path: float(np.linalg.norm(path[-1, [0, 2]] - path[0, [0, 2]]))
    estimator.travel_gain = None
    plain = stitched_trajectory(features, estimator)
    estimator.travel_gain = {"slope": 0.1, "largest": 1.2}
    saved = tmp_path / "calibrated.pt"
    torch.save(estimator.checkpoint(), saved)
    calibrated = load_estimator(saved)
    assert calibrated.travel_gain == {"slope": 0.1, "largest": 1.2}
    further = stitched_trajectory(features, calibrated)
    assert 1.05 * travel(plain) < travel(further) <= 1.2 * travel(plain) + 1.0
    np.testing.assert_allclose(stitched_trajectory(features, calibrated, EstimateOptions(travel=False)), plain)


def _saved(estimator, tmp_path):
    import torch

    path = tmp_path / "open.pt"
    torch.save(estimator.checkpoint(), path)
    return path


def test_a_gain_that_changes_nothing_is_not_fitted(tmp_path):
    from rootmotion.estimation.estimate import resolve_estimator
    from rootmotion.training.travel import fit_travel_gain

    folder = procedural.write_set(tmp_path / "set", 3, seconds=6.0)
    (folder / "splits" / "val.txt").write_text((folder / "splits" / "train.txt").read_text())
    estimator = resolve_estimator("open")
    shipped = estimator.travel_gain
    lines = []
    assert fit_travel_gain(estimator, [str(folder)], slopes=(0.0,), largest=(1.2,), report=lines.append) is None
    assert len(lines) == 2 and lines[1].endswith("(mean 1.000 of without)")
    found = fit_travel_gain(estimator, [str(folder)], slopes=(0.0, 0.1), largest=(1.2,), report=lines.append)
    assert found is None, lines[-1]  # on its own procedural clips the open network travels right: any gain costs
    assert estimator.travel_gain == shipped  # the estimator itself is left as it was
