"""Why jitter is taken on the frames that the clip and the model both have (docs/measurements.md,
"Jitter on the frames both have"): each validation set's ground truth at the model's 60 fps,
brought back onto the clip's own frames as an estimate is, against the truth itself, on every
frame of the clip (the measure before) and every ``jitter_step``-th (the measure now).

    python docs/jitter_ceiling.py [hdm05,cmu,cmu-dance-fight,bandai-namco]
"""

import sys

import numpy as np

from rootmotion.datasets import WindowDataset, preprocess, resolve
from rootmotion.estimation.estimate import on_clip_frames
from rootmotion.evaluation.metrics import jitter_step, native_jitter, native_span

sets = sys.argv[1].split(",") if len(sys.argv) > 1 else ["hdm05", "cmu", "cmu-dance-fight", "bandai-namco"]
for data in sets:
    clips = preprocess(resolve(data, "val"), 60.0, progress=False)
    windows = WindowDataset(clips, 256, 16)
    through = [on_clip_frames(clips.clip(c)[1].astype(np.float64), clips.fps, float(clips.native_fps[c]), len(clips.native_roots(c)))
               for c in range(len(clips))]
    scores, lengths = {"every frame": [], "frames both have": []}, clips.lengths()
    for item in range(len(windows)):
        clip, start = (int(v) for v in windows.index[item])
        native_fps = float(clips.native_fps[clip])
        span = native_span(start, min(windows.length, int(lengths[clip]) - start), clips.fps, native_fps)  # its valid frames
        truth = clips.native_roots(clip)[span].astype(np.float64)
        for label, step in (("every frame", 1), ("frames both have", jitter_step(native_fps, clips.fps))):
            scores[label].append((native_jitter(through[clip][span], native_fps, step), native_jitter(truth, native_fps, step)))
    line = [f"{data} val, {len(windows)} windows at {sorted(set(clips.native_fps.tolist()))} fps:"]
    for label, pairs in scores.items():
        made, true = np.nanmean(np.array(pairs), axis=0)
        line.append(f"{label}: the truth through 60 fps {made:,.0f} against its own {true:,.0f} m/s³ ({made / true:.2f}x);")
    print(" ".join(line), flush=True)
