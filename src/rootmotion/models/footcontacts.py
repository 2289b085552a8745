"""Contacts read from the feet alone: which foot points are planted, from their motion
relative to the root (ours, not the paper's).

The root network's own contact outputs read the whole pose, and on content unlike its
training (CMU's Indian dance and karate, held out) they miss most of the planted frames. A
small convolution that sees only the foot points (their heights, their height above the
lowest of them, their velocities, and each one's velocity against the other foot's same
point, all in leg lengths, :func:`rootmotion.features.contacts.contact_cues`) over a third
of a second has less to be misled by, and finds most of them there while it matches the
network on the network's own studios (``docs/measurements.md``, "What contacts can and
cannot give"). ``EstimateOptions.unfamiliar`` fuses by its probabilities, with the fusion
fitted on them.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor, nn

from ..features.contacts import CUES_PER_POINT, contact_cues


class FootContacts(nn.Module):
    """Cues (B, T, ``points`` * ``CUES_PER_POINT``), standardised by the training data's ``mean``
    and ``std``, -> contact logits (B, T, ``points``): a convolution over ``kernel`` frames,
    a second over ``kernel // 2``, then one per frame."""

    def __init__(self, points: int = 4, hidden: int = 64, kernel: int = 19):
        super().__init__()
        inputs = points * CUES_PER_POINT
        self.points, self.hidden, self.kernel = points, hidden, kernel
        second = kernel // 2 | 1
        self.net = nn.Sequential(
            nn.Conv1d(inputs, hidden, kernel, padding=kernel // 2, padding_mode="replicate"), nn.ReLU(),
            nn.Conv1d(hidden, hidden, second, padding=second // 2, padding_mode="replicate"), nn.ReLU(),
            nn.Conv1d(hidden, points, 1))
        self.register_buffer("mean", torch.zeros(inputs))
        self.register_buffer("std", torch.ones(inputs))

    def forward(self, cues: Tensor) -> Tensor:
        return self.net(((cues - self.mean) / self.std).transpose(1, 2)).transpose(1, 2)

    def probabilities(self, feet: np.ndarray, leg: float, fps: float) -> np.ndarray:
        """(T, ``points``) each foot point's probability of being planted from frame t to t+1,
        from the foot points ``feet`` (T, ``points``, 3) relative to the root, the leg length and the rate."""
        with torch.inference_mode():
            cues = torch.from_numpy(contact_cues(feet, leg, fps))[None]
            return torch.sigmoid(self(cues))[0].double().numpy()

    def config(self) -> dict[str, int]:
        return {"points": self.points, "hidden": self.hidden, "kernel": self.kernel}
