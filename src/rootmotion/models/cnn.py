"""The paper's CNN baseline: pix2pix's U-Net generator (Isola et al. 2017) made 1D.

Published design followed: the pix2pix U-Net (``UnetGenerator``) as the paper uses it, with
channel-concatenating skip connections, Layer Normalization and Leaky ReLU; every layer a
Conv1d / ConvTranspose1d with kernel 4, stride 2, padding 1; the pix2pix block order (no
norm on the outermost down conv, nor at the bottleneck, nor on the last up conv; LeakyReLU
before every down conv but the first, ReLU before every up conv). 167,746,819 parameters at
165 inputs and a 256-frame window, which pins ngf = 128 with channels capped at 2048, a
bias on every conv, and a parameter-free LN.

Our choices where the paper is silent:
- the depth follows the window, ``log2(window)`` levels, keeping pix2pix's one-frame
  bottleneck (8 levels, the paper's count, at 256 frames);
- LN per sample over (channels, frames), ``F.layer_norm(h, h.shape[1:])``, so no parameter
  depends on the length;
- LeakyReLU slope 0.2 on the down path and ReLU on the up path, as in pix2pix;
- no output Tanh (targets are not scaled to [-1, 1]); pix2pix's dropout (after the LN of the
  up convs at levels 5 to depth-1) is off by default;
- clips shorter than the window are zero-padded at the end, and padded frames of a longer
  batch are zeroed too, so the output never depends on what the padding held.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from .registry import register


def _norm(h: Tensor) -> Tensor:
    return F.layer_norm(h, h.shape[1:])


@register("cnn")
class RootUNet(nn.Module):
    """1D U-Net of ``log2(window)`` levels from the window down to a one-frame bottleneck and back."""

    def __init__(
        self,
        in_features: int,
        window: int = 256,
        *,
        ngf: int = 128,
        max_channels: int = 2048,
        negative_slope: float = 0.2,
        dropout: float = 0.0,
    ) -> None:
        super().__init__()
        if window < 2 or window & (window - 1):
            raise ValueError(
                f"RootUNet needs a window that is a power of two >= 2 (each of its log2(window) "
                f"levels halves the length down to one frame); got window={window}"
            )
        self.in_features = in_features
        self.window = window
        self.ngf = ngf
        self.max_channels = max_channels
        self.negative_slope = negative_slope
        self.dropout = dropout
        depth = window.bit_length() - 1
        channels = [min(ngf * 2**level, max_channels) for level in range(depth)]
        # Level i (0-based) halves the length into channels[i]; its up conv gets the skip from
        # level i concatenated with the level below's output (the bottleneck alone at the bottom).
        self.down = nn.ModuleList(
            nn.Conv1d(c_in, c_out, 4, stride=2, padding=1)
            for c_in, c_out in zip([in_features, *channels[:-1]], channels)
        )
        self.up = nn.ModuleList(
            nn.ConvTranspose1d(c_in, c_out, 4, stride=2, padding=1)
            for c_in, c_out in zip([2 * c for c in channels[:-1]] + [channels[-1]], [3, *channels[:-1]])
        )
        # pix2pix puts dropout on the num_downs - 5 levels just above the innermost one.
        self._up_dropout = [dropout if 4 <= level < depth - 1 else 0.0 for level in range(depth)]

    def config(self) -> dict[str, int | float]:
        return {
            "in_features": self.in_features,
            "window": self.window,
            "ngf": self.ngf,
            "max_channels": self.max_channels,
            "negative_slope": self.negative_slope,
            "dropout": self.dropout,
        }

    def forward(self, features: Tensor, mask: Tensor | None = None) -> Tensor:
        """Root positions ``(B, N, 3)`` from features ``(B, N, C)``, ``N <= window``.

        The convs cannot mask: ``mask`` (B, N, True on real frames) only zeroes padded frames.
        """
        n = features.shape[1]
        if n > self.window:
            raise ValueError(f"RootUNet built for window={self.window} got a sequence of {n} frames")
        if mask is not None:
            features = features.masked_fill(~mask[..., None], 0.0)
        h = F.pad(features.transpose(1, 2), (0, self.window - n))

        skips: list[Tensor] = []
        last = len(self.down) - 1
        for level, conv in enumerate(self.down):
            h = conv(h if level == 0 else F.leaky_relu(h, self.negative_slope))
            if 0 < level < last:
                h = _norm(h)
            skips.append(h)

        h = skips.pop()
        for level in reversed(range(len(self.up))):
            h = self.up[level](F.relu(h))
            if level > 0:
                h = _norm(h)
                if self._up_dropout[level]:
                    h = F.dropout(h, self._up_dropout[level], self.training)
                h = torch.cat([skips.pop(), h], 1)
        return h[:, :, :n].transpose(1, 2)
