"""Evaluation of any estimator (trained model or baseline) on windows of held-out clips.

Two modes score the same windows. By default the network answers each window alone (the
paper's protocol, Table 1). With ``whole_clips`` every clip is first estimated whole, as
``rootmotion estimate`` does it (overlapping windows stitched, feet planted, smoothed, in the precision
``estimate`` uses), and each window of that trajectory is scored: what a user gets.
"""

from __future__ import annotations

import dataclasses
import time
from collections import defaultdict
from typing import Any

import numpy as np
import torch

from ..datasets import WindowDataset, preprocess, resolve
from ..features import FeatureLayout
from ..kinematics import path_at
from ..features.contacts import contact_cues, contact_labels
from ..models import count_parameters
from ..models.baselines import BASELINES
from ..models.estimator import check_skeleton, load_estimator
from ..models.interface import Estimator
from .metrics import jitter_step, native_jitter, native_span, window_metrics

METRICS = [
    "mse_cm2",
    "horizontal_error_cm",
    "vertical_error_cm",
    "jitter_m_s3",
    "jitter_true_m_s3",
    "foot_sliding_cm",
    "foot_sliding_true_cm",
]


def load_any(spec: str, data: list[str] | None = None, window: int = 256, fps: float = 60.0, device: str = "cpu", progress: bool = True):
    """A trained estimator from a run folder or checkpoint, a shipped model by name
    (``default``, ``open``), or a baseline by name (fitted on the training split of ``data``)."""
    from ..pretrained import SHIPPED, model_path

    if spec in SHIPPED:
        return load_estimator(model_path(spec), device)
    if spec in BASELINES:
        clips = preprocess(resolve(data, "train"), fps, progress=progress)
        return BASELINES[spec].fit(clips, window)
    return load_estimator(spec, device)


@torch.no_grad()
def evaluate(estimator: Estimator, dataset: WindowDataset, batch_size: int = 64, device: str | torch.device = "cpu",
             whole_clips: bool = False, options=None, **changes) -> dict[str, Any]:
    """Metrics per window, averaged overall and per content (walk, run, ...).

    ``whole_clips``: score windows of each clip's whole estimate (see the module's
    docstring), made with ``options`` (an :class:`~rootmotion.estimation.options.EstimateOptions`,
    or keyword ``changes`` to its defaults: hop, smoothing, precision, plant, floor).
    """
    check_skeleton(estimator.joint_names, dataset.clips.joint_names, "evaluation data")
    layout = FeatureLayout.of(dataset.clips.joint_names, dataset.clips.parents)
    estimator = estimator.to(device).eval()
    per_window: dict[str, list[np.ndarray]] = defaultdict(list)
    model_seconds, frames = 0.0, 0
    if whole_clips:
        from ..estimation import stitched_trajectory
        from ..estimation.estimate import on_clip_frames
        from ..estimation.options import options_from

        started = time.perf_counter()
        options = options_from(options, {"batch_size": batch_size, **changes})
        trajectories = [stitched_trajectory(dataset.clips.clip(c)[0], estimator, options, float(dataset.clips.native_fps[c]))
                        for c in range(len(dataset.clips))]
        model_seconds = time.perf_counter() - started
        frames = int(dataset.clips.lengths().sum())
        estimated = WindowDataset(dataclasses.replace(dataset.clips, root_positions=np.concatenate(trajectories).astype(np.float32)),
                                  dataset.length, dataset.stride)
        estimates = (target for _, target, _ in torch.utils.data.DataLoader(estimated, batch_size=batch_size))
        native_paths = [on_clip_frames(path, dataset.clips.fps, dataset.clips.native_fps[c], len(dataset.clips.native_roots(c)))
                        for c, path in enumerate(trajectories)]  # what `rootmotion estimate` writes
    window = 0
    for features, target, mask in torch.utils.data.DataLoader(dataset, batch_size=batch_size):
        if whole_clips:
            estimate = next(estimates)
        else:
            started = time.perf_counter()
            estimate = estimator(features.to(device), mask.to(device)).cpu()
            model_seconds += time.perf_counter() - started
            frames += int(mask.sum())
        window_features = features.numpy().astype(np.float64)
        metrics = window_metrics(estimate.numpy().astype(np.float64), target.numpy().astype(np.float64), mask.numpy(),
                                 layout.foot_positions(window_features), dataset.clips.fps, layout.leg_length(window_features, mask.numpy()))
        items = range(window, window + len(mask))
        metrics["jitter_m_s3"], metrics["jitter_true_m_s3"] = _native_jitters(
            dataset, items, mask.numpy(), native_paths if whole_clips else estimate.numpy().astype(np.float64))
        window += len(mask)
        for name, values in metrics.items():
            per_window[name].append(values)
    values = {name: np.concatenate(parts) for name, parts in per_window.items()}
    contents = np.array([dataset.content(i) for i in range(len(dataset))])

    def summarise(selection: np.ndarray) -> dict[str, float]:
        summary = {name: float(np.nanmean(values[name][selection])) if np.isfinite(values[name][selection]).any() else float("nan") for name in METRICS}
        summary["windows"] = int(selection.sum())
        return summary

    return {
        "model": estimator.model_name,
        "parameters": count_parameters(estimator),
        "windows": len(dataset),
        "frames": frames,
        "fps": dataset.clips.fps,
        "frames_per_s": frames / max(model_seconds, 1e-9),
        "overall": summarise(np.ones(len(dataset), dtype=bool)),
        "per_content": {c: summarise(contents == c) for c in sorted(set(contents))},
    }


