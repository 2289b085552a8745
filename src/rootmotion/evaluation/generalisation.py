"""How a model carries over to capture it did not learn from: one report over every
validation set, against the stance-foot solver, written by one command
(``rootmotion generalisation``).

Sets: Bandai-Namco's val and test splits (the styles seen in training), HDM05's val split
(actor mm, another studio and rig, mostly not locomotion) and the CMU walks and runs of
subjects 35-39 (another studio, rig and frame rate; validation only); and CMU's Indian
dance and karate (subjects 94 and 135: not locomotion; picked from cmu-train, held out of
the default's training, which has the rest of cmu-train, its salsa; the open model trained
on the whole of cmu-train and has seen them). Every clip is put
onto the model's skeleton (:mod:`rootmotion.features.rigs`), at its true frame rate and in
centimetres (its ``labels.csv``), estimated whole as ``rootmotion estimate`` does, and
scored on the paper's windows (256 frames at 60 fps, every 16).

Rows: the shipped estimate (the network fused with the stance foot, each step's share
given by its learned fusion, on flat ground, flights on the parabola under g, smoothed as
the body's jitter asks; a clip whose feet show contacts the network misses read as
unfamiliar content, below); the same without flight (``--no-flight``); the same with the
steps on a held foot smoothed like the rest (as shipped before they were kept: ``keep_held=False``); the same falling back on the
stance foot where the fusion is unsure (``--fallback``); the same for unfamiliar content
on every clip (``--unfamiliar``: contacts from the feet alone, a fusion that leans on the stance foot;
where the model has them) and on none (``--no-unfamiliar``); the fallback by each of its signals alone; the same
with the share from the contact rule's ramp instead (as shipped before the learned fusion); the same told
each set's floor, as the solver is; the same with its planted feet at the level the network
puts them (``--ground network``); the same with the stance foot held in 3D (``--ground stance``); the feet the estimate itself shows low and slow planted instead (the rule,
for a model without contact outputs); the network alone (no planting); the earlier default
(the rule and a fixed one-frame Gaussian, as shipped before the fusion); the stance-foot
solver (the kinematic baseline, told each set's floor: the median height of its lowest foot
point); the same solver at the model's floor instead (the training data's, in leg lengths:
told no more than the fused default is); and any other model given.
"""

from __future__ import annotations

import datetime
import os
import pathlib
from typing import Any

from ..datasets import WindowDataset, preprocess, resolve
from ..features.rigs import rig_of
from ..formats import atomic_write_text
from ..models.baselines import KinematicBaseline, model_floor
from .evaluate import contact_scores, evaluate, load_any

SETS = (
    ("Bandai-Namco val", "bandai-namco", "val"),
    ("Bandai-Namco test", "bandai-namco", "test"),
    ("HDM05 val (actor mm)", "hdm05", "val"),
    ("CMU 35-39 walks and runs", "cmu", "val"),
    ("CMU 94 and 135: Indian dance and karate (held out of the default)", "cmu-dance-fight", "val"),
)
# the learned fusion's fallback where it is unsure (rootmotion.estimation.fallback), by each signal alone
FALLBACKS = (("ensemble spread", ("spread",)), ("pivots", ("pivot",)), ("contacts near 0.5", ("near_half",)),
             ("steps that disagree", ("disagree",)))
COLUMNS = (("mse_cm2", "MSE (cm²)", ",.2f"), ("horizontal_error_cm", "horizontal (cm)", ".2f"),
           ("vertical_error_cm", "vertical (cm)", ".2f"), ("jitter_m_s3", "jitter on the clip's frames (m/s³)", ",.0f"),
           ("jitter_true_m_s3", "ground truth's", ",.0f"), ("foot_sliding_cm", "foot sliding (cm/frame)", ".3f"),
           ("foot_sliding_true_cm", "ground truth's", ".3f"))
# the estimates the generalisation issue compares, every measure per content
PER_CONTENT = ("fused, learned (default)", "for unfamiliar content (--unfamiliar)", "never as unfamiliar (--no-unfamiliar)", "network only", "stance-foot solver",
               "earlier default (rule, 1-frame Gaussian)")


def windows_for(files: list, estimator, progress: bool = False) -> WindowDataset:
    """The windows of ``files`` as ``estimator`` reads them, 16 frames apart: each clip put onto
    its rig (:func:`~rootmotion.features.rigs.rig_of`), as `rootmotion estimate` puts it, at its
    rate (two models may match another studio's joints differently)."""
    return WindowDataset(preprocess(files, estimator.fps, progress=progress, rig=rig_of(estimator)), estimator.window, 16)


def _reads_alike(one, other) -> bool:
    """Whether two estimators read a set's clips the same: one rig, rate and window, so that
    the windows prepared for one serve the other."""
    return rig_of(one) == rig_of(other) and one.fps == other.fps and one.window == other.window


