"""Ship a trained run as one of the package's models (:data:`rootmotion.pretrained.SHIPPED`):
its estimator alone (no optimiser state, so the file stays small), at the epoch chosen on
the validation split (``best.pt``) when the run has one, with the files it was trained and
chosen on recorded in it, and a model card with what it was trained on, under which
licences, with which settings, and how it measured on the test split, on every validation
set (the report of ``rootmotion generalisation``, if given) and on the demo clips beside
the kinematic baseline.

    python -m rootmotion.pretrained.ship RUN [--name default|open] [--data bandai-namco ...]
        [--test-data bandai-namco] [--generalisation reports/generalisation.md]
"""

from __future__ import annotations

import argparse
import io
import json
import pathlib
from typing import Any

import torch

from .. import procedural
from ..demo import demo_clip, demo_metrics, kinematic_for
from ..features.rigs import rig_of
from ..datasets import preprocess, resolve
from ..datasets.sources import NAMED, find_named
from ..evaluation import evaluate, format_content_table, format_table
from ..evaluation.generalisation import windows_for
from ..formats import atomic_write, atomic_write_text
from ..models.baselines import KinematicBaseline, ankle_floor_in_legs, floors_in_legs
from ..models.estimator import load_estimator
from . import SHIPPED

# what each training set's terms are, as its README in shared/data states them
DATA_LICENCES = {
    "bandai-namco": "the Bandai-Namco Research Motion datasets (Kobayashi et al. 2023), CC BY-NC 4.0",
    "hdm05": "HDM05 (Müller et al. 2007, Universität Bonn), reported as CC BY-SA 3.0",
    "cmu-train": "the CMU Graphics Lab Motion Capture Database (mocap.cs.cmu.edu), free for research, "
                 "includable in commercial products but not for resale",
    "cmu-salsa": "the CMU Graphics Lab Motion Capture Database's salsa (cmu-train's subjects 60 and 61; its Indian dance "
                 "and karate held out), free for research, includable in commercial products but not for resale",
    "cmu": "the CMU Graphics Lab Motion Capture Database (validation only)",
    "procedural": "rootmotion's own procedural walks and runs (`rootmotion generate set`), made by the project, MIT",
    "procedural-back": "rootmotion's own procedural backward walks (`rootmotion generate set --kinds walk-back`), made by the project, MIT",
}
ATTRIBUTION = ("HDM05's authors ask that work using it cite Müller et al., *Documentation Mocap Database HDM05*, Technical "
               "Report CG-2007-2, Universität Bonn, 2007; CMU asks for: *The data used in this project was obtained from "
               "mocap.cs.cmu.edu. The database was created with funding from NSF EIA-0196217.*")
OPEN_TERMS = """\
**What a studio may do with it.** None of this data forbids commercial use, so the open model may be used in
commercial work: estimating roots for a game's or a film's animation, in-house tools, shipped products. Read
carefully, the terms bind as follows (this is our reading, not legal advice):

- HDM05 is shared under CC BY-SA 3.0. Whether trained weights are an adaptation of their training data is unsettled,
  so we take the careful reading: **the weights are shared under CC BY-SA 3.0**. Whoever passes them on (inside a tool,
  a plug-in or a product) must credit HDM05 (the citation below), name the licence, and pass them on under CC BY-SA 3.0
  (or a compatible licence), with no further restrictions on them. A studio that only uses the model in its own
  pipeline passes nothing on.
- The motion the model writes (a root trajectory under your own clip) is your clip with a new root: it contains no
  HDM05 or CMU data, and we do not read the share-alike condition as reaching it.
- CMU's database may be used for any purpose, including commercial products, but not resold as data; it asks for
  the acknowledgment below.
- The procedural clips are the project's own (MIT, like the code).

What to ship with it: this card (or its licence section), the CC BY-SA 3.0 notice for the weights, and the two
attributions below."""


def licence_line(data: list[str]) -> str:
    """One line naming the terms the weights inherit from ``data``."""
    if "bandai-namco" in data:
        condition = "non-commercial use only (CC BY-NC 4.0)"
    elif "hdm05" in data:
        condition = "commercial use allowed, weights under CC BY-SA 3.0 with attribution"
    else:
        condition = "see the training data's terms"
    named = [name for name in data if name != "cmu"]
    return f"{condition}: trained on {', '.join(named) if named else 'your data'} (see its model card)"


