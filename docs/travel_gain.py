"""How much further a model's whole-clip estimate should travel (docs/measurements.md, "The
open model's travel"): each window's horizontal error (the model's windows, half a window
apart, relative to each window's first frame; cm², the window's mean) with the estimate's
horizontal path scaled by a gain, per content, for gains 0.9 to 1.4.

    python docs/travel_gain.py MODEL SET[,SET...] [CLIPS]

CLIPS: at most this many validation clips of each set, evenly spread (Bandai-Namco has 286).
"""

import sys

import numpy as np

from rootmotion.datasets import preprocess, resolve
from rootmotion.estimation import stitched_trajectory
from rootmotion.evaluation.evaluate import load_any
from rootmotion.features.rigs import rig_of

model, sets = sys.argv[1], sys.argv[2].split(",")
most = int(sys.argv[3]) if len(sys.argv) > 3 else 10**6
estimator = load_any(model)
window = estimator.window
gains = np.array([0.9, 1.0, 1.1, 1.2, 1.3, 1.4])
print("| set | content | windows | " + " | ".join(f"gain {g:g}" for g in gains) + " |")
print("|---|---|---:|" + "---:|" * len(gains))
for data in sets:
    files = resolve(data, "val")
    files = files[:: max(len(files) // most, 1)][:most]
    clips = preprocess(files, estimator.fps, progress=False, rig=rig_of(estimator))
    errors: dict[str, list] = {}
    for clip in range(len(clips)):
        features, truth = clips.clip(clip)
        path = stitched_trajectory(features, estimator, clip_fps=float(clips.native_fps[clip]))
        for start in range(0, max(len(truth) - window, 0) + 1, window // 2):
            true = truth[start:start + window, [0, 2]] - truth[start, [0, 2]]
            ours = path[start:start + window, [0, 2]] - path[start, [0, 2]]
            errors.setdefault(clips.contents[clip], []).append([((g * ours - true) ** 2).sum(-1).mean() for g in gains])
    rows = {"all": np.concatenate([np.array(e) for e in errors.values()]), **{c: np.array(e) for c, e in sorted(errors.items())}}
    for content, table in rows.items():
        print(f"| {data} | {content} | {len(table)} | " + " | ".join(f"{m:,.1f}" for m in table.mean(axis=0)) + " |")
