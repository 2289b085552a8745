"""Training settings: the paper's defaults, overridable from a config file and from flags.

The effective configuration is saved with every run (``config.json``), so a run can be
reproduced and resumed from its folder alone.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tomllib
from typing import Any


LR_SCHEDULES = ("constant", "cosine")


def learning_rate(config: "TrainConfig", used: float) -> float:
    """The rate after a fraction ``used`` (0..1) of the run's budget. Cosine decays to zero
    at the end of whichever budget (epochs or minutes) runs out first, so a time-budgeted
    run on a slow machine still ends at a low rate rather than mid-plateau."""
    if config.lr_schedule == "cosine":
        return config.lr * 0.5 * (1.0 + math.cos(math.pi * min(max(used, 0.0), 1.0)))
    return config.lr


@dataclasses.dataclass
class TrainConfig:
    model: str = "attention"
    model_options: dict[str, Any] = dataclasses.field(default_factory=dict)
    data: list[str] = dataclasses.field(default_factory=lambda: ["bandai-namco"])
    train_split: str | None = "train"
    val_split: str | None = "val"
    fps: float = 60.0  # the paper: 120 fps capture downsampled to 60
    window: int = 256
    stride: int = 16
    batch_size: int = 64
    epochs: float = 300  # the paper's budget; a fraction stops mid-epoch
    minutes: float | None = None  # training-time budget (steps and data loading); whichever comes first
    lr: float = 1e-3
    betas: tuple[float, float] = (0.9, 0.999)
    lr_schedule: str = "constant"  # the paper's; or "cosine" (ours): lr * (1 + cos(pi * budget used)) / 2
    grad_clip: float | None = None  # the paper clips the GRU at 5.0 (the default for "gru")
    representation: str = "paper"  # or "heading" (ours): see rootmotion.features.representations
    augment_yaw: bool = False  # turn each window by a random angle about the vertical (not the paper's)
    augment_mirror: bool = False  # mirror half the windows left for right (not the paper's)
    augment_tempo: float = 0.0  # play each window exp(U(-a, a)) times as fast (not the paper's)
    augment_proportions: float = 0.0  # scale legs, hip width, spine and arms by exp(U(-a, a)) each (not the paper's)
    foot_sliding_weight: float = 0.0  # adds this times the feet's mean squared step (cm^2) in ground-truth contact (not the paper's)
    contact_weight: float = 0.0  # ours: weight of a BCE loss on per-foot-point contact outputs (0: no contact outputs)
    data_shares: list[float] | None = None  # ours: each of `data`'s share of an epoch's windows (None: every window once)
    init_from: str | None = None  # a checkpoint, run folder or "default" to fine-tune: its network, normalisation, window and fps
    seed: int = 0
    device: str = "auto"
    threads: int | None = None
    workers: int = 0
    checkpoint_minutes: float = 5.0  # also checkpoint mid-epoch this often
    out: str | None = None

    def __post_init__(self) -> None:
        self.betas = tuple(self.betas)  # type: ignore[assignment]
        if isinstance(self.data, str):
            self.data = [self.data]
        if self.lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"unknown lr_schedule {self.lr_schedule!r}; known: {', '.join(LR_SCHEDULES)}")
        if self.data_shares is not None:
            if len(self.data_shares) != len(self.data) or min(self.data_shares) < 0 or sum(self.data_shares) <= 0:
                raise ValueError(f"data_shares needs one share (0 or more) for each of the {len(self.data)} data sets, got {self.data_shares}")
            self.data_shares = [float(share) for share in self.data_shares]
        if self.grad_clip is None and self.model == "gru":
            self.grad_clip = 5.0

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> "TrainConfig":
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown training settings: {', '.join(unknown)}; known: {', '.join(sorted(known))}")
        return cls(**values)

    @classmethod
    def from_file(cls, path: str | os.PathLike, **overrides: Any) -> "TrainConfig":
        """Settings from a .json or .toml file, then ``overrides`` (None values ignored)."""
        path = os.fspath(path)
        with open(path, "rb") as file:
            values = tomllib.load(file) if path.endswith(".toml") else json.load(file)
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls.from_dict(values)
