"""Training throughput of the three models at the paper configuration, beside the hardware limit.

For each model: windows/s of full training steps (forward, backward, Adam) at batch 64,
N = 256 frames, 165 inputs (the paper's 24 joints), on random data; its FLOPs per step
counted by ``torch.utils.flop_counter``; and the machine's fp32 matmul rate measured in the
same run, so the fraction of the limit a model reaches is visible. Models and the matmul
probe are interleaved over rounds (the machines are noisy); the best round is reported.
``attention-plain`` is the same network run by ``literal_forward`` (``nn.MultiheadAttention``
as ARCHITECTURE.md writes it), the plain PyTorch reference. ``--padded-windows K`` makes K
windows of each batch short clips, as real batches have (on Bandai-Namco's training split
12% of the windows, 8 of 64, are clips of 39-255 frames padded to 256). The attention
kernel's own rate is measured too (fused SDPA, forward and backward, at the model's heads),
and with it each model's *ceiling*: the fraction it would reach if its attention ran at that
rate and every other FLOP at the matmul rate, with nothing else taking time.

    python benchmarks/train_throughput.py [--models attention attention-plain gru cnn]
        [--padded-windows 8] [--heads 8] [--rounds 3] [--steps 5]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import torch
from torch.utils import flop_counter

from rootmotion.models import build, count_parameters
from rootmotion.models.attention import literal_forward

# torch's FLOP registry knows the CUDA attention kernels but not the CPU flash kernel, which it
# counts as 0 FLOPs; count it with torch's own formulas for the CUDA kernels.
CPU_ATTENTION_FLOPS = {
    torch.ops.aten._scaled_dot_product_flash_attention_for_cpu:
        lambda query, key, value, *_, out_shape=None, **__: flop_counter.sdpa_flop_count(query, key, value),
    torch.ops.aten._scaled_dot_product_flash_attention_for_cpu_backward:
        lambda grad, query, key, value, *_, out_shape=None, **__: flop_counter.sdpa_backward_flop_count(grad, query, key, value),
}


class PlainAttention(torch.nn.Module):
    """The attention model run by ``literal_forward``: the plain PyTorch reference."""

    def __init__(self, model: torch.nn.Module) -> None:
        super().__init__()
        self.model = model

    def forward(self, features, mask):
        return literal_forward(self.model, features, mask)


def make_model(name: str, inputs: int, window: int, heads: int) -> torch.nn.Module:
    if name == "attention-plain":
        return PlainAttention(build("attention", inputs, window, heads=heads))
    return build(name, inputs, window, **({"heads": heads} if name == "attention" else {}))


def matmul_rate(size: int = 2048, repeats: int = 10) -> float:
    """fp32 matmul FLOP/s on this machine, best of ``repeats``."""
    a, b = torch.randn(size, size), torch.randn(size, size)
    a @ b
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        a @ b
        best = min(best, time.perf_counter() - started)
    return 2 * size**3 / best


def attention_rate(batch: int, heads: int, window: int, width: int, repeats: int = 5) -> float:
    """FLOP/s of the fused attention kernel, forward and backward, best of ``repeats``."""
    query, key, value = (torch.randn(batch, heads, window, width // heads, requires_grad=True) for _ in range(3))
    grad = torch.randn(batch, heads, window, width // heads)
    flops = flop_counter.sdpa_flop_count(query.shape, key.shape, value.shape)
    flops += flop_counter.sdpa_backward_flop_count(grad.shape, query.shape, key.shape, value.shape)
    best = float("inf")
    for _ in range(repeats + 1):  # the first warms up
        started = time.perf_counter()
        torch.nn.functional.scaled_dot_product_attention(query, key, value).backward(grad)
        best = min(best, time.perf_counter() - started)
    return flops / best


def training_step(model, optimizer, features, target, mask) -> None:
    optimizer.zero_grad(set_to_none=True)
    loss = (model(features, mask) - target)[mask].square().mean()
    loss.backward()
    optimizer.step()


def step_flops(model, features, target, mask) -> tuple[int, int]:
    """FLOPs of one forward and backward: all of them, and the attention kernel's."""
    with flop_counter.FlopCounterMode(display=False, custom_mapping=CPU_ATTENTION_FLOPS) as counter:
        loss = (model(features, mask) - target)[mask].square().mean()
        loss.backward()
    model.zero_grad(set_to_none=True)
    counts = counter.get_flop_counts()["Global"]
    return counter.get_total_flops(), sum(counts.get(op, 0) for op in CPU_ATTENTION_FLOPS)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="+", default=["attention", "attention-plain", "gru", "cnn"])
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--window", type=int, default=256)
    parser.add_argument("--inputs", type=int, default=165)
    parser.add_argument("--heads", type=int, default=8, help="the attention models' heads (the paper configuration: 8)")
    parser.add_argument("--padded-windows", type=int, default=0, help="windows per batch that are short clips, padded")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=5, help="timed steps per model per round")
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--json", help="also write the numbers here")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    features = torch.randn(args.batch, args.window, args.inputs)
    target = torch.randn(args.batch, args.window, 3)
    mask = torch.ones(args.batch, args.window, dtype=torch.bool)
    lengths = torch.linspace(39, args.window - 1, args.padded_windows).long()
    for row, length in zip(torch.randperm(args.batch)[: args.padded_windows], lengths):
        mask[row, length:] = False
    setups = {}
    for name in args.models:
        model = make_model(name, args.inputs, args.window, args.heads)
        optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
        training_step(model, optimizer, features, target, mask)  # warm-up
        setups[name] = (model, optimizer, step_flops(model, features, target, mask))
    best = {name: float("inf") for name in args.models}
    rates, attention_rates = [], []
    for _ in range(args.rounds):
        rates.append(matmul_rate())
        attention_rates.append(attention_rate(args.batch, args.heads, args.window, 128))
        for name, (model, optimizer, _) in setups.items():
            started = time.perf_counter()
            for _ in range(args.steps):
                training_step(model, optimizer, features, target, mask)
            best[name] = min(best[name], (time.perf_counter() - started) / args.steps)
    limit, attention_limit = max(rates), max(attention_rates)
    print(f"machine: {platform.processor() or platform.machine()}, {torch.get_num_threads()} torch threads, torch {torch.__version__}")
    print(f"fp32 matmul (2048x2048): {limit / 1e9:.1f} GFLOP/s; attention kernel ({args.batch}x{args.heads}x{args.window}x{128 // args.heads}, fwd+bwd): "
          f"{attention_limit / 1e9:.1f} GFLOP/s (best of {args.rounds} rounds)\n")
    print("| model | parameters | GFLOP per step (fwd+bwd) | of it attention | s per step | windows/s | GFLOP/s | fraction of matmul rate | ceiling |")
    print("|---|---|---|---|---|---|---|---|---|")
    rows = []
    for name, (model, _, (flops, attention_flops)) in setups.items():
        seconds = best[name]
        ceiling = flops / ((flops - attention_flops) / limit + attention_flops / attention_limit) / limit
        row = {"model": name, "parameters": count_parameters(model), "gflop_per_step": flops / 1e9,
               "attention_gflop_per_step": attention_flops / 1e9, "seconds_per_step": seconds, "windows_per_s": args.batch / seconds,
               "gflop_per_s": flops / seconds / 1e9, "fraction": flops / seconds / limit, "ceiling": ceiling}
        rows.append(row)
        print(f"| {name} | {row['parameters']:,} | {row['gflop_per_step']:.1f} | {row['attention_gflop_per_step']:.1f} | {seconds:.3f} | "
              f"{row['windows_per_s']:.1f} | {row['gflop_per_s']:.1f} | {row['fraction']:.0%} | {ceiling:.0%} |")
    padded = f", {args.padded_windows} of them padded (lengths {lengths.min()}-{lengths.max()})" if args.padded_windows else ""
    print(f"\nbatch {args.batch}{padded}, N = {args.window}, {args.inputs} inputs; best of {args.rounds} rounds of {args.steps} steps; "
          "Adam's update is timed but not counted in the FLOPs")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"matmul_flops": limit, "attention_flops": attention_limit, "padded_windows": args.padded_windows, "rows": rows}, handle, indent=2)


if __name__ == "__main__":
    main()
