"""The learned fusion: per step of a clip, how much of the stance foot's step to take
against the network's own (ours; :func:`rootmotion.estimation.contacts.plant_on_contacts`
blends the two).

The fixed rule (the network's contact probability of the stance point, ramped) trusts the
network exactly where it is wrong: in HDM05's kicks it gives a foot stepping off at 2 m/s
a probability of 0.9 and the foot that lands and stays 0.3-0.8, and on runs the rules a
person writes from the pose (the stance point low, or slow under the root) fail, because
a landing foot is low and moves with the body. This small network reads both, the
network's probabilities and what the pose shows (:func:`~rootmotion.estimation.contacts.step_features`),
over a quarter of a second of steps around each (a foot that has stayed down through a
kick, or one about to land), and is fitted after the network on the training clips so that
the blended path stays on the ground truth's (:mod:`rootmotion.training.blend`). Ours, not
the paper's.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor, nn


class _OverSteps(nn.Module):
    """A 1D convolution over the steps of (..., S, F) features: each step's first layer reads
    ``kernel`` steps around it (edges repeated)."""

    def __init__(self, features: int, hidden: int, kernel: int):
        super().__init__()
        self.conv = nn.Conv1d(features, hidden, kernel, padding=kernel // 2, padding_mode="replicate")

    def forward(self, features: Tensor) -> Tensor:
        flat = features.reshape(-1, *features.shape[-2:]).transpose(1, 2)
        return self.conv(flat).transpose(1, 2).reshape(*features.shape[:-1], -1)


class StepBlend(nn.Module):
    """Step features (..., S, F), standardised by the training data's ``mean`` and ``std``,
    -> (..., S) weights in [0, 1]: the stance foot's share of each step, the mean of
    ``members`` small networks fitted alike from other seeds (one alone moved HDM05's MSE by
    10 %). Each one's first layer reads ``kernel`` steps centred on the step (1: that step
    alone, a perceptron), the rest that step's own. ``fitted_on``: the names of the sets it was
    fitted on, kept for the model card."""

    def __init__(self, features: int, hidden: int = 32, members: int = 1, kernel: int = 1, fitted_on: list[str] | None = None):
        super().__init__()
        if kernel < 1 or kernel % 2 == 0:
            raise ValueError(f"the blend's kernel must be a positive odd number of steps, got {kernel}")
        first = (lambda: nn.Linear(features, hidden)) if kernel == 1 else (lambda: _OverSteps(features, hidden, kernel))
        self.members = nn.ModuleList(
            nn.Sequential(first(), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1))
            for _ in range(members))
        self.hidden, self.kernel, self.fitted_on = hidden, kernel, list(fitted_on) if fitted_on else None
        self.register_buffer("mean", torch.zeros(features))
        self.register_buffer("std", torch.ones(features))

    def member(self, index: int, features: Tensor) -> Tensor:
        return torch.sigmoid(self.members[index]((features - self.mean) / self.std))[..., 0]

    def forward(self, features: Tensor) -> Tensor:
        return torch.stack([self.member(index, features) for index in range(len(self.members))]).mean(dim=0)

    def config(self) -> dict[str, Any]:
        return {"features": int(self.mean.numel()), "hidden": self.hidden, "members": len(self.members),
                **({"kernel": self.kernel} if self.kernel > 1 else {}), **({"fitted_on": self.fitted_on} if self.fitted_on else {})}
