"""End-to-end estimate speed on one long clip: BVH in, root estimated, BVH out.

Builds a clip of ``--minutes`` of 60 fps motion by concatenating Bandai-Namco clips
(resampled to 60 fps; untimed, written once to a temporary .bvh), then times, in a fresh
process per run so that peak memory is the run's own:

- ``read``: ``rootmotion.load`` of the long BVH;
- ``estimate``: ``rootmotion.estimate`` (resampling, features, windows, model, stitching);
- ``model``: the network alone on the same windows (frames of the clip per second);
- ``write``: ``Motion.save`` to BVH.

Run for two lengths (``--minutes`` and a quarter of it) to show how time and peak memory
grow with the clip's length.

    PYTHONPATH=src python3 benchmarks/estimate_speed.py --model default [--minutes 60] [--hop 192]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np


def build_clip(minutes: float, out: str) -> int:
    import rootmotion
    from rootmotion.datasets import find_bandai, resolve
    from rootmotion.kinematics import resample

    files = resolve(None, "train") if find_bandai() else []
    if not files:
        raise SystemExit("needs the Bandai-Namco data ($ROOTMOTION_BANDAI)")
    wanted = int(minutes * 60 * 60)
    rotations, roots, total, first = [], [], 0, None
    for path in files:
        motion = resample(rootmotion.load(path), 60.0)
        first = first or motion
        offset = (roots[-1][-1] - motion.root_positions[0]) * [1, 0, 1] if roots else 0.0
        rotations.append(motion.rotations)
        roots.append(motion.root_positions + offset)
        total += motion.num_frames
        if total >= wanted:
            break
    long = first.replace(
        rotations=np.concatenate(rotations)[:wanted], root_positions=np.concatenate(roots)[:wanted],
        offsets=first.offsets if first.offsets.ndim == 2 else first.offsets[0], source=None,
    )
    long.save(out)
    return long.num_frames


def timed_run(path: str, model: str, out: str, hop: int | None = None) -> dict:
    import torch

    import rootmotion
    from rootmotion.estimation import resolve_estimator
    from rootmotion.estimation.stitch import batches_of_windows, default_hop
    from rootmotion.features import motion_features
    from rootmotion.kinematics import resample

    estimator = resolve_estimator(model)
    times = {}
    started = time.perf_counter()
    motion = rootmotion.load(path)
    times["read_s"] = time.perf_counter() - started
    started = time.perf_counter()
    estimated = rootmotion.estimate(motion, estimator, hop=hop)
    times["estimate_s"] = time.perf_counter() - started
    started = time.perf_counter()
    estimated.save(out)
    times["write_s"] = time.perf_counter() - started
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # read, estimate, write: before the model-alone part
    features, _ = motion_features(resample(motion, estimator.fps))
    started = time.perf_counter()
    with torch.inference_mode():
        for _, windows, masks in batches_of_windows(features, estimator.window, hop or default_hop(estimator.window), 64):
            estimator(torch.from_numpy(windows.astype(np.float32)), torch.from_numpy(masks))
    model_s = time.perf_counter() - started
    times.update(frames=motion.num_frames, model_frames_per_s=motion.num_frames / model_s,
                 total_s=times["read_s"] + times["estimate_s"] + times["write_s"],
                 peak_rss_mb=peak_mb, motion_mb=(motion.rotations.nbytes + motion.root_positions.nbytes) / 2**20)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True, help="checkpoint or run folder (or default)")
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--hop", type=int, help="frames between window starts (default: the estimator's default)")
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(timed_run(args.child[0], args.model, args.child[1], args.hop)))
        return
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for minutes in (args.minutes / 4, args.minutes):
            clip = os.path.join(folder, f"long-{minutes:g}.bvh")
            frames = build_clip(minutes, clip)
            result = subprocess.run([sys.executable, __file__, "--model", args.model, *(["--hop", str(args.hop)] if args.hop else []), "--child", clip, clip + ".out.bvh"],
                                    capture_output=True, text=True, check=True)
            row = json.loads(result.stdout.strip().splitlines()[-1])
            row["minutes"] = minutes
            rows.append(row)
            print(f"{minutes:g} min ({frames} frames at 60 fps): read {row['read_s']:.2f} s, estimate {row['estimate_s']:.2f} s, "
                  f"write {row['write_s']:.2f} s, total {row['total_s']:.2f} s; model alone {row['model_frames_per_s']:,.0f} frames/s; "
                  f"peak memory {row['peak_rss_mb']:,.0f} MB (the clip's own rotations: {row['motion_mb']:,.0f} MB)", flush=True)
    print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
