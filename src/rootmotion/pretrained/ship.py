"""Ship a trained run as the package's default model: its estimator alone (no optimiser
state, so the file stays small), at the epoch chosen on the validation split (``best.pt``)
when the run has one, and a model card with what it was trained on, under which licence,
with which settings, and how it measured on the test split and on the demo clip beside the
kinematic baseline.

    python -m rootmotion.pretrained.ship RUN [--data bandai-namco]
"""

from __future__ import annotations

import argparse
import io
import json
import pathlib
from typing import Any

import torch

from ..demo import demo_metrics, kinematic_for
from ..procedural import demo_clip
from ..datasets import WindowDataset, preprocess, resolve
from ..evaluation import evaluate, format_content_table, format_table
from ..formats import atomic_write, atomic_write_text
from ..models.baselines import KinematicBaseline
from ..models.estimator import load_estimator
from . import DEFAULT_CHECKPOINT

LICENCE = (
    "The weights were trained on the Bandai-Namco Research Motion datasets (Kobayashi et al. 2023), "
    "licensed CC BY-NC 4.0. They inherit its non-commercial condition: **the default model is for "
    "non-commercial use only**, with attribution to the dataset. The code of rootmotion is MIT-licensed; "
    "models you train on your own data are yours."
)


SETTINGS = ("init_from", "epochs", "minutes", "batch_size", "lr", "lr_schedule", "foot_sliding_weight", "betas", "stride", "augment_yaw", "augment_tempo", "augment_proportions", "seed")


def model_card(run: pathlib.Path, estimator, chosen: str, results: list[dict[str, Any]], whole: list[dict[str, Any]],
               demo: dict[str, dict], data: list[str]) -> str:
    config = json.loads((run / "config.json").read_text())
    summary = json.loads((run / "summary.json").read_text())
    description = estimator.description()
    demo_rows = [f"| {name} | {m['mse_cm2']:,.1f} | {m['horizontal_error_cm']:.1f} | {m['vertical_error_cm']:.1f} | {m['jitter_m_s3']:,.0f} | {m['foot_sliding_cm']:.3f} |"
                 for name, m in demo.items()]
    return "\n".join([
        "# rootmotion default model",
        "",
        LICENCE,
        "",
        "## What it is",
        "",
        f"- Network: `{description['model_name']}` {description['model_config']}, "
        f"representation `{description['representation']['name']}` (see `rootmotion/features/representations.py`).",
        f"- Skeleton: {len(estimator.joint_names)} joints from the root down: {', '.join(estimator.joint_names)}; "
        "other rigs are matched by structure when the representation uses positions only.",
        f"- Frame rate {estimator.fps:g} fps (clips are resampled to it and back), windows of {estimator.window} frames.",
        "",
        "## How it was trained",
        "",
        f"- Data: {', '.join(data)}, `{config['train_split']}` split; model chosen on `{config['val_split']}`.",
        f"- Settings: {json.dumps({k: config.get(k) for k in SETTINGS})}.",
        f"- Ran {summary['epochs']} epochs ({summary['steps']} steps) in {summary['training_s'] / 60:.1f} minutes on {summary['device']} "
        f"({summary['windows_per_s']} windows/s); status: {summary['status']}.",
        f"- Shipped weights: {chosen}.",
        "",
        "## How it measures on the test split",
        "",
        "What `rootmotion estimate` gives (`rootmotion evaluate ... --whole-clips`): each clip estimated whole "
        "(overlapping windows stitched, feet planted, a Gaussian of one frame), then scored on the same windows:",
        "",
        format_table(whole),
        "",
        "The network's own answers per window, the paper's protocol (`rootmotion evaluate`):",
        "",
        format_table(results),
        "",
        "MSE (cm²) per content, per window:",
        "",
        format_content_table(results),
        "",
        "## On the demo clip (`rootmotion demo`: procedural walk then run, not captured, our own proportions)",
        "",
        "| estimate | MSE cm² | horizontal cm | vertical cm | jitter m/s³ | foot sliding cm/frame |",
        "|---|---|---|---|---|---|",
        *demo_rows,
        "",
    ])


def ship(run: str | pathlib.Path, data: list[str] | None = None, out: pathlib.Path = DEFAULT_CHECKPOINT) -> pathlib.Path:
    run = pathlib.Path(run)
    data = data or ["bandai-namco"]
    best = run / "best.pt"
    chosen = "the last step of the run"
    if best.exists():
        saved = torch.load(best, map_location="cpu", weights_only=True)
        chosen = f"epoch {saved['epoch']:g} (step {saved['step']}), lowest validation loss of the run: {saved['val_loss']:.1f} cm²"
    estimator = load_estimator(best if best.exists() else run)
    test = WindowDataset(preprocess(resolve(data, "test"), estimator.fps), estimator.window, 16)
    kinematic = KinematicBaseline.fit(preprocess(resolve(data, "train"), estimator.fps), estimator.window)
    results, whole = [], []
    for name, candidate in (("default model", estimator), ("kinematic baseline", kinematic)):
        for scores, whole_clips in ((results, False), (whole, True)):
            scores.append({**evaluate(candidate, test, whole_clips=whole_clips), "model": name})
    truth = demo_clip().motion
    demo = {"default model": demo_metrics(truth, estimator), "kinematic baseline": demo_metrics(truth, kinematic_for(truth))}
    buffer = io.BytesIO()
    torch.save(estimator.checkpoint(), buffer)
    atomic_write(out, buffer.getvalue())
    atomic_write_text(out.with_name("MODEL_CARD.md"), model_card(run, estimator, chosen, results, whole, demo, data))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="a run folder from rootmotion train")
    parser.add_argument("--data", nargs="+", help="the data it was trained on (default bandai-namco)")
    args = parser.parse_args()
    print(ship(args.run, args.data))


if __name__ == "__main__":
    main()
