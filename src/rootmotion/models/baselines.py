"""Two non-learned baselines that run through the same evaluation path as the networks.

- ``static``: the root stays where the window starts, at the training data's mean height.
- ``kinematic``: the method the paper argues against. The lowest foot point (over the two
  frames of a step) is the stance foot and stays planted from one frame to the next, which moves the root by the opposite
  of that foot's motion relative to the root; the root's height puts the lowest foot point
  at its usual contact height. Exact while one foot is truly planted (walking), wrong in
  flight phases (running, dashing), where no foot is on the ground.

Each takes features (B, N, C) and a mask and returns root positions (B, N, 3) in cm, with
X and Z relative to the window's first frame, like the networks.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor, nn

from ..features import FeatureLayout
from ..features.contacts import feet_end_at_ankles, stance_points


class Baseline(nn.Module):
    """What a baseline has of the estimator interface (:class:`.interface.Estimator`): a
    skeleton's names and no network's extras; estimate() neither smooths nor plants its path."""

    parents: list[int] | None = None
    representation = None
    bone_lengths = offsets = contact_points = None
    smoothing: float | str = 0.0
    plants_feet = plants_from_contacts = False
    floor_in_legs = ankle_floor_in_legs = travel_gain = blend = licence = None

    def forward(self, features: Tensor, mask: Tensor | None = None, with_contacts: bool = False):
        """Root positions (B, N, 3) in cm; ``with_contacts``: and None, a baseline's contacts."""
        roots = self.root_positions(features, mask)
        return (roots, None) if with_contacts else roots

    def root_positions(self, features: Tensor, mask: Tensor | None) -> Tensor:
        raise NotImplementedError


class StaticBaseline(Baseline):
    model_name = "static"

    def __init__(self, joint_names: list[str], fps: float, window: int, height: float):
        super().__init__()
        self.joint_names, self.fps, self.window, self.height = list(joint_names), fps, window, float(height)

    @classmethod
    def fit(cls, clips, window: int = 256) -> "StaticBaseline":
        return cls(clips.joint_names, clips.fps, window, float(clips.root_positions[:, 1].mean()))

    def root_positions(self, features: Tensor, mask: Tensor | None = None) -> Tensor:
        roots = torch.zeros(*features.shape[:-1], 3, dtype=features.dtype, device=features.device)
        roots[..., 1] = self.height
        return roots


def floor_height(clips, frames: np.ndarray | None = None) -> float:
    """cm: the median over the clips' frames (those of the boolean mask ``frames``, or all) of
    their lowest foot point's height, where a rig's feet stand on its floor (the stance-foot
    solver's one number)."""
    features, roots = (clips.features, clips.root_positions) if frames is None else (clips.features[frames], clips.root_positions[frames])
    feet = FeatureLayout.of(clips.joint_names).foot_positions(features)
    return float(np.median((feet[:, :, 1] + roots[:, 1:2]).min(axis=1)))


def median_leg(clips, frames: np.ndarray | None = None) -> float:
    """cm: the clips' median leg length (hip to ankle, the unit of the networks' answers,
    :mod:`rootmotion.features.representations`), over their first 100,000 frames (of the mask ``frames``)."""
    layout = FeatureLayout.of(clips.joint_names, clips.parents)
    features = clips.features if frames is None else clips.features[frames]
    return float(np.median(layout.leg_length(features[:100_000, None])))  # each frame a window


def floor_in_legs(clips, frames: np.ndarray | None = None) -> float:
    """:func:`floor_height` in leg lengths: what a trained model keeps of its training
    data's floor, so that a smaller body's feet stand proportionally lower
    (:func:`rootmotion.estimation.contacts.plant_on_contacts`)."""
    return floor_height(clips, frames) / median_leg(clips, frames)


