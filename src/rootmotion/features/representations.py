"""What a network sees and predicts, derived inside the estimator from the paper's features.

Every estimator takes the paper's features (see :mod:`.paper`) and returns root positions
in cm, X and Z relative to the window's first frame. Between the two, a representation
decides the network's inputs and outputs:

- ``paper``: the features as they are in, positions out (Kisa et al.).
- ``heading`` (ours, after the root-velocity representations of Holden et al.'s PFNN and
  NeMF): only root-relative joint positions are used, turned into each frame's heading
  frame (facing from the hip joints, yaw only) and divided by the leg length. The network
  sees those positions, their velocities and the heading's turn rate, and predicts the
  root's displacement per frame in the heading frame and its height, both in leg lengths;
  the estimator turns the displacements back to world axes and sums them. Nothing depends
  on which way the clip faces, on the rig's local joint axes (the quaternions are not
  used), or on the body's size, so it carries over to other rigs with the same joints and
  to other people.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

from .bodyparts import heading_of, side_of  # noqa: F401  (where they were first defined)
from .layout import FeatureLayout
from .paper import num_features, split_features


class PaperRepresentation:
    name = "paper"
    uses_rotations = True  # False: the network sees positions only, so any rig can be mapped in

    def __init__(self, joint_names: list[str], parents: list[int] | None = None):
        self.joints = len(joint_names)

    def width(self) -> int:
        return num_features(self.joints)

    def encode(self, features: Tensor, mask: Tensor | None) -> tuple[Tensor, Any]:
        return features, None

    def encode_targets(self, features: Tensor, targets: Tensor, context: Any) -> Tensor:
        return targets

    def decode(self, outputs: Tensor, context: Any) -> Tensor:
        return outputs

    def config(self) -> dict[str, Any]:
        return {"name": self.name}


class HeadingRepresentation(PaperRepresentation):
    name = "heading"
    uses_rotations = False

    def __init__(self, joint_names: list[str], parents: list[int] | None = None):
        super().__init__(joint_names)
        if parents is None:
            raise ValueError("the heading representation needs the skeleton's parents")
        self.layout = FeatureLayout.of(joint_names, parents)
        self.legs = self.layout.legs  # root, hip, ..., foot, in subtree indices

    def width(self) -> int:
        return 6 * (self.joints - 1) + 1

    def encode(self, features: Tensor, mask: Tensor | None) -> tuple[Tensor, Any]:
        _, relative = split_features(features, self.joints)
        positions = torch.cat([torch.zeros_like(relative[..., :1, :]), relative], dim=-2)  # root first
        heading = heading_of(positions[..., self.legs["left"][1], :], positions[..., self.legs["right"][1], :])  # (B, N)
        cos, sin = torch.cos(heading)[..., None], torch.sin(heading)[..., None]
        scale = self.layout.leg_length(features, mask)[:, None, None]  # (B, 1, 1)
        local = _turn(relative, cos[..., None], -sin[..., None]) / scale[..., None]
        step = torch.diff(relative, dim=1, prepend=relative[:, :1])
        velocity = _turn(step, cos[..., None], -sin[..., None]) / scale[..., None]
        turn = torch.remainder(torch.diff(heading, dim=1, prepend=heading[:, :1]) + torch.pi, 2 * torch.pi) - torch.pi
        inputs = torch.cat([local.flatten(-2), velocity.flatten(-2), turn[..., None]], dim=-1)
        return inputs, (cos, sin, scale)

    def encode_targets(self, features: Tensor, targets: Tensor, context: Any) -> Tensor:
        cos, sin, scale = context
        step = torch.diff(targets, dim=1, prepend=targets[:, :1])
        turned = _turn(step, cos, -sin)
        return torch.stack([turned[..., 0], targets[..., 1], turned[..., 2]], dim=-1) / scale

    def decode(self, outputs: Tensor, context: Any) -> Tensor:
        cos, sin, scale = context
        outputs = outputs * scale
        step = torch.stack([outputs[..., 0], torch.zeros_like(outputs[..., 0]), outputs[..., 2]], dim=-1)
        world = _turn(step, cos, sin)
        world = torch.cat([torch.zeros_like(world[:, :1]), world[:, 1:]], dim=1)  # the window starts at 0
        horizontal = torch.cumsum(world, dim=1)
        return torch.stack([horizontal[..., 0], outputs[..., 1], horizontal[..., 2]], dim=-1)

def _turn(vectors: Tensor, cos: Tensor, sin: Tensor) -> Tensor:
    """Rotate (..., 3) vectors about +Y by the angle whose cosine and sine are given."""
    x, y, z = vectors[..., 0], vectors[..., 1], vectors[..., 2]
    cos, sin = cos[..., 0], sin[..., 0]
    return torch.stack([cos * x + sin * z, y, -sin * x + cos * z], dim=-1)


REPRESENTATIONS = {r.name: r for r in (PaperRepresentation, HeadingRepresentation)}


def make_representation(config: dict[str, Any] | None, joint_names: list[str], parents: list[int] | None):
    config = dict(config or {"name": "paper"})
    name = config.pop("name")
    try:
        return REPRESENTATIONS[name](joint_names, parents, **config)
    except KeyError:
        raise ValueError(f"unknown representation {name!r}; known: {', '.join(REPRESENTATIONS)}") from None