def _native_jitters(dataset: WindowDataset, items: range, mask: np.ndarray, estimates) -> tuple[np.ndarray, np.ndarray]:
    """Jitter (W,) of the estimate and of the truth on windows ``items``, each on its clip's own
    frames, at most at the dataset's rate (:func:`.metrics.native_jitter`,
    :func:`.metrics.jitter_step`). ``estimates``: each clip's whole path on its own frames, or
    the windows' own answers (W, N, 3) at the dataset's rate, brought onto the clip's frames
    that fall in the window by a cubic spline."""
    clips, fps = dataset.clips, dataset.clips.fps
    estimated, true = np.full(len(items), np.nan), np.full(len(items), np.nan)
    for row, item in enumerate(items):
        clip, start = (int(v) for v in dataset.index[item])
        native_fps, valid = float(clips.native_fps[clip]), int(mask[row].sum())
        span, step = native_span(start, valid, fps, native_fps), jitter_step(native_fps, fps)
        true[row] = native_jitter(clips.native_roots(clip)[span].astype(np.float64), native_fps, step)
        if isinstance(estimates, list):
            path = estimates[clip][span]
        else:
            times = np.arange(span.start, span.stop) * fps / native_fps - start  # in the window's frames
            path = path_at(estimates[row, :valid], np.clip(times, 0, valid - 1))
        estimated[row] = native_jitter(path, native_fps, step)
    return estimated, true


@torch.no_grad()
def contact_scores(estimator: Estimator, dataset: WindowDataset, batch_size: int = 64) -> dict[str, float] | None:
    """Precision and recall of a model's contact outputs (probability over 0.5) against the
    one contact rule on the ground truth, over every valid frame and foot point of the
    windows, and (``feet_precision``, ``feet_recall``) of its contacts read from the feet
    alone where it has them; None for a model without contact outputs."""
    points = estimator.contact_points
    if not points:
        return None
    layout = FeatureLayout.of(dataset.clips.joint_names, dataset.clips.parents, feet=points)
    detector = getattr(estimator, "foot_contacts", None)
    counts = np.zeros((2, 3))  # the network's, the feet alone's: true positives, predicted, actual
    for features, target, mask in torch.utils.data.DataLoader(dataset, batch_size=batch_size):
        feet, leg = layout.foot_positions(features), layout.leg_length(features, mask)
        labels = contact_labels(target[:, :, None] + feet, dataset.clips.fps, leg, mask) > 0.5
        _, logits = estimator(features, mask, with_contacts=True)
        said = [logits]
        if detector is not None:
            with torch.inference_mode():
                said.append(detector(torch.from_numpy(contact_cues(feet.numpy().astype(np.float64), leg.numpy(), dataset.clips.fps))))
        for row, found in enumerate(said):
            predicted = (found > 0) & mask[..., None]
            counts[row] += [float((predicted & labels).sum()), float(predicted.sum()), float(labels.sum())]
    precision, recall = counts[:, 0] / np.maximum(counts[:, 1], 1.0), counts[:, 0] / np.maximum(counts[:, 2], 1.0)
    return {"contact_precision": precision[0], "contact_recall": recall[0],
            **({"feet_precision": precision[1], "feet_recall": recall[1]} if detector is not None else {})}


_COLUMNS = [
    ("mse_cm2", "MSE (cm²)", ".2f"),
    ("horizontal_error_cm", "horiz. error (cm)", ".2f"),
    ("vertical_error_cm", "vert. error (cm)", ".2f"),
    ("jitter_m_s3", "jitter on the clip's frames (m/s³)", ".1f"),
    ("foot_sliding_cm", "foot sliding (cm/frame)", ".3f"),
]


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def format_table(results: list[dict[str, Any]]) -> str:
    """Markdown: one row per estimator with its overall metrics, then the ground truth's own
    jitter and sliding (the floor any estimate is compared against)."""
    header = ["model", "parameters", *(title for _, title, _ in _COLUMNS), "frames/s"]
    lines = [_row(header), _row(["---"] * len(header))]
    for result in results:
        overall = result["overall"]
        cells = [format(overall[key], spec) for key, _, spec in _COLUMNS]
        lines.append(_row([result["model"], f"{result['parameters']:,}", *cells, f"{result['frames_per_s']:,.0f}"]))
    if results:
        truth = results[0]["overall"]
        lines.append(_row(["ground truth", "", "0", "0", "0", f"{truth['jitter_true_m_s3']:.1f}", f"{truth['foot_sliding_true_cm']:.3f}", ""]))
    return "\n".join(lines)


def format_content_table(results: list[dict[str, Any]], metric: str = "mse_cm2") -> str:
    """Markdown: one row per content (walk, run, ...), one column per estimator."""
    contents = sorted({c for r in results for c in r["per_content"]})
    lines = [_row(["content", "windows", *(r["model"] for r in results)]), _row(["---"] * (len(results) + 2))]
    for content in contents:
        windows = next(r["per_content"][content]["windows"] for r in results if content in r["per_content"])
        cells = [f"{r['per_content'].get(content, {}).get(metric, float('nan')):.2f}" for r in results]
        lines.append(_row([content, str(windows), *cells]))
    return "\n".join(lines)