def generalisation(model: str, others: dict[str, str] | None = None, sets=SETS, progress: bool = True) -> dict[str, Any]:
    """Results per set and row (see the module docstring): ``model`` and ``others``
    ({label: checkpoint}) are checkpoints or run folders."""
    estimator = load_any(model)
    compared = {label: load_any(path) for label, path in (others or {}).items()}
    results: dict[str, Any] = {}
    for name, data, split in sets:
        try:
            files = resolve(data, split)
        except (OSError, ValueError) as error:
            results[name] = {"missing": str(error)}
            continue
        windows = windows_for(files, estimator, progress)
        clips = windows.clips
        solver = KinematicBaseline.fit(clips, estimator.window)
        told = {"floor": solver.contact_height}
        rows = {
            "fused, learned (default)": evaluate(estimator, windows, whole_clips=True),
            "without flight (--no-flight)": evaluate(estimator, windows, whole_clips=True, flight=False),
            "smoothing the held steps like the rest (before)": evaluate(estimator, windows, whole_clips=True, keep_held=False),
            "falling back where unsure (--fallback)": evaluate(estimator, windows, whole_clips=True, fallback=True),
            **({"for unfamiliar content (--unfamiliar)": evaluate(estimator, windows, whole_clips=True, unfamiliar=True),
                "never as unfamiliar (--no-unfamiliar)": evaluate(estimator, windows, whole_clips=True, unfamiliar=False)}
               if getattr(estimator, "fuses_unfamiliar", False) else {}),
            **{f"falling back by {label} alone": evaluate(estimator, windows, whole_clips=True, fallback=signals)
               for label, signals in FALLBACKS},
            "fused by the contact rule (before the learned fusion)": evaluate(estimator, windows, whole_clips=True, blend=False),
            "fused, told the floor (as the solver)": evaluate(estimator, windows, whole_clips=True, **told),
            "fused, at the network's ground level": evaluate(estimator, windows, whole_clips=True, ground="network"),
            "fused, the stance foot held in 3D (--ground stance)": evaluate(estimator, windows, whole_clips=True, ground="stance"),
            "feet planted by the rule": evaluate(estimator, windows, whole_clips=True, contacts=False),
            "network only": evaluate(estimator, windows, whole_clips=True, plant=False),
            "earlier default (rule, 1-frame Gaussian)": evaluate(estimator, windows, whole_clips=True, contacts=False, smoothing=1.0),
            "stance-foot solver": evaluate(solver, windows, whole_clips=True),
            **({"stance-foot solver at the model's floor": evaluate(
                KinematicBaseline.fit(clips, estimator.window, model_floor(estimator, clips)), windows, whole_clips=True)}
               if estimator.floor_in_legs is not None else {}),
            **{label: evaluate(other, windows if _reads_alike(other, estimator) else windows_for(files, other, progress), whole_clips=True)
               for label, other in compared.items()},
        }
        results[name] = {"clips": len(clips), "windows": len(windows), "rows": rows, "contacts": contact_scores(estimator, windows),
                         "compared": list(compared)}
    return results


def format_report(results: dict[str, Any], command: str) -> str:
    lines = ["# Generalisation: every validation set, against the stance-foot solver", "",
             f"Made by `{command}` on {datetime.date.today().isoformat()}; see "
             "`src/rootmotion/evaluation/generalisation.py` for what each set and row is.", ""]
    for name, result in results.items():
        lines += [f"## {name}", ""]
        if "missing" in result:
            lines += [f"Not on this machine: {result['missing']}", ""]
            continue
        rows = result["rows"]
        contacts = result.get("contacts")
        lines.append(f"{result['clips']} clips, {result['windows']} windows." + (
            f" The model's contacts against the ground truth's: precision {contacts['contact_precision']:.3f}, "
            f"recall {contacts['contact_recall']:.3f}" + (
                f"; read from the feet alone (--unfamiliar): precision {contacts['feet_precision']:.3f}, recall {contacts['feet_recall']:.3f}"
                if "feet_precision" in contacts else "") + "." if contacts else ""))
        lines += ["", "| estimate | " + " | ".join(title for _, title, _ in COLUMNS) + " |",
                  "|---|" + "---:|" * len(COLUMNS)]
        for label, row in rows.items():
            cells = [format(row["overall"][key], spec) for key, _, spec in COLUMNS]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        contents = sorted({c for row in rows.values() for c in row["per_content"]})
        lines += ["", "MSE (cm²) per content:", "", "| content | windows | " + " | ".join(rows) + " |",
                  "|---|---:|" + "---:|" * len(rows)]
        for content in contents:
            windows = next(row["per_content"][content]["windows"] for row in rows.values() if content in row["per_content"])
            cells = [_cell(row["per_content"].get(content, {}).get("mse_cm2", float("nan"))) for row in rows.values()]
            lines.append(f"| {content} | {windows} | " + " | ".join(cells) + " |")
        detailed = (*(label for label in PER_CONTENT if label in rows), *result.get("compared", []))
        lines += ["", f"Every measure per content ({', '.join(detailed)}):", "",
                  "| content | estimate | " + " | ".join(title for _, title, _ in COLUMNS) + " |",
                  "|---|---|" + "---:|" * len(COLUMNS)]
        for content in contents:
            for label in detailed:  # rows every report has, and the models compared
                if content in rows[label]["per_content"]:
                    scores = rows[label]["per_content"][content]
                    cells = [_cell(scores[key]) if key == "mse_cm2" else format(scores[key], spec) for key, _, spec in COLUMNS]
                    lines.append(f"| {content} | {label} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def _cell(mse: float) -> str:
    """An MSE to 0.1 cm², or to three digits under 10 (a standing gesture's 0.0025 against 0.0069)."""
    return format(mse, ",.1f") if abs(mse) >= 10 else format(mse, ".3g")


def write_report(model: str, out: str | os.PathLike, others: dict[str, str] | None = None, command: str = "",
                 progress: bool = True, sets: list[str] | None = None) -> pathlib.Path:
    """The report of :func:`generalisation` written to ``out``; ``sets``: only the :data:`SETS`
    of these data (None: all)."""
    out = pathlib.Path(out)
    chosen = [s for s in SETS if sets is None or s[1] in sets]
    atomic_write_text(out, format_report(generalisation(model, others, chosen, progress=progress), command) + "\n")
    return out