def licence_text(data: list[str]) -> str:
    trained = [f"- {DATA_LICENCES.get(pathlib.Path(spec).name, f'{spec} (under its own terms)')}" for spec in data]
    data = [pathlib.Path(spec).name for spec in data]
    if "bandai-namco" in data:
        condition = ("They inherit the strictest of these conditions: **the default model is for non-commercial use only** "
                     "(Bandai-Namco's CC BY-NC 4.0), with attribution to every dataset.")
    elif "hdm05" in data:
        condition = "No Bandai-Namco data was used to train or choose it: **it may be used commercially** (below).\n\n" + OPEN_TERMS
    else:
        condition = "They carry the terms of that data."
    return "\n".join([
        "The weights were trained and chosen on:", "", *trained, "",
        f"{condition}\n\n{ATTRIBUTION} The code of rootmotion is MIT-licensed; models you train on your own data are yours.",
    ])


SETTINGS = ("init_from", "epochs", "minutes", "batch_size", "lr", "lr_schedule", "foot_sliding_weight", "contact_weight", "betas", "stride",
            "augment_yaw", "augment_mirror", "augment_tempo", "augment_proportions", "seed")


def model_card(run: pathlib.Path, estimator, chosen: str, results: list[dict[str, Any]], whole: list[dict[str, Any]],
               demo: dict[str, dict], data: list[str], generalisation: str = "", name: str = "default",
               test_data: list[str] | None = None) -> str:
    config = json.loads((run / "config.json").read_text())
    summary = json.loads((run / "summary.json").read_text())
    description = estimator.description()

    def fitted_on(blend) -> str:
        return f"the train splits of {', '.join(blend.fitted_on)}" if blend.fitted_on else "the training sets' train splits"

    demo_rows = [f"| {clip} | {name} | {m['mse_cm2']:,.1f} | {m['horizontal_error_cm']:.1f} | {m['vertical_error_cm']:.1f} | "
                 f"{m['jitter_m_s3']:,.0f} | {m['foot_sliding_cm']:.3f} |" for clip, rows in demo.items() for name, m in rows.items()]
    return "\n".join([
        f"# rootmotion {name} model (`--model {name}`)",
        "",
        licence_text(data),
        "",
        "## What it is",
        "",
        f"- Network: `{description['model_name']}` {description['model_config']}, "
        f"representation `{description['representation']['name']}` (see `rootmotion/features/representations.py`).",
        f"- Skeleton: {len(estimator.joint_names)} joints from the root down: {', '.join(estimator.joint_names)}; "
        "other rigs are matched by structure when the representation uses positions only.",
        f"- Frame rate {estimator.fps:g} fps (clips are resampled to it and back), windows of {estimator.window} frames.",
        *([f"- Floor: where a foot is down, its lowest point stands {estimator.floor_in_legs:.4f} leg lengths (hip to ankle) up, "
           + (f"or {estimator.ankle_floor_in_legs:.4f} on a rig whose feet end at the ankles (no toe joints), "
              if estimator.ankle_floor_in_legs is not None else "")
           + "as its training data's did (the median over their frames); `--ground network` puts it where the network does instead."]
          if estimator.floor_in_legs is not None else []),
        *(["- Fusion: each step's share of the stance foot against the network's own comes from a learned fusion "
           f"(the mean of {estimator.blend.config()['members']} small networks of {estimator.blend.config()['hidden']} units, "
           f"each reading {estimator.blend.config().get('kernel', 1)} steps around the step, "
           "`rootmotion/models/blend.py`), fitted after the network "
           "by `rootmotion fit-blend` on "
           + fitted_on(estimator.blend) + ", each set alike."]
          if estimator.blend is not None else []),
        *(["- For unfamiliar content (`--unfamiliar`): contacts read from the feet alone (`rootmotion/models/footcontacts.py`, "
           "fitted by `rootmotion fit-contacts` on the training sets' train splits) and a second fusion that reads them, fitted by "
           "`rootmotion fit-blend --unfamiliar` on the network's paths given a made-up drift, so that it leans on the stance foot, "
           f"on {fitted_on(estimator.unfamiliar_blend)}."]
          if getattr(estimator, "fuses_unfamiliar", False) else []),
        *([f"- Travel: where the network's steps meet the stance foot's, they are scaled by min(1 + {estimator.travel_gain['slope']:g} v, "
           f"{estimator.travel_gain['largest']:g}), v the network's own speed in legs/s (`rootmotion/estimation/travel.py`): on capture "
           "unlike its training it travels short, the more so the faster. Fitted by `rootmotion fit-travel` on "
           f"{', '.join(estimator.travel_gain.get('fitted_on', ['validation capture']))}, each set alike."]
          if estimator.travel_gain else []),
        "",
        "## How it was trained",
        "",
        f"- Data: {', '.join(data)}, `{config['train_split']}` split; model chosen on `{config['val_split']}` "
        f"({len(estimator.training_data['train'])} and {len(estimator.training_data['val'])} files, each recorded in the checkpoint).",
        f"- Settings: {json.dumps({k: config.get(k) for k in SETTINGS})}.",
        *_continued_from(config),
        f"- Ran {summary['epochs']} epochs ({summary['steps']} steps) in {summary['training_s'] / 60:.1f} minutes on {summary['device']} "
        f"({summary['windows_per_s']} windows/s); status: {summary['status']}.",
        f"- Shipped weights: {chosen}.",
        "",
        f"## How it measures on the test split of {', '.join(test_data or data)}",
        "",
        "What `rootmotion estimate` gives (`rootmotion evaluate ... --whole-clips`): each clip estimated whole "
        "(overlapping windows stitched, fused with the stance foot where its contacts say a foot is down, smoothed as the body's jitter asks), then scored on the same windows:",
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
        *([generalisation.replace("# Generalisation", "## Generalisation", 1).replace("\n## ", "\n### "), ""] if generalisation else []),
        "## On the demo clips (`rootmotion demo`: a CMU walk; `--procedural`: our own walk then run, not captured)",
        "",
        "| clip | estimate | MSE cm² | horizontal cm | vertical cm | jitter m/s³ | foot sliding cm/frame |",
        "|---|---|---|---|---|---|---|",
        *demo_rows,
        "",
    ])


