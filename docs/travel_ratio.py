"""How far a model's estimate travels against the capture's own, per walk and run clip
(docs/measurements.md, "The open model: how it was trained and how it measures"): the
horizontal path length, sampled every half second, of the whole-clip estimate over the
ground truth's, for the network alone, the fused estimate and the stance-foot solver; the
median and the 10th and 90th percentiles over each content's clips.

    python docs/travel_ratio.py [open [bandai-namco [val]]]
"""

import sys

import numpy as np

from rootmotion.datasets import preprocess, resolve
from rootmotion.estimation import EstimateOptions, stitched_trajectory
from rootmotion.evaluation.evaluate import load_any
from rootmotion.features.rigs import rig_of
from rootmotion.models.baselines import KinematicBaseline

model, data, split = (sys.argv[1:] + ["open", "bandai-namco", "val"][len(sys.argv) - 1:])[:3]
estimator = load_any(model)
clips = preprocess(resolve(data, split), estimator.fps, progress=False, rig=rig_of(estimator))
solver = KinematicBaseline.fit(clips, estimator.window)
estimates = {"network only": (estimator, EstimateOptions(plant=False, flight=False)),
             "fused": (estimator, EstimateOptions()), "stance-foot solver": (solver, EstimateOptions())}
step = int(round(estimator.fps / 2))


def travel(roots: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(roots[::step, [0, 2]], axis=0), axis=1).sum())


ratios: dict[tuple[str, str], list[float]] = {}
for clip in range(len(clips)):
    if clips.contents[clip] not in ("walk", "run"):
        continue
    features, truth = clips.clip(clip)
    for label, (candidate, options) in estimates.items():
        path = stitched_trajectory(features, candidate, options, float(clips.native_fps[clip]))
        ratios.setdefault((clips.contents[clip], label), []).append(travel(path) / travel(truth))
for (content, label), values in sorted(ratios.items()):
    low, median, high = np.percentile(values, [10, 50, 90])
    print(f"{data} {split} {content} ({len(values)} clips), {label}: {median:.3f} ({low:.3f}-{high:.3f})")
