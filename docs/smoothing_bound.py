"""The automatic smoothing's bound, and how much more strongly it smooths the height, against
MSE, jitter and sliding on the validation sets (docs/measurements.md, "Jitter on the clip's
own frames"): the default model's whole-clip estimates, the first row of ``rootmotion
generalisation``, with ``ROOT_TO_BODY_JITTER`` and ``VERTICAL_STRENGTH`` set to each value given.

    python docs/smoothing_bound.py 0.8,0.85 [bandai-namco,hdm05,cmu [1,100 [val]]]
"""

import sys

from rootmotion.datasets import WindowDataset, preprocess, resolve
from rootmotion.estimation import stitch
from rootmotion.evaluation.evaluate import evaluate, load_any
from rootmotion.features.rigs import rig_of
from rootmotion.pretrained import DEFAULT_CHECKPOINT

bounds = [float(x) for x in sys.argv[1].split(",")]
sets = sys.argv[2].split(",") if len(sys.argv) > 2 else ["bandai-namco", "hdm05", "cmu"]
verticals = [float(x) for x in sys.argv[3].split(",")] if len(sys.argv) > 3 else [stitch.VERTICAL_STRENGTH]
split = sys.argv[4] if len(sys.argv) > 4 else "val"
estimator = load_any(str(DEFAULT_CHECKPOINT))
for data in sets:
    windows = WindowDataset(preprocess(resolve(data, split), estimator.fps, progress=False, rig=rig_of(estimator)), estimator.window, 16)
    for vertical in verticals:
        for bound in bounds:
            stitch.ROOT_TO_BODY_JITTER, stitch.VERTICAL_STRENGTH = bound, vertical
            r = evaluate(estimator, windows, whole_clips=True)["overall"]
            print(f"{data} {split} bound {bound}, height x{vertical:g}: MSE {r['mse_cm2']:.3f} cm², jitter {r['jitter_m_s3']:.1f} against "
                  f"{r['jitter_true_m_s3']:.1f} m/s³ ({r['jitter_m_s3'] / r['jitter_true_m_s3']:.3f}), sliding {r['foot_sliding_cm']:.4f} against "
                  f"{r['foot_sliding_true_cm']:.4f} cm/frame ({r['foot_sliding_cm'] / r['foot_sliding_true_cm']:.3f})", flush=True)
