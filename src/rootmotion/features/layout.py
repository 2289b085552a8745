"""Where a rig's feet and legs are in its feature vectors (:func:`.paper.motion_features`):
what the losses, the metrics, the baselines and the estimator read out of the features, found
once per rig instead of at each of them."""

from __future__ import annotations

import dataclasses
from typing import Sequence

from .contacts import leg_chains, leg_length
from .paper import foot_joints, split_features


@dataclasses.dataclass(frozen=True)
class FeatureLayout:
    """The feature layout of a rig of ``joints`` joints (root first).

    ``feet``: the foot points, as indices into the root-relative positions (a joint's index
    less one: the features hold no position for the root). ``legs``: each leg's chain of
    joint indices (:func:`.contacts.leg_chains`); None where the rig's parents are unknown.
    Every method takes numpy arrays or torch tensors of features (..., C)."""

    joints: int
    feet: tuple[int, ...]
    legs: dict[str, list[int]] | None = dataclasses.field(default=None, compare=False)

    @classmethod
    def of(cls, joint_names: Sequence[str], parents: Sequence[int] | None = None,
           feet: Sequence[int] | None = None) -> "FeatureLayout":
        """The layout of the rig named ``joint_names``; ``feet``: the foot joints (indices
        into ``joint_names``) where not those named as feet (:func:`.paper.foot_joints`), such
        as a model's contact points. The root, which has no relative position, is never a foot."""
        names = list(joint_names)
        points = foot_joints(names) if feet is None else feet
        legs = None if parents is None else leg_chains(names, [int(p) for p in parents])
        return cls(len(names), tuple(int(j) - 1 for j in points if j > 0), legs)

    def relative(self, features):
        """(..., J-1, 3) the joints' positions relative to the root."""
        return split_features(features, self.joints)[1]

    def foot_positions(self, features):
        """(..., F, 3) the foot points' positions relative to the root."""
        return self.relative(features)[..., list(self.feet), :]

    def leg_length(self, features, mask=None):
        """(W,) the hip-to-ankle length of windows of features (W, N, C), averaged over both
        legs and the valid frames of ``mask`` (W, N) (:func:`.contacts.leg_length`)."""
        if self.legs is None:
            raise ValueError("the leg length needs the rig's parents; this layout was made without them")
        return leg_length(self.relative(features), self.legs, mask)


def root_children(parents: Sequence[int] | None) -> list[int]:
    """The joints hung straight from the root (index 0), as indices into the root-relative
    positions (a joint's index less one); none where the parents are unknown (None).
    Their relative positions move only as the root turns: the capture's own vibration of
    the root's markers, which its translation shares."""
    if parents is None:
        return []
    return [j - 1 for j, parent in enumerate(parents) if parent == 0 and j > 0]
