"""The automatic smoothing's bound against MSE, jitter and sliding on the validation sets
(docs/measurements.md, "Jitter on the clip's own frames"): the default model's whole-clip
estimates, the first row of ``rootmotion generalisation``, with ``ROOT_TO_BODY_JITTER`` set
to each bound given.

    python docs/smoothing_bound.py 0.62,0.87 [bandai-namco,hdm05,cmu]
"""

import sys

from rootmotion.datasets import WindowDataset, preprocess, resolve
from rootmotion.estimation import stitch
from rootmotion.evaluation.evaluate import evaluate, load_any
from rootmotion.features.rigs import rig_of
from rootmotion.pretrained import DEFAULT_CHECKPOINT

bounds = [float(x) for x in sys.argv[1].split(",")]
sets = sys.argv[2].split(",") if len(sys.argv) > 2 else ["bandai-namco", "hdm05", "cmu"]
estimator = load_any(str(DEFAULT_CHECKPOINT))
for data in sets:
    windows = WindowDataset(preprocess(resolve(data, "val"), estimator.fps, progress=False, rig=rig_of(estimator)), estimator.window, 16)
    for bound in bounds:
        stitch.ROOT_TO_BODY_JITTER = bound
        r = evaluate(estimator, windows, whole_clips=True)["overall"]
        print(f"{data} {bound}: MSE {r['mse_cm2']:.3f} cm², jitter {r['jitter_m_s3']:.1f} against {r['jitter_true_m_s3']:.1f} m/s³ "
              f"({r['jitter_m_s3'] / r['jitter_true_m_s3']:.3f}), sliding {r['foot_sliding_cm']:.4f} against "
              f"{r['foot_sliding_true_cm']:.4f} cm/frame ({r['foot_sliding_cm'] / r['foot_sliding_true_cm']:.3f})", flush=True)