def ankle_ended(clips) -> np.ndarray:
    """(clips,) which clips' rigs end their feet at the ankles (:func:`~rootmotion.features.contacts.feet_end_at_ankles`)."""
    layout = FeatureLayout.of(clips.joint_names, clips.parents)
    found = []
    for index in range(len(clips)):
        features = clips.clip(index)[0][:2000]
        found.append(feet_end_at_ankles(layout.foot_positions(features), float(np.median(layout.leg_length(features[:, None])))))
    return np.array(found, dtype=bool)


def floors_in_legs(clips) -> tuple[float, float | None]:
    """:func:`floor_in_legs` of the clips whose rigs have toes (of all, where none has), and
    the floor of their ankles (:func:`ankle_floor_in_legs`): the lowest foot point of a rig
    without toes is its ankle, which stands higher (docs/measurements.md, "The floor of a
    rig without toes")."""
    ended = ankle_ended(clips)
    toed = None if ended.all() or not ended.any() else ~np.repeat(ended, clips.lengths())
    return floor_in_legs(clips, toed), ankle_floor_in_legs(clips)


def ankle_floor_in_legs(clips) -> float | None:
    """In leg lengths, the median over the clips' frames of their lower ankle's height (the
    last joint of each leg's hip-to-ankle chain), on every rig, with toes or without: where a
    rig without toes, whose lowest foot point is its ankle, stands. None for a rig whose legs
    are not known."""
    layout = FeatureLayout.of(clips.joint_names, clips.parents)
    if layout.legs is None:
        return None
    ankles = [chain[-1] - 1 for chain in layout.legs.values()]  # into the root-relative positions
    heights = layout.relative(clips.features)[:, ankles, 1] + clips.root_positions[:, 1:2]
    return float(np.median(heights.min(axis=1))) / median_leg(clips)


def model_floor(estimator, clips) -> float | None:
    """The floor (in legs) that ``estimator`` puts ``clips``' planted feet on: its ankle floor
    where their rig ends its feet at the ankles and it keeps one, else its floor."""
    if estimator.ankle_floor_in_legs is not None and len(clips) and ankle_ended(clips)[0]:
        return estimator.ankle_floor_in_legs
    return estimator.floor_in_legs


class KinematicBaseline(Baseline):
    model_name = "kinematic"

    def __init__(self, joint_names: list[str], fps: float, window: int, contact_height: float, parents: list[int] | None = None):
        super().__init__()
        self.joint_names, self.fps, self.window = list(joint_names), fps, window
        self.parents = None if parents is None else [int(p) for p in parents]
        self.contact_height = float(contact_height)
        self.layout = FeatureLayout.of(self.joint_names)

    @classmethod
    def fit(cls, clips, window: int = 256, floor_in_legs: float | None = None) -> "KinematicBaseline":
        """Calibrate the one number it needs: the height of the lowest foot point in contact,
        the clips' own, or ``floor_in_legs`` leg lengths of theirs (a model's floor, kept from
        its training data: the solver told no more than the model is)."""
        floor = floor_height(clips) if floor_in_legs is None else floor_in_legs * median_leg(clips)
        return cls(clips.joint_names, clips.fps, window, floor, list(clips.parents))

    def root_positions(self, features: Tensor, mask: Tensor | None = None) -> Tensor:
        feet = self.layout.foot_positions(features)  # (B, N, F, 3) foot points relative to the root
        stance = stance_points(feet)[..., None, None].expand(-1, -1, 1, 3)  # the one stance rule
        planted = torch.gather(feet[..., :-1, :, :], -2, stance)
        following = torch.gather(feet[..., 1:, :, :], -2, stance)
        steps = -(following - planted)[..., 0, :]  # root moves opposite to the planted foot
        if mask is not None:
            steps = steps * mask[..., 1:, None]
        horizontal = torch.cumsum(steps, dim=-2)
        roots = torch.zeros(*features.shape[:-1], 3, dtype=features.dtype, device=features.device)
        roots[..., 1:, 0] = horizontal[..., 0]
        roots[..., 1:, 2] = horizontal[..., 2]
        roots[..., 1] = self.contact_height - feet[..., 1].min(dim=-1).values
        return roots


BASELINES = {"static": StaticBaseline, "kinematic": KinematicBaseline}
