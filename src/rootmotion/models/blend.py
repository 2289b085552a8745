"""The learned fusion: per step of a clip, how much of the stance foot's step to take
against the network's own (ours; :func:`rootmotion.estimation.contacts.plant_on_contacts`
blends the two).

The fixed rule (the network's contact probability of the stance point, ramped) trusts the
network exactly where it is wrong: in HDM05's kicks it gives a foot stepping off at 2 m/s
a probability of 0.9 and the foot that lands and stays 0.3-0.8, and on runs the rules a
person writes from the pose (the stance point low, or slow under the root) fail, because
a landing foot is low and moves with the body. This small perceptron reads both, the
network's probabilities and what the pose shows (:func:`~rootmotion.estimation.contacts.step_features`),
and is fitted after the network on the training clips so that the blended path stays on
the ground truth's (:mod:`rootmotion.training.blend`). Ours, not the paper's.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn


class StepBlend(nn.Module):
    """Step features (S, F), standardised by the training data's ``mean`` and ``std``, ->
    (S,) weights in [0, 1]: the stance foot's share of each step, the mean of ``members``
    perceptrons fitted alike from other seeds (one alone moved HDM05's MSE by 10 %)."""

    def __init__(self, features: int, hidden: int = 32, members: int = 1):
        super().__init__()
        self.members = nn.ModuleList(
            nn.Sequential(nn.Linear(features, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1))
            for _ in range(members))
        self.register_buffer("mean", torch.zeros(features))
        self.register_buffer("std", torch.ones(features))

    def member(self, index: int, features: Tensor) -> Tensor:
        return torch.sigmoid(self.members[index]((features - self.mean) / self.std))[..., 0]

    def forward(self, features: Tensor) -> Tensor:
        return torch.stack([self.member(index, features) for index in range(len(self.members))]).mean(dim=0)

    def config(self) -> dict[str, int]:
        first = self.members[0][0]
        return {"features": first.in_features, "hidden": first.out_features, "members": len(self.members)}
