"""The automatic smoothing's bound, how much more strongly it smooths the height, and its
strongest strength, against MSE, jitter and sliding on the validation sets (docs/measurements.md,
"Jitter on the frames both have"): the default model's whole-clip estimates, the first row of
``rootmotion generalisation``, with ``ROOT_TO_BODY_JITTER`` (at every rate), ``VERTICAL_STRENGTH`` and the top of
``STRENGTH_RANGE`` set to each value given. A set is a data spec or a folder of clips.

    python docs/smoothing_bound.py 1.8,2.0 [bandai-namco,hdm05,cmu [1,100 [val [3,10]]]]
"""

import itertools
import sys

from rootmotion.datasets import WindowDataset, has_splits, preprocess, resolve
from rootmotion.estimation import stitch
from rootmotion.evaluation.evaluate import evaluate, load_any
from rootmotion.features.rigs import rig_of
from rootmotion.pretrained import DEFAULT_CHECKPOINT

bounds = [float(x) for x in sys.argv[1].split(",")]
sets = sys.argv[2].split(",") if len(sys.argv) > 2 else ["bandai-namco", "hdm05", "cmu"]
verticals = [float(x) for x in sys.argv[3].split(",")] if len(sys.argv) > 3 else [stitch.VERTICAL_STRENGTH]
split = sys.argv[4] if len(sys.argv) > 4 else "val"
caps = [float(x) for x in sys.argv[5].split(",")] if len(sys.argv) > 5 else [stitch.STRENGTH_RANGE[1]]
estimator = load_any(str(DEFAULT_CHECKPOINT))
for data in sets:
    files = resolve(data, split) if has_splits(data) else resolve(data)
    windows = WindowDataset(preprocess(files, estimator.fps, progress=False, rig=rig_of(estimator)), estimator.window, 16)
    for vertical, bound, cap in itertools.product(verticals, bounds, caps):
        stitch.VERTICAL_STRENGTH, stitch.STRENGTH_RANGE = vertical, (stitch.STRENGTH_RANGE[0], cap)
        stitch.ROOT_TO_BODY_JITTER = dict.fromkeys(stitch.ROOT_TO_BODY_JITTER, bound)  # at every rate: each set has one
        r = evaluate(estimator, windows, whole_clips=True)["overall"]
        print(f"{data} {split} bound {bound}, height x{vertical:g}, strength up to {cap:g}: MSE {r['mse_cm2']:.3f} cm², jitter {r['jitter_m_s3']:.1f} against "
              f"{r['jitter_true_m_s3']:.1f} m/s³ ({r['jitter_m_s3'] / r['jitter_true_m_s3']:.3f}), sliding {r['foot_sliding_cm']:.4f} against "
              f"{r['foot_sliding_true_cm']:.4f} cm/frame ({r['foot_sliding_cm'] / r['foot_sliding_true_cm']:.3f})", flush=True)
