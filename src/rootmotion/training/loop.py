"""The training loop: the paper's recipe (Adam, MSE on the root position in cm^2), made
resumable, budgeted and distributable.

- Budget: ``epochs`` (may be fractional) and/or ``minutes`` of training time, whichever
  ends first; time spent in earlier, resumed parts of the run counts.
- Resumable: checkpoints (model, optimiser, step, config, RNG states, the epoch's running
  loss) at every epoch end, every ``checkpoint_minutes`` and at the stop. The data order of
  an epoch depends only on the seed and the epoch, so a resumed run skips straight to the
  step it had reached and its logs continue without a gap or a repeat.
- Distributed: under ``torchrun`` (WORLD_SIZE > 1) it runs PyTorch DDP, gloo on CPU and
  NCCL on CUDA; every rank takes its share of each epoch's windows.
- Stops cleanly on a non-finite gradient (saving the last good state), as the paper
  stopped its GRU when gradients exploded.

Files in the run folder: config.json, checkpoint.pt (the latest state), best.pt (the
estimator at the epoch of lowest validation loss), steps.csv (every step), metrics.csv
(every epoch), tensorboard/, learning_curve.png and summary.json at the end.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import pathlib
import random
import sys
import time
from typing import Any

import numpy as np
import torch
import torch.distributed as dist

from ..datasets import WindowDataset, has_splits, preprocess, resolve
from ..datasets.clips import first_rig
from ..errors import InputError
from ..features import FeatureLayout, bone_lengths, scale_bones, turn_about_vertical, warp_time
from ..features.paper import mirror_joints, mirror_left_right
from ..features.rigs import rig_of
from ..features.contacts import contact_labels, foot_contacts
from ..features.skeletons import body_segments
from ..features.representations import make_representation
from ..formats import atomic_write, atomic_write_text
from ..models import count_parameters
from ..models.baselines import floors_in_legs
from ..models.estimator import RootEstimator, check_skeleton, load_estimator
from ..pretrained import SHIPPED, model_path
from .config import FIXED_ON_RESUME, TrainConfig, learning_rate

_FIXED_ON_RESUME = FIXED_ON_RESUME  # its name before the settings said it themselves
STEP_FIELDS = ["step", "epoch", "loss", "lr", "windows_per_s", "elapsed_s"]
EPOCH_FIELDS = ["epoch", "step", "train_loss", "val_loss", "elapsed_s"]


def masked_mse(prediction: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean squared error (cm^2) over the valid frames and the 3 coordinates."""
    weight = mask[..., None].to(prediction.dtype)
    return ((prediction - target) ** 2 * weight).sum() / (weight.sum() * 3).clamp_min(1.0)


def masked_contact_loss(logits: torch.Tensor, labels: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Binary cross-entropy of contact logits (B, N, F) against labels (B, N, F) on valid frames."""
    weight = mask[..., None].to(logits.dtype).expand_as(logits)
    loss = torch.nn.functional.binary_cross_entropy_with_logits(logits, labels.to(logits.dtype), weight=weight, reduction="sum")
    return loss / weight.sum().clamp_min(1.0)


def masked_sliding(prediction: torch.Tensor, target: torch.Tensor, relative_feet: torch.Tensor, mask: torch.Tensor,
                   fps: float, leg: torch.Tensor) -> torch.Tensor:
    """Mean squared horizontal step (cm^2 per frame) of the feet placed on the predicted root,
    over the frames where the ground truth's feet are in contact (the one rule,
    :func:`rootmotion.features.contacts.foot_contacts`). ``relative_feet``: (B, N, F, 3);
    ``leg``: (B,) leg lengths in cm."""
    planted = foot_contacts(target[:, :, None] + relative_feet, fps, leg, mask).to(prediction.dtype)
    steps = torch.diff((prediction[:, :, None] + relative_feet)[..., [0, 2]], dim=1)
    return ((steps**2).sum(-1) * planted).sum() / planted.sum().clamp_min(1.0)


class _Ranks:
    """This process's place in a torchrun job (a job of one when not under torchrun)."""

    def __init__(self, device: torch.device):
        self.world = int(os.environ.get("WORLD_SIZE", "1"))
        self.rank = int(os.environ.get("RANK", "0"))
        self.device = device
        if self.world > 1 and not dist.is_initialized():
            if device.type == "cuda":
                torch.cuda.set_device(device)
            dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
        self.main = self.rank == 0

    def barrier(self) -> None:
        if self.world > 1:
            dist.barrier()

    def any(self, flag: bool) -> bool:
        """True on every rank if ``flag`` is True on any."""
        if self.world == 1:
            return flag
        value = torch.tensor([float(flag)], device=self.device)  # NCCL reduces on the GPU only
        dist.all_reduce(value, op=dist.ReduceOp.MAX)
        return bool(value.item())


