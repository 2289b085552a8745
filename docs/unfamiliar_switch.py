"""Where a clip should be read as unfamiliar content (docs/measurements.md, "Unfamiliar by
the clip"): each validation clip estimated whole with the network's contacts and with the
contacts from the feet alone (``--no-unfamiliar``, ``--unfamiliar``), then for each
threshold on the share of its frames and foot points that the feet say are down and the
network says not, the set's whole-clip window MSE (cm²) of choosing by it.

    python docs/unfamiliar_switch.py MODEL SET[,SET...]
"""

import sys

import numpy as np

from rootmotion.datasets import resolve
from rootmotion.estimation import stitched_trajectory
from rootmotion.estimation.estimate import network_pass
from rootmotion.estimation.fallback import missed_share
from rootmotion.estimation.options import EstimateOptions
from rootmotion.evaluation.evaluate import load_any
from rootmotion.evaluation.generalisation import windows_for
from rootmotion.features.paper import window_targets

model, sets = sys.argv[1], sys.argv[2].split(",")
estimator = load_any(model)
thresholds = [0.04, 0.06, 0.08, 0.10, 0.12]
print("| set | never | always | " + " | ".join(f"{t:g}" for t in thresholds) + " |")
print("|---|---:|---:|" + "---:|" * len(thresholds))
for data in sets:
    windows = windows_for(resolve(data, "val"), estimator)
    missed, errors = [], {False: [], True: []}
    for clip in range(len(windows.clips)):
        features, truth = windows.clips.clip(clip)
        passed = network_pass(features, estimator, EstimateOptions(unfamiliar=False), with_leg=True)
        feet = estimator.foot_contacts.probabilities(passed.feet, passed.leg, estimator.fps)
        missed.append(missed_share(passed.contacts, feet))
        starts = windows.index[windows.index[:, 0] == clip, 1]
        for unfamiliar in (False, True):
            path = stitched_trajectory(features, estimator, unfamiliar=unfamiliar, clip_fps=float(windows.clips.native_fps[clip]))
            errors[unfamiliar].append([float(((window_targets(path[s:s + windows.length]) - window_targets(truth[s:s + windows.length])) ** 2).mean())
                                       for s in starts])
    chosen = lambda pick: np.concatenate([errors[pick(c)][c] for c in range(len(missed))]).mean()
    cells = [f"{chosen(lambda c: False):.2f}", f"{chosen(lambda c: True):.2f}"]
    cells += [f"{chosen(lambda c, t=t: missed[c] > t):.2f} ({sum(m > t for m in missed)}/{len(missed)})" for t in thresholds]
    print(f"| {data} | " + " | ".join(cells) + " |", flush=True)