def _continued_from(config: dict) -> list[str]:
    """The card's line on the run a fine-tuned run started from, read from that run's folder
    (where this machine has it), down to the run that started from random initialisation."""
    lines, start = [], config.get("init_from")
    while start:
        folder = pathlib.Path(start) if pathlib.Path(start).is_dir() else pathlib.Path(start).parent
        try:
            earlier = json.loads((folder / "config.json").read_text())
            summary = json.loads((folder / "summary.json").read_text())
        except (OSError, ValueError):
            lines.append(f"- Continued from `{start}`.")
            break
        origin = "from random initialisation" if not earlier.get("init_from") else f"from `{earlier['init_from']}`"
        lines.append(f"- Continued from `{start}`, trained {origin} on {', '.join(earlier['data'])} "
                     f"(shares {earlier.get('data_shares')}) for {summary['epochs']} epochs in {summary['training_s'] / 60:.0f} minutes, "
                     f"lr {earlier.get('lr')}.")
        start = earlier.get("init_from")
    return lines


def relative_files(files: list[pathlib.Path], data: list[str]) -> list[str]:
    """Each file as SET/PATH, PATH relative to the folder of the data spec it came from."""
    roots = [(spec, (find_named(spec) if spec in NAMED else pathlib.Path(spec)).resolve()) for spec in data]
    named = []
    for file in files:
        resolved = file.resolve()
        spec, root = next(((s, r) for s, r in roots if resolved.is_relative_to(r)), (None, None))
        named.append(f"{pathlib.Path(spec).name}/{resolved.relative_to(root)}" if root else str(file))
    return named


