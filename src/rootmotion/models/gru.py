"""The paper's RNN baseline: the proposed model with its attention block replaced by GRUs.

Published design followed (Kisa, Endo and Kuriyama): Linear embedding with bias, a
bidirectional GRU block repeated 3 times without weight sharing, Layer Normalization, Leaky
ReLU, a per-frame fully-connected output layer, no positional encoding; 616,067 parameters
at 165 inputs and width 128. The count requires each GRU to take 128 inputs, so the two
directions are summed back to 128 channels rather than concatenated.

Our choices where the paper is silent:
- a residual connection around every GRU, mirroring the attention block's post-LN sublayers:
  ``h = LeakyReLU(LN(h + forward + backward))``;
- LN non-affine (the count requires it), after the residual sum; no dropout;
- LeakyReLU slope 0.2, after the embedding and after every LN;
- padded frames are packed away, so the backward direction starts at a clip's last real frame.
"""

from __future__ import annotations

import torch.nn.functional as F
from torch import Tensor, nn
from torch.nn.utils.rnn import pack_padded_sequence, pad_packed_sequence

from .registry import register


@register("gru")
class RootGRU(nn.Module):
    """Embedding, ``repeats`` residual bidirectional GRUs (directions summed), per-frame Linear."""

    def __init__(
        self,
        in_features: int,
        window: int = 256,
        *,
        hidden: int = 128,
        repeats: int = 3,
        negative_slope: float = 0.2,
    ) -> None:
        super().__init__()
        self.in_features = in_features
        self.window = window
        self.hidden = hidden
        self.repeats = repeats
        self.negative_slope = negative_slope
        self.embed = nn.Linear(in_features, hidden)
        self.grus = nn.ModuleList(
            nn.GRU(hidden, hidden, batch_first=True, bidirectional=True) for _ in range(repeats)
        )
        self.out = nn.Linear(hidden, 3)

    def config(self) -> dict[str, int | float]:
        return {
            "in_features": self.in_features,
            "window": self.window,
            "hidden": self.hidden,
            "repeats": self.repeats,
            "negative_slope": self.negative_slope,
        }

    def forward(self, features: Tensor, mask: Tensor | None = None) -> Tensor:
        """Root positions ``(B, N, 3)`` from features ``(B, N, C)``; ``mask`` is True on real frames.

        Real frames must come first in each row (padding at the end): lengths are ``mask.sum(1)``.
        """
        n = features.shape[1]
        lengths = None if mask is None else mask.sum(1).cpu()
        h = F.leaky_relu(self.embed(features), self.negative_slope)
        for gru in self.grus:
            if lengths is None:
                both, _ = gru(h)
            else:
                packed, _ = gru(pack_padded_sequence(h, lengths, batch_first=True, enforce_sorted=False))
                both, _ = pad_packed_sequence(packed, batch_first=True, total_length=n)
            ahead, behind = both.chunk(2, -1)  # forward and backward directions
            h = F.leaky_relu(F.layer_norm(h + ahead + behind, (self.hidden,)), self.negative_slope)
        return self.out(h)
