"""The proposed model of Kisa, Endo and Kuriyama: a weight-shared attention block, no FFN.

Published design followed:
- the paper: Linear embedding with bias, sinusoidal positional encoding, scaled dot-product
  multi-head attention, the position-wise feed-forward layer removed (it adds vibration to a
  continuous output), Layer Normalization, Leaky ReLU, a final convolution as a low-pass
  output layer; 153,475 parameters at 165 inputs and width 128;
- the decoder layer of the non-autoregressive Transformer (NAT, Gu et al. 2018) without its
  encoder-decoder attention: self-attention, then positional attention (query = key = PE,
  value = hidden state), each post-LN, ``LN(x + sublayer(x))``;
- the Universal Transformer (Dehghani et al. 2019): the same block applied ``repeats`` times.

Our choices where the paper is silent (the parameter count does not constrain them):
- 8 heads (d_k = 16), as the layer-by-layer reconstruction of the paper (`ARCHITECTURE.md` beside the paper, outside this repository) suggests (the shipped default model uses 4 of 32,
  which the CPU's flash-attention kernel runs faster); bias-free attention projections, which the count requires;
- LeakyReLU slope 0.2, applied after the embedding and at the end of every repeat;
- the PE is added after the embedding's activation, once (no per-repeat timestep encoding);
- LN non-affine, after each residual sum; no dropout; NAT's diagonal mask is not used;
- padded frames are zeroed before the output Conv1d(k=3), whose padding is zeros, so a
  clip's last valid frame sees the same zeros as it would without padding.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from .registry import register


def sinusoid(length: int, width: int, device: torch.device | None = None) -> Tensor:
    """Vaswani et al.'s fixed positional encoding ``(length, width)``: sin even, cos odd channels."""
    position = torch.arange(length, dtype=torch.float32, device=device)[:, None]
    frequency = torch.exp(
        torch.arange(0, width, 2, dtype=torch.float32, device=device) * (-math.log(10000.0) / width)
    )
    pe = torch.zeros(length, width, device=device)
    pe[:, 0::2] = torch.sin(position * frequency)
    pe[:, 1::2] = torch.cos(position * frequency[: width // 2])
    return pe


@register("attention")
class RootAttention(nn.Module):
    """Self-attention + NAT positional attention, shared across ``repeats`` passes, then Conv1d(k=3).

    The attentions run functionally on the weights of two ``nn.MultiheadAttention`` modules
    (same parameters, same math) so that the positional attention's weights, which depend
    only on the PE and the mask, are computed once per forward rather than once per repeat.
    """

    def __init__(
        self,
        in_features: int,
        window: int = 256,
        *,
        hidden: int = 128,
        heads: int = 8,
        repeats: int = 3,
        negative_slope: float = 0.2,
        outputs: int = 3,
    ) -> None:
        super().__init__()
        self.outputs = outputs  # 3 (the paper's root position) and, ours, a contact logit per foot point
        self.in_features = in_features
        self.window = window
        self.hidden = hidden
        self.heads = heads
        self.repeats = repeats
        self.negative_slope = negative_slope
        self.embed = nn.Linear(in_features, hidden)
        self.self_attn = nn.MultiheadAttention(hidden, heads, bias=False, batch_first=True)
        self.pos_attn = nn.MultiheadAttention(hidden, heads, bias=False, batch_first=True)
        self.out = nn.Conv1d(hidden, outputs, kernel_size=3, padding=1)
        self.register_buffer("pe", sinusoid(window, hidden), persistent=False)

    def config(self) -> dict[str, int | float]:
        return {
            "in_features": self.in_features,
            "window": self.window,
            "hidden": self.hidden,
            "heads": self.heads,
            "repeats": self.repeats,
            "negative_slope": self.negative_slope,
            **({"outputs": self.outputs} if self.outputs != 3 else {}),
        }

    def _split_heads(self, x: Tensor) -> Tensor:
        """``(..., N, hidden) -> (..., heads, N, d_k)``."""
        return x.unflatten(-1, (self.heads, -1)).transpose(-3, -2)

    def _merge_heads(self, x: Tensor) -> Tensor:
        """``(B, heads, N, d_k) -> (B, N, hidden)``."""
        return x.transpose(1, 2).flatten(2)

    def forward(self, features: Tensor, mask: Tensor | None = None) -> Tensor:
        """Root positions ``(B, N, 3)`` from features ``(B, N, C)``; ``mask`` is True on real frames.

        Windows without padding run apart from the padded ones, and those only up to their
        last real frame (their outputs beyond it are 0): one short clip in a batch would
        otherwise send all of it through the slower masked attention kernel, and on
        Bandai-Namco 12% of the training windows are padded, so nearly every batch has one.
        The results on real frames are the same either way.
        """
        full = None if mask is None else mask.all(1)
        if full is None or bool(full.all()):
            return self._forward(features, None)
        padded = ~full
        length = int(mask[padded].any(0).nonzero().max()) + 1
        padded_roots = self._forward(features[padded, :length], mask[padded, :length])
        roots = padded_roots.new_zeros(*features.shape[:2], self.outputs)
        roots[padded, :length] = padded_roots
        if bool(full.any()):
            roots[full] = self._forward(features[full], None)
        return roots

    def _forward(self, features: Tensor, mask: Tensor | None) -> Tensor:
        n = features.shape[1]
        pe = self.pe[:n] if n <= self.pe.shape[0] else sinusoid(n, self.hidden, features.device).to(self.pe.dtype)

        # Positional attention: query = key = PE, so its weights are the same in every repeat
        # and in every window: one (heads, N, N) matrix, applied to the whole batch at once.
        w_q, w_k, w_v = self.pos_attn.in_proj_weight.chunk(3)
        pos_q = self._split_heads(F.linear(pe, w_q))
        pos_k = self._split_heads(F.linear(pe, w_k))
        pos_weights = (pos_q @ pos_k.transpose(-1, -2) * (self.hidden // self.heads) ** -0.5).softmax(-1)  # (heads, N, N)
        keep = mask[:, None, None, :] if mask is not None else None  # (B, 1, 1, N): keys that count
        keys = mask.to(features.dtype) if mask is not None else None  # (B, N)
        if keys is not None:
            # softmax over the valid keys only = the full softmax renormalised over them
            total = torch.einsum("hqk,bk->bhq", pos_weights, keys).clamp_min(1e-30)[..., None]

        h = F.leaky_relu(self.embed(features), self.negative_slope) + pe
        for _ in range(self.repeats):
            q, k, v = F.linear(h, self.self_attn.in_proj_weight).chunk(3, -1)
            attended = F.scaled_dot_product_attention(
                self._split_heads(q), self._split_heads(k), self._split_heads(v), attn_mask=keep
            )
            h = F.layer_norm(h + self.self_attn.out_proj(self._merge_heads(attended)), (self.hidden,))
            values = self._split_heads(F.linear(h if keys is None else h * keys[..., None], w_v))  # (B, heads, N, d_k)
            attended = torch.einsum("hqk,bhkd->bhqd", pos_weights, values)
            if keys is not None:
                attended = attended / total
            h = F.layer_norm(h + self.pos_attn.out_proj(self._merge_heads(attended)), (self.hidden,))
            h = F.leaky_relu(h, self.negative_slope)

        if mask is not None:
            h = h.masked_fill(~mask[..., None], 0.0)
        return self._output(h)

    def _output(self, h: Tensor) -> Tensor:
        """``self.out`` (Conv1d, zero padding) on channels-last ``h`` as one matmul over its taps.

        The same sums as ``self.out(h.transpose(1, 2)).transpose(1, 2)``, without the
        transposes and the CPU convolution's backward, which took 4% of a training step.
        In float32 at least, whatever the network's dtype: the taps' sum is the root position.
        """
        n, taps = h.shape[1], self.out.kernel_size[0]
        dtype = torch.promote_types(h.dtype, torch.float32)
        width = self.outputs
        per_tap = F.linear(h.to(dtype), self.out.weight.to(dtype).permute(2, 0, 1).flatten(0, 1))  # (B, N, taps * outputs)
        per_tap = F.pad(per_tap, (0, 0, taps // 2, taps // 2))
        return sum(per_tap[:, tap : tap + n, width * tap : width * (tap + 1)] for tap in range(taps)) + self.out.bias.to(dtype)

    def widened(self, outputs: int) -> "RootAttention":
        """The same network with ``outputs`` output channels: the first ones keep their
        weights, the new ones start at zero (a contact logit of 0, probability one half)."""
        other = type(self)(**{**self.config(), "outputs": outputs}).to(self.out.weight.device, self.out.weight.dtype)
        other.load_state_dict({k: v for k, v in self.state_dict().items() if not k.startswith("out.")}, strict=False)
        with torch.no_grad():
            other.out.weight.zero_()
            other.out.bias.zero_()
            other.out.weight[: self.outputs] = self.out.weight
            other.out.bias[: self.outputs] = self.out.bias
        return other


def literal_forward(model: RootAttention, features: Tensor, mask: Tensor | None = None) -> Tensor:
    """The paper's block (section 1 of that reconstruction) written literally with the ``nn.MultiheadAttention`` modules.

    The plain PyTorch reference that ``RootAttention.forward`` is tested and benchmarked against.
    """
    pad = None if mask is None else ~mask
    pe = model.pe[: features.shape[1]].expand(features.shape[0], -1, -1)
    h = F.leaky_relu(model.embed(features), model.negative_slope) + pe
    for _ in range(model.repeats):
        attended, _ = model.self_attn(h, h, h, key_padding_mask=pad, need_weights=False)
        h = F.layer_norm(h + attended, (model.hidden,))
        attended, _ = model.pos_attn(pe, pe, h, key_padding_mask=pad, need_weights=False)
        h = F.layer_norm(h + attended, (model.hidden,))
        h = F.leaky_relu(h, model.negative_slope)
    if pad is not None:
        h = h.masked_fill(pad[..., None], 0.0)
    return model.out(h.transpose(1, 2)).transpose(1, 2)
