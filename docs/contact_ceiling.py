"""How far better contacts alone could take the default's fusion (docs/measurements.md, "What
contacts can and cannot give"): the default's whole-clip estimates, the first row of
``rootmotion generalisation``, with the learned fusion's stance share replaced by 1 wherever
the ground truth's stance point is planted (``planted``), and also by 0 wherever no foot point
of the truth is (``both``), or as it is (``none``); with the share of the steps where the truth's
stance point is planted, and the fusion's mean share there and elsewhere.

    python docs/contact_ceiling.py [none,planted,both [cmu-dance-fight,hdm05,cmu,bandai-namco]]
"""

import importlib
import sys

import numpy as np

from rootmotion.datasets import WindowDataset, preprocess, resolve
from rootmotion.evaluation.evaluate import evaluate, load_any
from rootmotion.features.contacts import foot_contacts
from rootmotion.features.rigs import rig_of

estimate = importlib.import_module("rootmotion.estimation.estimate")  # the package's `estimate` is the function
modes = sys.argv[1].split(",") if len(sys.argv) > 1 else ["none", "planted", "both"]
sets = sys.argv[2].split(",") if len(sys.argv) > 2 else ["cmu-dance-fight", "hdm05", "cmu", "bandai-namco"]
estimator = load_any("default")
stitched, learned = estimate.stitched_and_checked, estimate.learned_stance
for data in sets:
    clips = preprocess(resolve(data, "val"), estimator.fps, progress=False, rig=rig_of(estimator))
    windows = WindowDataset(clips, estimator.window, 16)
    for mode in modes:
        seen = {"clip": -1, "steps": []}

        def per_clip(*args, **kwargs):  # evaluate estimates the clips in order: note whose truth is next
            seen["clip"] += 1
            seen["truth"] = np.asarray(clips.clip(seen["clip"])[1], np.float64)
            return stitched(*args, **kwargs)

        def told(blend, passed, fps, fallback=False):
            stance, share = learned(blend, passed, fps, fallback)
            planted = foot_contacts((seen["truth"][:, None] + passed.feet)[None], fps, passed.leg)[0]  # (T-1, F)
            at_stance = planted[np.arange(len(stance)), stance]
            seen["steps"].append((at_stance.mean(), share[at_stance].sum(), at_stance.sum(), share[~at_stance].sum(), (~at_stance).sum()))
            if mode in ("planted", "both"):
                share = np.where(at_stance, 1.0, share)
            if mode == "both":
                share = np.where(planted.any(axis=1), share, 0.0)
            return stance, share

        estimate.stitched_and_checked, estimate.learned_stance = per_clip, told
        result = evaluate(estimator, windows, whole_clips=True)
        estimate.stitched_and_checked, estimate.learned_stance = stitched, learned
        overall, steps = result["overall"], np.array(seen["steps"])
        print(f"{data} {mode}: MSE {overall['mse_cm2']:.1f} cm², sliding {overall['foot_sliding_cm'] / overall['foot_sliding_true_cm']:.2f}x the truth's; "
              f"stance point planted in {steps[:, 0].mean():.0%} of steps, the fusion's share there {steps[:, 1].sum() / steps[:, 2].sum():.2f}, "
              f"elsewhere {steps[:, 3].sum() / max(steps[:, 4].sum(), 1):.2f}; " + ", ".join(f"{c} {v['mse_cm2']:.1f}" for c, v in result["per_content"].items()), flush=True)