def pick_device(name: str) -> torch.device:
    """``auto`` is CUDA when there is one; a plain ``cuda`` means this process's GPU under torchrun."""
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    device = torch.device(name)
    if device.type == "cuda" and device.index is None:
        device = torch.device("cuda", int(os.environ.get("LOCAL_RANK", "0")))
    return device


def epoch_batches(windows: int, epoch: int, seed: int, batch_size: int, ranks: _Ranks,
                  shares: "SetShares | None" = None) -> list[list[int]]:
    """This rank's batches of window indices for one epoch: a fixed shuffle per (seed, epoch);
    with ``shares``, the epoch's windows drawn from each data set by its share."""
    generator = torch.Generator().manual_seed(seed * 100_003 + epoch)
    order = torch.randperm(windows, generator=generator).tolist() if shares is None else shares.draw(windows, generator)
    per_rank = math.ceil(windows / ranks.world)
    order += order[: per_rank * ranks.world - windows]  # every rank gets as many as the others
    mine = order[ranks.rank :: ranks.world]
    return [mine[i : i + batch_size] for i in range(0, len(mine), batch_size)]


class SetShares:
    """Each data set's share of an epoch: its windows ``members[d]`` (indices into the
    training windows) drawn ``shares[d]`` of the time, a set smaller than its share drawn
    again (a fresh shuffle each time round), one larger cut short: so that a small studio
    (HDM05: 350 of the default's 14,972 windows) is not drowned by a large one."""

    def __init__(self, members: list[np.ndarray], shares: list[float]):
        if any(share > 0 and len(windows) == 0 for windows, share in zip(members, shares)):
            raise InputError("a data set given a share has no training windows")
        self.members, self.shares = members, np.asarray(shares, dtype=np.float64) / sum(shares)

    @classmethod
    def of(cls, dataset: WindowDataset, sets: list[list[pathlib.Path]], shares: list[float]) -> "SetShares":
        """The shares of a dataset's windows by which of the file lists ``sets`` (one per
        data set) each window's clip is in (the first that has it)."""
        set_of = {}
        for number, files in reversed(list(enumerate(sets))):
            set_of.update((str(file), number) for file in files)
        set_of_clip = np.array([set_of.get(str(file), -1) for file in dataset.clips.files])
        set_of_window = set_of_clip[dataset.index[:, 0]]
        return cls([np.flatnonzero(set_of_window == number) for number in range(len(sets))], shares)

    def draw(self, windows: int, generator: torch.Generator) -> list[int]:
        counts = np.floor(self.shares * windows).astype(int)
        counts[np.argmax(self.shares)] += windows - counts.sum()  # the rounding's remainder to the largest share
        drawn = []
        for members, count in zip(self.members, counts):
            rounds = -(-count // len(members)) if count else 0
            picks = torch.cat([torch.randperm(len(members), generator=generator) for _ in range(rounds)])[:count] if rounds else []
            drawn.append(members[np.asarray(picks, dtype=np.int64)])
        order = np.concatenate(drawn)
        return order[torch.randperm(len(order), generator=generator).numpy()].tolist()


def augment(features: torch.Tensor, targets: torch.Tensor, mask: torch.Tensor, config: TrainConfig, parents: list[int],
            segments: np.ndarray | None, generator: torch.Generator | None = None,
            mirror: list[int] | None = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Windows as if performed at another tempo, by the mirror image, captured facing another
    way, and/or by a body of other proportions, as the config asks (none of them is the
    paper's). ``mirror``: each joint's mirror (:func:`~rootmotion.features.paper.mirror_joints`)."""
    if config.augment_tempo:
        rates = torch.exp((torch.rand(len(features), generator=generator) * 2 - 1) * config.augment_tempo)
        features, targets, mask = warp_time(features, targets, mask, rates.to(features.dtype), len(parents))
    if config.augment_mirror:
        flip = torch.rand(len(features), generator=generator) < 0.5
        features, targets = mirror_left_right(features, targets, mirror, flip)
    if config.augment_yaw:
        angles = (torch.rand(len(features), generator=generator) * 2 - 1) * math.pi
        features, targets = turn_about_vertical(features, targets, angles, len(parents))
    if config.augment_proportions:
        draws = torch.rand(len(features), int(segments.max()) + 1, generator=generator)
        factors = torch.exp((draws * 2 - 1) * config.augment_proportions)
        features, targets = scale_bones(features, targets, factors[:, segments], factors[:, 0], parents)
    return features, targets, mask


def normalisation(dataset: WindowDataset, representation, config: TrainConfig, segments: np.ndarray | None, samples: int = 4096) -> dict[str, torch.Tensor]:
    """Statistics of the network's inputs and outputs over a sample of windows, augmented
    as training augments them."""
    rng = np.random.default_rng(config.seed)
    picks = rng.choice(len(dataset), size=min(samples, len(dataset)), replace=False)
    features, targets, masks = (torch.from_numpy(np.stack(parts)) for parts in zip(*map(dataset.window, picks)))
    parents = dataset.clips.parents.tolist()
    features, targets, masks = augment(features, targets, masks, config, parents, segments, torch.Generator().manual_seed(config.seed),
                                       mirror_joints(dataset.clips.joint_names))
    inputs, context = representation.encode(features, masks)
    outputs = representation.encode_targets(features, targets, context)
    valid_features, valid_targets = inputs[masks].double().numpy(), outputs[masks].double().numpy()
    return {
        "feature_mean": torch.from_numpy(valid_features.mean(axis=0)),
        "feature_std": torch.from_numpy(valid_features.std(axis=0)),
        "target_mean": torch.from_numpy(valid_targets.mean(axis=0)),
        "target_std": torch.from_numpy(valid_targets.std(axis=0)),
    }


@torch.no_grad()
def evaluate_loss(estimator: torch.nn.Module, dataset: WindowDataset, batch_size: int, device: torch.device) -> float:
    """Masked MSE (cm^2) over every window of ``dataset``, frames weighted equally."""
    estimator.eval()
    total, frames = 0.0, 0.0
    for features, target, mask in torch.utils.data.DataLoader(dataset, batch_size=batch_size):
        features, target, mask = features.to(device), target.to(device), mask.to(device)
        valid = float(mask.sum())
        total += float(masked_mse(estimator(features, mask), target, mask)) * valid
        frames += valid
    estimator.train()
    return total / max(frames, 1.0)


def _rng_states() -> dict[str, Any]:
    """RNG states in types that ``torch.load(weights_only=True)`` accepts."""
    kind, keys, position, has_gauss, gauss = np.random.get_state()
    numpy_state = [kind, torch.from_numpy(keys.astype(np.int64)), position, has_gauss, gauss]
    states = {"python": random.getstate(), "numpy": numpy_state, "torch": torch.get_rng_state()}
    if torch.cuda.is_available():
        states["cuda"] = torch.cuda.get_rng_state_all()
    return states


def _restore_rng(states: dict[str, Any]) -> None:
    random.setstate(states["python"])
    kind, keys, position, has_gauss, gauss = states["numpy"]
    np.random.set_state((kind, keys.numpy().astype(np.uint32), position, has_gauss, gauss))
    torch.set_rng_state(states["torch"])
    if "cuda" in states and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(states["cuda"])


def _save(path: pathlib.Path, payload: dict[str, Any]) -> None:
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    atomic_write(path, buffer.getvalue())


def _step_of(row: dict[str, str]) -> float:
    """A row's step; a row cut short by a kill counts as past every checkpoint."""
    try:
        return int(row["step"]) if all(row.get(k) for k in row) else math.inf
    except (TypeError, ValueError):
        return math.inf


class _Log:
    """CSV logs that a resumed run continues: rows past the checkpoint's step are dropped."""

    def __init__(self, path: pathlib.Path, fields: list[str], keep_until_step: int | None):
        self.path, self.fields = path, fields
        rows = []
        if keep_until_step is not None and path.exists():
            with open(path, newline="") as handle:
                rows = [r for r in csv.DictReader(handle) if _step_of(r) <= keep_until_step]
        with open(path, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fields)
            writer.writeheader()
            writer.writerows(rows)
        self.handle = open(path, "a", newline="")
        self.writer = csv.DictWriter(self.handle, fields)

    def write(self, row: dict[str, Any]) -> None:
        self.writer.writerow(row)
        self.handle.flush()

    def close(self) -> None:
        self.handle.close()


@dataclasses.dataclass
class RunState:
    """Where a run is, besides its weights and its optimiser: what a checkpoint keeps of it."""

    step: int = 0
    elapsed: float = 0.0  # seconds of training (loading and steps), over every part of the run
    epoch_loss: list = dataclasses.field(default_factory=lambda: [0.0, 0])  # the epoch's summed loss and its windows
    windows_seen: int = 0
    best_val_loss: float = math.inf
    status: str = "running"

    @classmethod
    def of(cls, saved: dict[str, Any], out: pathlib.Path, windows_per_step: int) -> "RunState":
        """The state a checkpoint ``saved`` holds; the best validation loss is ``best.pt``'s
        where that is lower (saved after the last checkpoint, if the run was killed between)."""
        best = saved.get("best_val_loss", math.inf)
        if (out / "best.pt").exists():
            best = min(best, torch.load(out / "best.pt", map_location="cpu", weights_only=True)["val_loss"])
        return cls(saved["step"], saved["elapsed_s"], saved["epoch_loss"], saved.get("windows_seen", saved["step"] * windows_per_step), best)

    def add_step(self, loss: float, windows: int, all_windows: int, seconds: float) -> None:
        """One step of ``windows`` on this rank (``all_windows`` on every rank) done in ``seconds``."""
        self.step += 1
        self.elapsed += seconds
        self.windows_seen += all_windows
        self.epoch_loss[0] += loss * windows
        self.epoch_loss[1] += windows


def checkpoint_to_resume(config: TrainConfig, out: pathlib.Path, resume: bool) -> dict[str, Any] | None:
    """The run folder's checkpoint when resuming, checked against ``config`` (None for a new
    run, which refuses a folder that already holds one)."""
    path = out / "checkpoint.pt"
    if not resume:
        if path.exists():
            raise InputError("this run folder already holds a run: pass --resume, or another --out", out)
        return None
    if not path.exists():
        raise InputError("no checkpoint to resume from", path)
    saved = torch.load(path, map_location="cpu", weights_only=True)
    defaults = TrainConfig().to_dict()  # settings added since the run began had their defaults
    changed = [k for k in _FIXED_ON_RESUME if saved["config"].get(k, defaults[k]) != config.to_dict()[k]]
    if changed:
        raise InputError(f"cannot resume with other settings for: {', '.join(changed)} (only the budget may change)", out)
    return saved


def model_to_fine_tune(config: TrainConfig) -> tuple[RootEstimator | None, TrainConfig]:
    """The estimator ``config.init_from`` names (None without one) and the config with its
    network's settings, which become the run's (and its config.json's)."""
    if not config.init_from:
        return None, config
    initial = load_estimator(model_path(config.init_from) if config.init_from in SHIPPED else config.init_from)
    options = {k: v for k, v in initial.model.config().items() if k not in ("in_features", "window")}
    return initial, dataclasses.replace(config, model=initial.model_name, model_options=options, window=initial.window,
                                        fps=initial.fps, representation=initial.representation.name)


def training_data(config: TrainConfig, initial: RootEstimator | None, ranks: _Ranks,
                  progress: bool) -> tuple[WindowDataset, WindowDataset | None]:
    """The train and validation windows (None: no validation set). Clips on other rigs are
    put onto the model's skeleton when it reads positions only: the fine-tuned model's own,
    or for a new one the first clip's."""
    rig = rig_of(initial) if initial is not None else None
    if initial is None and config.representation != "paper":
        rig = first_rig(resolve(config.data, config.train_split), config.fps)

    def load_split(split: str | None, required: bool) -> WindowDataset | None:
        try:
            files = resolve(config.data, split)
        except (InputError, OSError):
            if required:
                raise
            return None
        if not files:
            if required:
                raise InputError(f"no motion files in the {split or 'whole'} split", " ".join(config.data))
            return None
        if not ranks.main:  # the main rank fills the cache first; the others then read it
            ranks.barrier()
        clips = preprocess(files, config.fps, progress=progress and ranks.main, rig=rig)
        if ranks.main:
            ranks.barrier()
        return WindowDataset(clips, config.window, config.stride)

    train_set = load_split(config.train_split, required=True)
    validate = bool(config.val_split) and has_splits(config.data)
    if config.val_split and not validate and ranks.main:
        print("note: the data has no splits/ folder, so there is no validation set: validation is skipped", file=sys.stderr)
    return train_set, load_split(config.val_split, required=False) if validate else None


def new_estimator(config: TrainConfig, train_set: WindowDataset, segments: np.ndarray | None) -> RootEstimator:
    """An untrained estimator for the training data's skeleton, normalised on its windows."""
    parents = train_set.clips.parents.tolist()
    try:
        representation = make_representation({"name": config.representation}, train_set.clips.joint_names, parents)
    except ValueError as error:
        raise InputError(str(error), " ".join(config.data)) from None
    return RootEstimator(
        config.model,
        {"in_features": representation.width(), "window": config.window, **config.model_options},
        train_set.clips.joint_names,
        config.fps,
        **normalisation(train_set, representation, config, segments),
        representation=representation.config(),
        parents=parents,
        bone_lengths=bone_lengths(train_set.clips.features[:100_000], parents).tolist(),
        offsets=train_set.clips.offsets.tolist(),
    )


class Objective:
    """What a step minimises: the paper's MSE (the loss logged and validated), plus, where
    ``config`` weighs them, foot sliding and the contact outputs' cross-entropy, both on the
    one contact rule applied to the ground truth."""

    def __init__(self, config: TrainConfig, layout: FeatureLayout):
        self.config, self.layout = config, layout

    def __call__(self, model: torch.nn.Module, features: torch.Tensor, target: torch.Tensor,
                 mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The loss and the objective of a batch."""
        config = self.config
        prediction, contact_logits = model(features, mask, with_contacts=True)
        loss = masked_mse(prediction, target, mask)
        objective = loss
        if config.foot_sliding_weight or config.contact_weight:
            feet, leg = self.layout.foot_positions(features), self.layout.leg_length(features, mask)
        if config.foot_sliding_weight:
            objective = objective + config.foot_sliding_weight * masked_sliding(prediction, target, feet, mask, config.fps, leg)
        if config.contact_weight:
            labels = contact_labels(target[:, :, None] + feet, config.fps, leg, mask)
            objective = objective + config.contact_weight * masked_contact_loss(contact_logits, labels, mask)
        return loss, objective


class _RunLogs:
    """The main rank's record of a run: steps.csv, metrics.csv, TensorBoard where installed,
    and the progress bar; on the other ranks, nothing."""

    def __init__(self, out: pathlib.Path, ranks: _Ranks, resumed_at: int | None, total_steps: int, label: str, progress: bool):
        from tqdm import tqdm

        self.steps = self.epochs = self.board = None
        step = resumed_at or 0
        if ranks.main:
            self.steps = _Log(out / "steps.csv", STEP_FIELDS, resumed_at)
            self.epochs = _Log(out / "metrics.csv", EPOCH_FIELDS, resumed_at)
            try:
                from torch.utils.tensorboard import SummaryWriter

                self.board = SummaryWriter(str(out / "tensorboard"), purge_step=step + 1 if resumed_at is not None else None)
            except ImportError:
                self.board = None
        self.bar = tqdm(total=total_steps, initial=min(step, total_steps), desc=label, unit="step",
                        disable=not (progress and ranks.main), file=sys.stderr)

    def step(self, state: RunState, steps_per_epoch: int, loss: float, lr: float, rate: float) -> None:
        self.steps.write({"step": state.step, "epoch": round(state.step / steps_per_epoch, 4), "loss": loss, "lr": lr,
                          "windows_per_s": round(rate, 2), "elapsed_s": round(state.elapsed, 2)})
        if self.board:
            self.board.add_scalar("train/loss_cm2", loss, state.step)
            self.board.add_scalar("train/lr", lr, state.step)
        self.bar.update(1)
        self.bar.set_postfix(loss=f"{loss:.1f}", windows_s=f"{rate:.0f}")

    def epoch(self, state: RunState, epoch: float, train_loss: float, val_loss: float) -> None:
        self.epochs.write({"epoch": round(epoch, 4), "step": state.step, "train_loss": train_loss, "val_loss": val_loss,
                           "elapsed_s": round(state.elapsed, 2)})
        if self.board:
            self.board.add_scalar("epoch/train_loss_cm2", train_loss, state.step)
            if not math.isnan(val_loss):
                self.board.add_scalar("epoch/val_loss_cm2", val_loss, state.step)

    def close(self) -> None:
        self.bar.close()
        for log in (self.steps, self.epochs):
            if log:
                log.close()
        if self.board:
            self.board.close()


def save_checkpoint(path: pathlib.Path, estimator: RootEstimator, optimizer: torch.optim.Optimizer, state: RunState,
                    config: TrainConfig, steps_per_epoch: int, status: str) -> None:
    """Everything a resumed run continues from (the format the shipped runs were saved in)."""
    _save(path, {**estimator.checkpoint(), "optimizer": optimizer.state_dict(), "step": state.step, "elapsed_s": state.elapsed,
                 "epoch_loss": state.epoch_loss, "windows_seen": state.windows_seen, "config": config.to_dict(), "rng": _rng_states(),
                 "status": status, "steps_per_epoch": steps_per_epoch, "best_val_loss": state.best_val_loss})


def end_epoch(epoch: float, state: RunState, estimator: RootEstimator, val_set: WindowDataset | None, config: TrainConfig,
              device: torch.device, ranks: _Ranks, out: pathlib.Path, logs: _RunLogs) -> None:
    """The epoch's row (train and validation loss), and ``best.pt`` where the validation
    loss is the run's lowest so far: the weights chosen on the validation split."""
    val_loss = evaluate_loss(estimator, val_set, config.batch_size, device) if (val_set and ranks.main) else float("nan")
    if ranks.main:
        if val_loss < state.best_val_loss:
            state.best_val_loss = val_loss
            _save(out / "best.pt", {**estimator.checkpoint(), "epoch": round(epoch, 4), "step": state.step, "val_loss": val_loss})
        logs.epoch(state, epoch, state.epoch_loss[0] / max(state.epoch_loss[1], 1), val_loss)
    ranks.barrier()


def train(config: TrainConfig, resume: bool = False, progress: bool = True) -> pathlib.Path:
    """Train ``config.model``; returns the run folder."""
    # the run: where it is written, what it resumes, what it fine-tunes
    device = pick_device(config.device)
    ranks = _Ranks(device)
    if config.threads:
        torch.set_num_threads(config.threads)
    out = pathlib.Path(config.out or os.path.join("runs", config.model))
    saved = checkpoint_to_resume(config, out, resume)
    initial, config = model_to_fine_tune(config)
    if ranks.main:
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "config.json", json.dumps(config.to_dict(), indent=2) + "\n")
    torch.manual_seed(config.seed)
    np.random.seed(config.seed)
    random.seed(config.seed)

    # the data
    train_set, val_set = training_data(config, initial, ranks, progress)
    parents = train_set.clips.parents.tolist()
    segments = body_segments(train_set.clips.joint_names, parents) if config.augment_proportions else None
    layout = FeatureLayout.of(train_set.clips.joint_names, parents)
    mirror = mirror_joints(train_set.clips.joint_names)
    shares = None
    if config.data_shares is not None:
        shares = SetShares.of(train_set, [resolve([spec], config.train_split) for spec in config.data], config.data_shares)

    # the model and the objective
    if initial is not None:
        check_skeleton(initial.joint_names, train_set.clips.joint_names, " ".join(config.data))
        estimator = initial.to(device)  # its normalisation too: the weights were learnt on it
    else:
        estimator = new_estimator(config, train_set, segments).to(device)
    if config.contact_weight and not estimator.contact_points:
        estimator = estimator.with_contacts([j + 1 for j in layout.feet]).to(device)
    estimator.floor_in_legs, estimator.ankle_floor_in_legs = floors_in_legs(train_set.clips)  # the floors its answers stand on
    objective = Objective(config, layout)
    optimizer = torch.optim.Adam(estimator.parameters(), lr=config.lr, betas=config.betas)

    # the run's state, restored from the checkpoint when resuming
    state = RunState()
    if saved is not None:
        state = RunState.of(saved, out, config.batch_size * ranks.world)
        estimator.load_state_dict(saved["estimator_state"])
        optimizer.load_state_dict(saved["optimizer"])
        _restore_rng(saved["rng"])
    model = estimator
    if ranks.world > 1:
        model = torch.nn.parallel.DistributedDataParallel(estimator, device_ids=[device.index] if device.type == "cuda" else None)
    steps_per_epoch = math.ceil(len(train_set) / (config.batch_size * ranks.world))
    if saved is not None and saved["steps_per_epoch"] != steps_per_epoch:
        raise InputError(f"the run took {saved['steps_per_epoch']} steps per epoch, this one would take {steps_per_epoch} "
                         "(another number of processes, or other data?)", out)
    total_steps = max(1, math.ceil(config.epochs * steps_per_epoch))
    budget_s = None if config.minutes is None else config.minutes * 60.0
    out_of_budget = f"stopped: time budget of {config.minutes:g} minutes" if budget_s is not None else ""
    logs = _RunLogs(out, ranks, state.step if saved is not None else None, total_steps, f"train {config.model}", progress)

    def checkpoint(status: str) -> None:
        if ranks.main:
            save_checkpoint(out / "checkpoint.pt", estimator, optimizer, state, config, steps_per_epoch, status)

    # the loop
    last_checkpoint = time.monotonic()
    model.train()
    if budget_s is not None and state.elapsed >= budget_s:
        state.status = out_of_budget
    try:
        while state.step < total_steps and state.status == "running":
            epoch, first = divmod(state.step, steps_per_epoch)
            batches = epoch_batches(len(train_set), epoch, config.seed, config.batch_size, ranks, shares)[first:]
            loader = torch.utils.data.DataLoader(train_set, batch_sampler=batches, num_workers=config.workers)
            last = time.monotonic()
            for features, target, mask in loader:
                features, target, mask = augment(features, target, mask, config, parents, segments, mirror=mirror)
                features, target, mask = features.to(device), target.to(device), mask.to(device)
                lr = learning_rate(config, max(state.step / total_steps, state.elapsed / budget_s if budget_s else 0.0))
                for group in optimizer.param_groups:
                    group["lr"] = lr
                optimizer.zero_grad(set_to_none=True)
                loss, total = objective(model, features, target, mask)
                total.backward()
                norm = torch.nn.utils.clip_grad_norm_(estimator.parameters(), config.grad_clip or float("inf"))
                if ranks.any(not (torch.isfinite(norm) and torch.isfinite(total))):
                    state.status = f"stopped: non-finite gradient at step {state.step + 1}"
                    break
                optimizer.step()
                seconds = time.monotonic() - last  # the step and loading its batch
                state.add_step(float(loss.detach()), len(features), len(features) * ranks.world, seconds)
                if ranks.main:
                    logs.step(state, steps_per_epoch, float(loss.detach()), lr, len(features) * ranks.world / max(seconds, 1e-9))
                if ranks.any(budget_s is not None and state.elapsed >= budget_s):
                    state.status = out_of_budget
                if state.step % steps_per_epoch == 0:
                    end_epoch(state.step / steps_per_epoch, state, estimator, val_set, config, device, ranks, out, logs)
                    state.epoch_loss = [0.0, 0]
                    checkpoint("running")
                    last_checkpoint = time.monotonic()
                elif time.monotonic() - last_checkpoint > config.checkpoint_minutes * 60:
                    checkpoint("running")
                    last_checkpoint = time.monotonic()
                if state.status != "running" or state.step >= total_steps:
                    break
                last = time.monotonic()  # validation and checkpoints do not count
        if state.status == "running":
            state.status = "finished"
        if state.step % steps_per_epoch and state.epoch_loss[1]:
            end_epoch(state.step / steps_per_epoch, state, estimator, val_set, config, device, ranks, out, logs)  # the partial last epoch
        checkpoint(state.status)
    finally:
        logs.close()

    # the run's summary
    if ranks.main:
        summary = {
            "status": state.status,
            "model": config.model,
            "parameters": count_parameters(estimator),
            "steps": state.step,
            "epochs": round(state.step / steps_per_epoch, 4),
            "steps_per_epoch": steps_per_epoch,
            "train_windows": len(train_set),
            "training_s": round(state.elapsed, 1),
            "windows_per_s": round(state.windows_seen / max(state.elapsed, 1e-9), 2),
            "world_size": ranks.world,
            "device": str(device),
        }
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
        from ..visualisation.curves import plot_learning_curve

        plot_learning_curve(out)
    ranks.barrier()
    return out
