"""The floor a model puts planted feet on, by whether the rig has toes (models.baselines.floors_in_legs)."""

import numpy as np
import torch

from rootmotion import procedural
from rootmotion.features.contacts import feet_end_at_ankles


def test_foot_points_that_coincide_in_pairs_are_feet_that_end_at_the_ankles():
    rng = np.random.default_rng(0)
    ankles = rng.normal(size=(50, 2, 3)) * 10 + [[20.0, 0, 0], [-20.0, 0, 0]]
    toed = np.stack([ankles[:, 0], ankles[:, 0] + [0, -5, 12], ankles[:, 1], ankles[:, 1] + [0, -5, 12]], axis=1)
    ended = np.stack([ankles[:, 0], ankles[:, 0], ankles[:, 1], ankles[:, 1]], axis=1)
    assert not feet_end_at_ankles(toed, leg=80.0)
    assert feet_end_at_ankles(ended, leg=80.0)
    assert not feet_end_at_ankles(ankles, leg=80.0)  # one point per foot, apart


def _toeless(motion):
    """The clip with its toe joints moved onto the ankles, as a rig without toes is matched."""
    offsets = motion.offsets.copy()
    offsets[[i for i, name in enumerate(motion.joint_names) if name.startswith("Toes")]] = 0.0
    return motion.__class__(**{**motion.__dict__, "offsets": offsets})


def test_a_rig_without_toes_stands_on_the_model_s_ankle_floor(tmp_path):
    from rootmotion.estimation import stitched_trajectory
    from rootmotion.estimation.estimate import clip_features, resolve_estimator
    from rootmotion.models.estimator import load_estimator

    path = tmp_path / "open.pt"
    torch.save(resolve_estimator("open").checkpoint(), path)
    estimator = load_estimator(path)  # a copy: the shipped one is cached
    walk, toeless = procedural.walk(seconds=3.0), _toeless(procedural.walk(seconds=3.0))
    heights = {}
    for ankle in (None, estimator.floor_in_legs + 0.2):
        estimator.ankle_floor_in_legs = ankle
        heights[ankle] = [stitched_trajectory(clip_features(clip, estimator), estimator)[:, 1].mean() for clip in (walk, toeless)]
    (toes_before, toeless_before), (toes_after, toeless_after) = heights.values()
    assert abs(toes_after - toes_before) < 1e-6  # a rig with toes keeps the floor
    leg = 0.491 * 165.0  # the procedural body's hip-to-ankle length
    assert 0.1 * leg < toeless_after - toeless_before < 0.3 * leg  # the one without stands 0.2 legs higher


def test_the_floors_are_fitted_apart_for_rigs_with_toes_and_without_and_the_ankles_of_either_give_the_ankle_floor(tmp_path):
    from rootmotion.datasets import preprocess
    from rootmotion.models.baselines import floors_in_legs

    files = []
    for index, seconds in enumerate((3.0, 4.0)):
        walk = procedural.walk(seconds=seconds, seed=index)
        for name, motion in (("toes", walk), ("toeless", _toeless(walk))):
            files.append(tmp_path / f"{name}-{index}.bvh")
            motion.save(files[-1])
    toes, ankles = floors_in_legs(preprocess(files, 60.0, progress=False))
    # procedural toes stand on the floor; their ankles 0.039 of the body's height up, its legs 0.491 of it long
    assert abs(toes) < 0.005 and abs(ankles - 0.039 / 0.491) < 0.005
    toes_only, ankles_of_toes = floors_in_legs(preprocess(files[::2], 60.0, progress=False))  # all with toes
    assert abs(toes_only) < 0.005 and abs(ankles_of_toes - ankles) < 1e-6  # their ankles give the same ankle floor


def test_the_shipped_models_stand_a_rig_without_toes_on_its_ankles():
    """Each shipped model keeps an ankle floor, well above the floor its toes stand on."""
    from rootmotion.estimation.estimate import resolve_estimator

    for name in ("default", "open"):
        estimator = resolve_estimator(name)
        assert estimator.ankle_floor_in_legs is not None and estimator.ankle_floor_in_legs > estimator.floor_in_legs + 0.03, name
