"""Reproduce the paper's Table 1: train the three models on the standard split at a given
budget, evaluate them beside the two baselines on the test split, and write a report.

Runs live in ``OUT/runs/MODEL``. A run that already finished its budget there is reused, a
run that was interrupted is resumed, so the command can be re-issued after a kill.
"""

from __future__ import annotations

import json
import os
import pathlib
import platform
import time
from typing import Any, Sequence

import torch

from ..datasets import WindowDataset, has_splits, preprocess, resolve
from ..errors import InputError
from ..formats import atomic_write_text
from ..models.baselines import BASELINES
from ..models.estimator import load_estimator
from ..training import TrainConfig, train
from .evaluate import evaluate, format_content_table, format_table

PAPER_TABLE = {"gru": (10.49, 616_067), "cnn": (9.46, 167_746_819), "attention": (7.73, 153_475)}
PAPER_NAMES = {"gru": "RNN", "cnn": "CNN", "attention": "proposed"}
EXAMPLE_CONTENTS = ("walk", "run", "dash")


def machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as info:
            cpu = next(line.split(":", 1)[1].strip() for line in info if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    gpu = f", {torch.cuda.get_device_name(0)}" if torch.cuda.is_available() else ", no GPU"
    return f"{cpu}, {os.cpu_count()} cores{gpu}; Python {platform.python_version()}, torch {torch.__version__}"


def _run_model(model: str, run: pathlib.Path, epochs: float | None, minutes: float | None, data, threads, progress) -> pathlib.Path:
    config = TrainConfig(model=model, data=list(data) if data else ["bandai-namco"], epochs=epochs if epochs is not None else 300,
                         minutes=minutes, out=str(run), threads=threads)
    summary = run / "summary.json"
    if summary.exists() and (run / "config.json").exists():
        saved = json.loads((run / "config.json").read_text())
        if saved.get("epochs") == config.epochs and saved.get("minutes") == config.minutes:
            return run  # this budget is done
    resume = (run / "checkpoint.pt").exists()
    if resume and summary.exists():
        summary.unlink()  # a larger budget continues the finished run
    train(config, resume=resume, progress=progress)
    return run


def _chosen_weights(run: pathlib.Path) -> tuple[pathlib.Path, str]:
    """The run's weights with the lowest validation loss (best.pt), else its last state, and which."""
    best = run / "best.pt"
    if best.exists():
        epoch = torch.load(best, map_location="cpu", weights_only=True)["epoch"]
        return best, f"lowest val loss, epoch {epoch:g}"
    return run / "checkpoint.pt", "last"


def reproduce(
    epochs: float | None = None,
    minutes: float | None = None,
    out: str | os.PathLike = "reports",
    data: Sequence[str] | None = None,
    models: Sequence[str] = ("attention", "gru", "cnn"),
    threads: int | None = None,
    progress: bool = True,
) -> pathlib.Path:
    """Train, evaluate, and write ``OUT/table1.md``, ``OUT/results.json`` and the plots."""
    from ..visualisation.curves import plot_learning_curves
    from ..visualisation.trajectories import plot_trajectories

    if epochs is None and minutes is None:
        epochs = 300.0
    if not has_splits(data):
        raise InputError("reproduce needs one data folder with a splits/ folder (train, val and test lists)", " ".join(data or []))
    out = pathlib.Path(out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    started = time.time()
    runs = {m: _run_model(m, out / "runs" / m, epochs, minutes, data, threads, progress) for m in models}

    train_clips = preprocess(resolve(data, "train"), 60.0, progress=progress)
    test_clips = preprocess(resolve(data, "test"), 60.0, progress=progress)
    test_set = WindowDataset(test_clips, 256, 16)
    weights = {m: _chosen_weights(run) for m, run in runs.items()}
    estimators: dict[str, Any] = {m: load_estimator(path) for m, (path, _) in weights.items()}
    for name, baseline in BASELINES.items():
        estimators[name] = baseline.fit(train_clips, 256)
    results = []
    for name, estimator in estimators.items():
        result = evaluate(estimator, test_set, batch_size=64 if name != "cnn" else 16)
        result["model"] = name
        if name in runs:
            result["training"] = json.loads((runs[name] / "summary.json").read_text())
            result["weights"] = weights[name][1]
        results.append(result)

    plot_learning_curves(runs, out / "learning_curves.png")
    examples = _examples(test_set, estimators)
    plot_trajectories(examples, out / "trajectories.png", test_clips.fps)
    report = {
        "budget": {"epochs": epochs, "minutes_per_model": minutes},
        "machine": machine(),
        "data": list(data) if data else ["bandai-namco"],
        "test_windows": len(test_set),
        "wall_clock_s": round(time.time() - started, 1),
        "results": results,
    }
    atomic_write_text(out / "results.json", json.dumps(report, indent=2, default=float) + "\n")
    atomic_write_text(out / "table1.md", _markdown(report, examples))
    return out


def _examples(test_set: WindowDataset, estimators: dict[str, Any]):
    """The first full-length window of a test walk, run and dash, estimated by every model."""
    examples = []
    for content in EXAMPLE_CONTENTS:
        candidates = [i for i in range(len(test_set)) if test_set.content(i) == content]
        if not candidates:
            continue
        index = max(candidates, key=lambda i: (test_set.window(i)[2].sum(), -i))
        features, target, mask = test_set.window(index)
        valid = int(mask.sum())
        batch = torch.from_numpy(features)[None], torch.from_numpy(mask)[None]
        with torch.no_grad():
            estimates = {name: est(*batch)[0, :valid].numpy() for name, est in estimators.items()}
        clip = pathlib.Path(test_set.clips.files[test_set.index[index, 0]]).name
        examples.append((f"{content} ({clip})", target[:valid], estimates))
    return examples


def _markdown(report: dict[str, Any], examples) -> str:
    results = report["results"]
    by_name = {r["model"]: r for r in results}
    budget = report["budget"]
    budget_text = (f"{budget['minutes_per_model']:g} minutes of training per model" if budget["minutes_per_model"]
                   else f"{budget['epochs']:g} epochs per model")
    lines = [
        f"# Table 1, reproduced on {'Bandai-Namco' if report['data'] == ['bandai-namco'] else ', '.join(report['data'])}",
        "",
        f"Budget: **{budget_text}** (the paper: 300 epochs on a V100). Machine: {report['machine']}.",
        f"Data: {', '.join(report['data'])}, standard split; trained on `train`, validated on `val`, "
        f"reported on `test` ({report['test_windows']} windows of 256 frames at 60 fps, stride 16; short clips padded and masked).",
        "",
        "## The paper's table beside ours",
        "",
        "| model | paper MSE | paper parameters | measured MSE (cm²) | measured parameters | epochs trained | weights evaluated | training time | windows/s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for model in ("gru", "cnn", "attention"):
        if model not in by_name:
            continue
        paper_mse, paper_params = PAPER_TABLE[model]
        result = by_name[model]
        training = result.get("training", {})
        lines.append(
            f"| {PAPER_NAMES[model]} ({model}) | {paper_mse} | {paper_params:,} | {result['overall']['mse_cm2']:.2f} | "
            f"{result['parameters']:,} | {training.get('epochs', float('nan')):.3g} | {result.get('weights', 'last')} | "
            f"{training.get('training_s', 0) / 60:.1f} min | "
            f"{training.get('windows_per_s', float('nan')):.1f} |"
        )
    for name in BASELINES:
        if name in by_name:
            lines.append(f"| {name} baseline | | | {by_name[name]['overall']['mse_cm2']:.2f} | 0 | | | | |")
    lines += [
        "",
        "The paper's inputs were 24 joints (165 features); Bandai-Namco's skeleton below the root has 21 joints "
        "(144 features), so the first layer, and with it the parameter count, is slightly smaller "
        "(the paper's counts are checked at 165 inputs in `tests/test_models.py`). "
        "The paper does not state the MSE's units; ours are cm² over the three coordinates, horizontal components relative to each window's first frame.",
        "",
        "## All metrics on the test split",
        "",
        format_table(results),
        "",
        "Jitter: mean norm of the root's third finite difference times fps³. Foot sliding: mean horizontal displacement per frame "
        "of the foot joints rebuilt with the estimated root, on frames where the ground-truth foot is planted "
        "(slower than 20 cm/s and within 10 cm of its lowest height in the window). frames/s: inference on this machine, batched windows.",
        "",
        "## MSE (cm²) per content",
        "",
        format_content_table(results),
        "",
        "## Plots",
        "",
        "![learning curves](learning_curves.png)",
        "",
        "![trajectories](trajectories.png)",
        "",
        "Trajectories: " + "; ".join(title for title, _, _ in examples) + " (the longest test window of each, ground truth in black).",
        "",
        f"Produced by `rootmotion reproduce`; its last invocation took {report['wall_clock_s'] / 60:.0f} minutes of wall-clock time "
        "(runs that earlier invocations finished are reused, not retrained).",
        "",
    ]
    ordering = sorted((r for r in results if r["model"] in PAPER_TABLE), key=lambda r: r["overall"]["mse_cm2"])
    lines.insert(lines.index("## All metrics on the test split") - 1,
                 "Measured ordering (best first): " + " < ".join(r["model"] for r in ordering) + ".\n")
    return "\n".join(lines)

