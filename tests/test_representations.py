import numpy as np
import pytest
import torch

from rootmotion import procedural
from rootmotion.features import motion_features, turn_about_vertical, window_targets
from rootmotion.features.representations import (
    HeadingRepresentation,
    make_representation,
    side_of,
)


@pytest.fixture(scope="module")
def walk_windows():
    clip = procedural.walk(seconds=2.0, turn_deg_per_s=20.0)
    features, roots = motion_features(clip)
    subtree = clip.descendants()
    names = [clip.joint_names[j] for j in subtree]
    position = {int(j): i for i, j in enumerate(subtree)}
    parents = [position.get(int(clip.parents[j]), -1) for j in subtree]
    features = torch.from_numpy(features[None, :100]).float()
    targets = torch.from_numpy(window_targets(roots[None, :100])).float()
    return names, parents, features, targets


def test_sides():
    assert [side_of(n) for n in ("Foot_L", "LeftUpLeg", "right_hip", "l_knee", "Hips", "Spine")] == [
        "left", "left", "right", "left", None, None]


def test_heading_targets_decode_back(walk_windows):
    names, parents, features, targets = walk_windows
    representation = make_representation({"name": "heading"}, names, parents)
    assert representation.legs["left"][1] == names.index("UpperLeg_L")
    inputs, context = representation.encode(features, None)
    assert inputs.shape == (1, 100, representation.width())
    decoded = representation.decode(representation.encode_targets(features, targets, context), context)
    torch.testing.assert_close(decoded, targets, atol=1e-3, rtol=0)


def test_heading_inputs_do_not_depend_on_facing_or_size(walk_windows):
    names, parents, features, targets = walk_windows
    representation = HeadingRepresentation(names, parents)
    inputs, _ = representation.encode(features, None)
    turned, turned_targets = turn_about_vertical(features, targets, torch.tensor([2.0]), len(names))
    turned_inputs, context = representation.encode(turned, None)
    torch.testing.assert_close(turned_inputs, inputs, atol=1e-4, rtol=0)
    bigger = features.clone()
    bigger[..., 4 * len(names):] *= 1.2  # every root-relative position 20% further out
    bigger_inputs, bigger_context = representation.encode(bigger, None)
    torch.testing.assert_close(bigger_inputs, inputs, atol=1e-4, rtol=0)
    assert torch.allclose(bigger_context[2], context[2] * 1.2)


def test_heading_needs_two_legs(walk_windows):
    names, parents, _, _ = walk_windows
    renamed = [n.replace("_L", "_X") for n in names]
    with pytest.raises(ValueError, match="left and a right leg"):
        HeadingRepresentation(renamed, parents)


def test_training_with_heading_and_estimating(tiny_dataset, tmp_path):
    from rootmotion.estimation import estimate
    from rootmotion.models.estimator import load_estimator
    from rootmotion.training import TrainConfig, train

    config = TrainConfig(model="attention", data=[str(tiny_dataset)], window=32, stride=8, batch_size=4, epochs=2,
                         model_options={"hidden": 16, "heads": 2}, out=str(tmp_path / "run"), threads=1, representation="heading")
    run = train(config, progress=False)
    estimator = load_estimator(run)
    assert estimator.representation.name == "heading"
    clip = procedural.run(seconds=1.5, fps=30.0)
    estimated = estimate(clip, estimator)
    assert estimated.num_frames == clip.num_frames and np.isfinite(estimated.root_positions).all()