def ship(run: str | pathlib.Path, data: list[str] | None = None, out: pathlib.Path | None = None, name: str = "default",
         generalisation: str | pathlib.Path | None = None, test_data: list[str] | None = None,
         weights: str | pathlib.Path | None = None, floor_from: list[str] | None = None) -> pathlib.Path:
    """The run shipped as model ``name`` (:data:`SHIPPED`), at ``out`` (default: in the
    package), its card beside it. ``weights``: a checkpoint to ship instead of the run's own
    (the shipped one, to remake its card and record its data; ``run`` then gives only the
    settings and the log). ``floor_from``: the training sets whose floors the model keeps, one
    for rigs with toes and one for rigs whose feet end at the ankles (:func:`floors_in_legs`;
    default: those it kept from training, the ankles' read from its training data where it kept none; procedural clips stand their toe joints on the floor,
    which no captured rig does, so the open model keeps its captured sets' floors)."""
    run = pathlib.Path(run)
    data = data or ["bandai-namco"]
    out = pathlib.Path(out) if out is not None else SHIPPED[name].path()
    best = pathlib.Path(weights) if weights else run / "best.pt"
    chosen = "the last step of the run"
    saved = torch.load(best, map_location="cpu", weights_only=True) if best.exists() else {}
    if "val_loss" in saved:
        chosen = f"epoch {saved['epoch']:g} (step {saved['step']}), lowest validation loss of the run: {saved['val_loss']:.1f} cm²"
    elif "chosen" in saved:  # a shipped checkpoint says how it was chosen
        chosen = saved["chosen"]
    estimator = load_estimator(best if best.exists() else run)
    names = [pathlib.Path(spec).name for spec in data]  # runs/procedural: procedural
    estimator.licence = licence_line(names)
    estimator.training_data = {"data": names,
                               **{split: relative_files(resolve(data, split), data) for split in ("train", "val")}}
    rig = rig_of(estimator)
    test = windows_for(resolve(test_data or data, "test"), estimator, progress=True)
    training = preprocess(resolve(data, "train"), estimator.fps, rig=rig)
    kinematic = KinematicBaseline.fit(training, estimator.window)
    if floor_from:
        estimator.floor_in_legs, estimator.ankle_floor_in_legs = floors_in_legs(preprocess(resolve(floor_from, "train"), estimator.fps, rig=rig))
    elif estimator.floor_in_legs is None:  # a run from before training kept them
        estimator.floor_in_legs, estimator.ankle_floor_in_legs = floors_in_legs(training)
    if estimator.ankle_floor_in_legs is None:  # kept from before every rig's ankles gave one
        estimator.ankle_floor_in_legs = ankle_floor_in_legs(training)
    results, whole = [], []
    for label, candidate in ((f"{name} model", estimator), ("kinematic baseline", kinematic)):
        for scores, whole_clips in ((results, False), (whole, True)):
            scores.append({**evaluate(candidate, test, whole_clips=whole_clips), "model": label})
    demo = {}
    for clip, truth in (("CMU 35_01", demo_clip()), ("procedural", procedural.demo_clip().motion)):
        demo[clip] = {f"{name} model": demo_metrics(truth, estimator), "kinematic baseline": demo_metrics(truth, kinematic_for(truth), estimator.fps)}
    report = pathlib.Path(generalisation).read_text() if generalisation else ""
    buffer = io.BytesIO()
    torch.save({**estimator.checkpoint(), "chosen": chosen}, buffer)
    atomic_write(out, buffer.getvalue())
    atomic_write_text(out.with_name(SHIPPED[name].card), model_card(run, estimator, chosen, results, whole, demo, data, report, name, test_data))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="a run folder from rootmotion train")
    parser.add_argument("--data", nargs="+", help="the data it was trained on (default bandai-namco)")
    parser.add_argument("--name", choices=sorted(SHIPPED), default="default", help="which shipped model it becomes")
    parser.add_argument("--test-data", nargs="+", help="where its card's test scores come from (default: --data's test split)")
    parser.add_argument("--generalisation", help="the report of rootmotion generalisation on this run, for the card")
    parser.add_argument("--weights", help="ship this checkpoint instead of the run's (to remake a shipped model's card)")
    parser.add_argument("--floor-from", nargs="+", help="the training sets whose floor the model keeps (default: all of --data)")
    args = parser.parse_args()
    print(ship(args.run, args.data, None, args.name, args.generalisation, args.test_data, args.weights, args.floor_from))


if __name__ == "__main__":
    main()
