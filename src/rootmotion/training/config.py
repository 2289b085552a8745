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


def _setting(default: Any = None, help: str = "", *, factory: Any = None, fixed: bool = False, flag: str | None = "value",
             kind: type | None = None, low: float | None = None, high: float | None = None, above: bool = False, unit: str = "",
             choices: tuple[str, ...] | None = None) -> Any:
    """A :class:`TrainConfig` field with all that is said of it anywhere: its ``help``;
    ``fixed``: whether a resumed run must keep it (it shapes the model, the data or the order
    of steps); its command-line flag (``flag``: ``"value"`` one ``kind`` value, from ``low``
    to ``high`` where given, ``above``: ``low`` excluded; ``"values"`` several; ``"switch"``
    a flag that sets it true; None: no flag of its own), from which ``rootmotion train`` is
    built (:func:`rootmotion.cli.build_parser`)."""
    metadata = {"help": help, "fixed": fixed, "flag": flag, "kind": kind, "low": low, "high": high, "above": above, "unit": unit,
                "choices": choices}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


_SPLITS = ("train", "val", "test")


@dataclasses.dataclass
class TrainConfig:
    model: str = _setting("attention", "attention, gru or cnn", fixed=True, kind=str)
    model_options: dict[str, Any] = _setting(factory=dict, help="model constructor options (the --model-option flags)", fixed=True, flag=None)
    data: list[str] = _setting(factory=lambda: ["bandai-namco"], help="the data sets (--data)", fixed=True, flag=None)
    train_split: str | None = _setting("train", "split to train on: train (default), val or test", fixed=True, kind=str, choices=_SPLITS)
    val_split: str | None = _setting("val", "split to validate on: val (default), train or test", kind=str, choices=_SPLITS)
    fps: float = _setting(60.0, "frame rate clips are resampled to (paper: 60)", fixed=True, kind=float, low=1, high=1000,
                          unit="frames per second")  # the paper: 120 fps capture downsampled to 60
    window: int = _setting(256, "frames per window (paper: 256)", fixed=True, kind=int, low=2, high=100_000)
    stride: int = _setting(16, "frames between windows (paper: 16)", fixed=True, kind=int, low=1, high=100_000)
    batch_size: int = _setting(64, "windows per step (paper: 64)", fixed=True, kind=int, low=1, high=65536)
    epochs: float = _setting(300, "epochs to train (paper: 300); fractions stop mid-epoch", kind=float, low=0, high=1e6, above=True)
    minutes: float | None = _setting(None, "training-time budget in minutes (steps and data loading; whichever of it and the epochs "
                                     "comes first)", kind=float, low=0, high=1e7, above=True)
    lr: float = _setting(1e-3, "Adam learning rate (paper: 1e-3)", kind=float, low=0, high=10, above=True)
    betas: tuple[float, float] = _setting((0.9, 0.999), "Adam's betas (a config file's)", flag=None)
    lr_schedule: str = _setting("constant", "constant (paper) or cosine: decay to 0 over the epochs or minutes budget", fixed=True, kind=str)
    grad_clip: float | None = _setting(None, "gradient norm clip (default 5.0 for gru, none otherwise)", kind=float, low=0, high=1e6,
                                       above=True)
    representation: str = _setting("paper", "paper (default) or heading: what the network sees and predicts", fixed=True, kind=str)
    augment_yaw: bool = _setting(False, "turn each window by a random angle about the vertical (not in the paper)", fixed=True,
                                 flag="switch")
    augment_mirror: bool = _setting(False, "mirror half the windows left for right (not in the paper)", fixed=True, flag="switch")
    augment_tempo: float = _setting(0.0, "play each window up to exp(±A) times as fast (not in the paper; e.g. 0.25)", fixed=True,
                                    kind=float, low=0, high=2)
    augment_proportions: float = _setting(0.0, "scale legs, hip width, spine and arms by up to exp(±A) each (not in the paper; e.g. 0.2)",
                                          fixed=True, kind=float, low=0, high=2)
    foot_sliding_weight: float = _setting(0.0, "add this times the feet's mean squared step (cm²) in ground-truth contact to the loss "
                                          "(not in the paper; e.g. 10)", fixed=True, kind=float, low=0, high=1e6)
    contact_weight: float = _setting(0.0, "predict each foot point's contact too, with this weight on its BCE loss (not in the paper; "
                                     "e.g. 10)", fixed=True, kind=float, low=0, high=1e6)
    data_shares: list[float] | None = _setting(None, "each --data set's share of an epoch's windows, in their order (e.g. 2 1 1: half the "
                                               "first; smaller sets are drawn again): the studios balanced (not in the paper)",
                                               flag="values", kind=float, low=0, high=1e6, above=True)
    init_from: str | None = _setting(None, "fine-tune: start from this checkpoint, run folder or 'default' (its network, "
                                     "normalisation, window, fps)", fixed=True, kind=str)
    seed: int = _setting(0, "random seed", fixed=True, kind=int, low=0, high=2**32 - 1)
    device: str = _setting("auto", "auto, cpu, cuda, cuda:1, ...", kind=str)
    threads: int | None = _setting(None, "CPU threads for torch", kind=int, low=1, high=1024)
    workers: int = _setting(0, "data loader worker processes", kind=int, low=0, high=256)
    checkpoint_minutes: float = _setting(5.0, "also checkpoint mid-epoch this often (a config file's)", flag=None)
    out: str | None = _setting(None, "run folder (default runs/MODEL)", kind=str)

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


# the settings a resumed run must keep
FIXED_ON_RESUME = tuple(field.name for field in dataclasses.fields(TrainConfig) if field.metadata["fixed"])
