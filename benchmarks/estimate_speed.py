"""End-to-end estimate speed on one long clip: BVH in, root estimated, BVH out.

Builds a clip of ``--minutes`` of 60 fps motion by concatenating Bandai-Namco clips
(resampled to 60 fps; untimed, written once to a temporary .bvh), then times, each in a
fresh process so that peak memory is the run's own:

- ``file``: ``rootmotion.estimation.estimate_file``, what ``rootmotion estimate`` runs:
  the BVH streamed a block of frames at a time, the output written in a second pass;
- ``memory``: the Python API on the whole clip: ``rootmotion.load``, ``rootmotion.estimate``
  (resampling, features, windows, model, stitching), ``Motion.save``;
- ``model``: the network alone on the same windows (frames of the clip per second), in
  the arithmetic ``estimate`` uses on this machine;
- ``numpy``: the same file read and written with numpy alone, the I/O floor: the MOTION
  block parsed by ``np.fromstring`` and written back by ``np.savetxt`` after the header.

Run for two lengths (``--minutes`` and a quarter of it) to show how time and peak memory
grow with the clip's length. Several ``--model`` values run one after the other on the same
clips, so that their ratio, not their absolute numbers, is what this noisy machine tells.

    PYTHONPATH=src python3 benchmarks/estimate_speed.py --model default [OTHER...] [--minutes 60] [--hop 192]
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
import warnings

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


def peak_memory_mb() -> float:
    """This process's peak resident memory. VmHWM, not getrusage's ru_maxrss: Linux carries
    ru_maxrss over from the parent through fork and exec, so a child of a process that
    built a large clip would report the parent's peak."""
    try:
        with open("/proc/self/status") as status:
            return next(int(line.split()[1]) for line in status if line.startswith("VmHWM")) / 1024
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def timed_run(mode: str, path: str, model: str, out: str, hop: int | None = None) -> dict:
    import torch

    import rootmotion
    from rootmotion.estimation import estimate_file, resolve_estimator
    from rootmotion.estimation.estimate import native_bfloat16, network_for
    from rootmotion.estimation.stitch import batches_of_windows, default_hop
    from rootmotion.features import motion_features
    from rootmotion.kinematics import resample

    estimator = resolve_estimator(model)
    times: dict = {}
    started = time.perf_counter()
    if mode == "file":
        estimate_file(path, out, estimator, hop=hop)
        times["total_s"] = time.perf_counter() - started
    elif mode == "memory":
        motion = rootmotion.load(path)
        times["read_s"] = time.perf_counter() - started
        estimated = rootmotion.estimate(motion, estimator, hop=hop)
        times["estimate_s"] = time.perf_counter() - started - times["read_s"]
        estimated.save(out)
        times["total_s"] = time.perf_counter() - started
        times["write_s"] = times["total_s"] - times["read_s"] - times["estimate_s"]
    elif mode == "numpy":
        with open(path, "rb") as file:
            data = file.read()
        head = data.index(b"\n", data.index(b"Frame Time")) + 1
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # np.fromstring's text mode: the yardstick
            values = np.fromstring(data[head:], dtype=np.float64, sep=" ")
        values = values.reshape(-1, len(data[head : data.index(b"\n", head)].split()))
        times["read_s"] = time.perf_counter() - started
        with open(out, "wb") as file:
            file.write(data[:head])
            np.savetxt(file, values, fmt="%.6f")
        times["total_s"] = time.perf_counter() - started
        times["write_s"] = times["total_s"] - times["read_s"]
    times["peak_rss_mb"] = peak_memory_mb()
    if mode == "model":
        motion = rootmotion.load(path)
        features, _ = motion_features(resample(motion, estimator.fps))
        network = network_for(estimator)  # in the arithmetic estimate uses here
        started = time.perf_counter()
        with torch.inference_mode():
            for _, windows, masks in batches_of_windows(features, estimator.window, hop or default_hop(estimator.window), 64):
                network(torch.from_numpy(windows.astype(np.float32)), torch.from_numpy(masks))
        times.update(model_frames_per_s=motion.num_frames / (time.perf_counter() - started),
                     precision="bfloat16" if native_bfloat16() else "float32")
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True, nargs="+", help="checkpoints or run folders (or default); several are run side by side")
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--hop", type=int, help="frames between window starts (default: the estimator's default)")
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(timed_run(args.child[0], args.child[1], args.model[0], args.child[2], args.hop)))
        return
    rows = []
    hop = ["--hop", str(args.hop)] if args.hop else []
    with tempfile.TemporaryDirectory() as folder:
        for minutes in (args.minutes / 4, args.minutes):
            clip = os.path.join(folder, f"long-{minutes:g}.bvh")
            frames = build_clip(minutes, clip)
            for model in args.model:
                row = {"minutes": minutes, "frames": frames, "model": model}
                for mode in ("file", "memory", "model", "numpy"):
                    result = subprocess.run([sys.executable, __file__, "--model", model, *hop, "--child", mode, clip, clip + ".out.bvh"],
                                            capture_output=True, text=True, check=True)
                    row[mode] = json.loads(result.stdout.strip().splitlines()[-1])
                rows.append(row)
                file, memory, network = row["file"], row["memory"], row["model"]
                print(f"{model}, {minutes:g} min ({frames} frames at 60 fps): estimate file to file {file['total_s']:.2f} s, peak memory {file['peak_rss_mb']:,.0f} MB; "
                      f"in memory {memory['total_s']:.2f} s (read {memory['read_s']:.2f}, estimate {memory['estimate_s']:.2f}, write {memory['write_s']:.2f}), "
                      f"peak {memory['peak_rss_mb']:,.0f} MB; model alone {network['model_frames_per_s']:,.0f} frames/s ({network['precision']}); "
                      f"numpy alone read {row['numpy']['read_s']:.2f} + write {row['numpy']['write_s']:.2f} s", flush=True)
    print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
