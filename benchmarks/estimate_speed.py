"""End-to-end estimate speed on long clips, as ratios measured side by side in one run.

Builds a clip of ``--minutes`` of 60 fps motion (and one of a quarter of it) by
concatenating Bandai-Namco clips (resampled to 60 fps; untimed, written once to a
temporary .bvh), then times, each in a fresh process so that peak memory is the run's own:

- ``file``: ``rootmotion.estimation.estimate_file``, what ``rootmotion estimate`` runs:
  the BVH streamed a block of frames at a time, the output written in a second pass;
- ``memory``: the Python API on the whole clip, ``rootmotion.load``, ``rootmotion.estimate``,
  ``Motion.save``, with each stage's own time (read, resample, features, network, fusion,
  smoothing, checks, placement, write): the estimate's own functions wrapped by a clock;
- ``numpy``: the same file read and written with numpy alone, the I/O floor: the MOTION
  block parsed by ``np.fromstring`` and written back by ``np.savetxt`` after the header;
- ``network`` (the shorter clip): the network path, windows to stitched roots
  (:func:`rootmotion.estimation.estimate.network_pass` on the clip's features), as issue 30
  found it (:data:`BEFORE`: half-window hop, 64 windows a call, float32) against the
  estimate's defaults on this machine, alternately, best of ``--repeat``;
- start-up: ``rootmotion --help``, ``inspect``, ``in-place`` and ``estimate`` of one
  Bandai-Namco clip, each a whole command in a subprocess (Python's and the imports'
  start-up included), median of ``--repeat``.

It ends with the ratios that issue 30 asks for. ``--threads`` sets torch's threads in
every child (default: torch's own).

    PYTHONPATH=src python3 benchmarks/estimate_speed.py [--model default] [--minutes 60] [--threads N]
"""

from __future__ import annotations

import argparse
import functools
import importlib
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from collections import defaultdict

import numpy as np

BEFORE = {"hop": 128, "batch_size": 64, "precision": "float32"}  # the network path as issue 30 found it (window 256)
# stage: the functions of rootmotion.estimation.estimate whose own time (less the stages they call) is the stage's
STAGES = {
    "resample": ["resample"],
    "network": ["network_pass"],
    "fusion": ["learned_stance", "stance_confidence", "plant_on_contacts", "plant_feet"],
    "smoothing": ["smooth_like_body", "smooth_trajectory"],
    "checks": ["_implausible", "stand_on_floor"],
    "placement": ["on_clip_frames", "root_track", "place_root"],
}
SHOWN = ("read", "resample", "features", "network", "fusion", "smoothing", "checks", "placement", "write", "other")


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


class StageClock:
    """Seconds spent in each stage, each call's own (the time of the stages it calls goes to
    those), from the functions :meth:`wrap` put a timer around."""

    def __init__(self):
        self.spent: dict[str, float] = defaultdict(float)
        self.running: list[list] = []  # [stage, since] of the calls under way, innermost last

    def wrap(self, stage: str, function):
        @functools.wraps(function)
        def timed(*args, **kwargs):
            now = time.perf_counter()
            if self.running:
                self.spent[self.running[-1][0]] += now - self.running[-1][1]
            self.running.append([stage, now])
            try:
                return function(*args, **kwargs)
            finally:
                end = time.perf_counter()
                self.spent[stage] += end - self.running.pop()[1]
                if self.running:
                    self.running[-1][1] = end
        return timed

    def install(self) -> list[str]:
        """The clock around the estimate's stages (:data:`STAGES`; the features through
        :func:`feature_function`'s computation and the parts the network pass records);
        the names it did not find."""
        module = importlib.import_module("rootmotion.estimation.estimate")  # the package's `estimate` is the function

        missing = []
        for stage, names in STAGES.items():
            for name in names:
                if hasattr(module, name):
                    setattr(module, name, self.wrap(stage, getattr(module, name)))
                else:
                    missing.append(name)
        features = module.feature_function

        def timed_features(*args, **kwargs):
            compute, joint = features(*args, **kwargs)
            return self.wrap("features", compute), joint

        module.feature_function = timed_features
        if hasattr(module, "_Recorded"):
            module._Recorded.__getitem__ = self.wrap("features", module._Recorded.__getitem__)
        return missing


def numpy_copy(path: str, out: str) -> dict:
    started = time.perf_counter()
    with open(path, "rb") as file:
        data = file.read()
    head = data.index(b"\n", data.index(b"Frame Time")) + 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # np.fromstring's text mode: the yardstick
        values = np.fromstring(data[head:], dtype=np.float64, sep=" ")
    values = values.reshape(-1, len(data[head : data.index(b"\n", head)].split()))
    read = time.perf_counter() - started
    with open(out, "wb") as file:
        file.write(data[:head])
        np.savetxt(file, values, fmt="%.6f")
    total = time.perf_counter() - started
    return {"read_s": read, "write_s": total - read, "total_s": total}


def network_paths(path: str, estimator, repeat: int) -> dict:
    """The network path (windows to stitched roots) of :data:`BEFORE` and of the defaults,
    alternately on the same features, best of ``repeat``; and how far apart their roots are."""
    import rootmotion
    from rootmotion.estimation.estimate import ClipFeatures, network_for, network_pass
    from rootmotion.estimation.options import EstimateOptions
    from rootmotion.estimation.stitch import default_hop

    features = ClipFeatures(rootmotion.load(path), estimator)
    features = np.asarray(features[0 : len(features)])
    chosen = EstimateOptions()
    paths = {"before": EstimateOptions(**BEFORE), "chosen": chosen}
    seconds: dict[str, list[float]] = defaultdict(list)
    roots = {}
    for _ in range(repeat):
        for name, options in paths.items():
            started = time.perf_counter()
            roots[name] = network_pass(features, estimator, options).roots
            seconds[name].append(time.perf_counter() - started)
    network = network_for(estimator, chosen.precision)
    precision = str(next(network.model.parameters()).dtype).replace("torch.", "") if hasattr(network, "model") else "-"
    return {"before_s": min(seconds["before"]), "chosen_s": min(seconds["chosen"]), "frames": len(features),
            "chosen": {"hop": chosen.hop or default_hop(estimator.window), "batch_size": chosen.batch_size, "precision": precision},
            "second_travel_rms_difference_cm": _second_travel_difference(roots["before"], roots["chosen"], estimator.fps)}


def _second_travel_difference(before: np.ndarray, after: np.ndarray, fps: float) -> float:
    """RMS (cm) of the difference between two paths' travel in each second: a path's small
    differences at the seams add up over a long clip, so where it ends is no measure."""
    every = max(int(round(fps)), 1)
    return float(np.sqrt(np.mean(np.sum((np.diff(before[::every], axis=0) - np.diff(after[::every], axis=0)) ** 2, axis=-1))))


def timed_run(mode: str, path: str, model: str, out: str, repeat: int) -> dict:
    import rootmotion
    from rootmotion.estimation import estimate_file, resolve_estimator

    if mode == "numpy":
        return {**numpy_copy(path, out), "peak_rss_mb": peak_memory_mb()}
    estimator = resolve_estimator(model)
    if mode == "network":
        return network_paths(path, estimator, repeat)
    times: dict = {}
    started = time.perf_counter()
    if mode == "file":
        estimate_file(path, out, estimator)
        times["total_s"] = time.perf_counter() - started
    elif mode == "memory":
        clock = StageClock()
        times["not_timed"] = clock.install()
        read = clock.wrap("read", rootmotion.load)
        motion = read(path)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the plausibility checks' warnings about the joined clips
            estimated = clock.wrap("estimate", rootmotion.estimate)(motion, estimator)
        clock.wrap("write", estimated.save)(out)
        times["total_s"] = time.perf_counter() - started
        times["stages_s"] = dict(clock.spent)
        times["stages_s"]["other"] = times["stages_s"].pop("estimate", 0.0)  # the estimate's own, outside the stages
    times["peak_rss_mb"] = peak_memory_mb()
    return times


def command_times(clip: str, folder: str, repeat: int) -> dict:
    """Wall time of whole ``rootmotion`` commands on ``clip``, median of ``repeat``."""
    commands = {
        "--help": ["--help"],
        "inspect": ["inspect", clip],
        "in-place": ["in-place", clip, "-o", os.path.join(folder, "inplace.bvh"), "--overwrite", "--quiet"],
        "estimate": ["estimate", clip, "-o", os.path.join(folder, "estimated.bvh"), "--overwrite", "--quiet"],
    }
    seconds = {}
    for name, arguments in commands.items():
        runs = []
        for _ in range(repeat):
            started = time.perf_counter()
            subprocess.run([sys.executable, "-m", "rootmotion", *arguments], check=True, capture_output=True)
            runs.append(time.perf_counter() - started)
        seconds[name] = statistics.median(runs)
    for module in ("numpy", "torch"):  # what Python and an import cost here, beside the commands
        started = time.perf_counter()
        subprocess.run([sys.executable, "-c", f"import {module}"], check=True)
        seconds[f"python -c 'import {module}'"] = time.perf_counter() - started
    return seconds


def shares(stages: dict[str, float]) -> str:
    total = sum(stages.values())
    return ", ".join(f"{name} {stages[name] / total:.0%}" for name in SHOWN if name in stages)


def child(mode: str, clip: str, out: str, args) -> dict:
    threads = ["--threads", str(args.threads)] if args.threads else []
    result = subprocess.run([sys.executable, __file__, "--model", args.model, "--repeat", str(args.repeat), *threads,
                             "--child", mode, clip, out], capture_output=True, text=True)
    if result.returncode:
        raise SystemExit(f"{mode} on {clip} failed:\n{result.stderr[-2000:]}")
    return json.loads(result.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="default", help="checkpoint, run folder or shipped model (default: default)")
    parser.add_argument("--minutes", type=float, default=60.0, help="the longer clip (the shorter: a quarter of it)")
    parser.add_argument("--repeat", type=int, default=3, help="runs of the network paths and of each command")
    parser.add_argument("--threads", type=int, help="torch's threads in every child")
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        if args.threads:
            import torch

            torch.set_num_threads(args.threads)
        print(json.dumps(timed_run(args.child[0], args.child[1], args.model, args.child[2], args.repeat)))
        return
    from rootmotion.datasets import find_bandai, resolve

    rows = {}
    with tempfile.TemporaryDirectory() as folder:
        for minutes in (args.minutes / 4, args.minutes):
            clip = os.path.join(folder, f"long-{minutes:g}.bvh")
            row = rows[minutes] = {"frames": build_clip(minutes, clip)}
            for mode in ("file", "memory", "numpy") + (("network",) if minutes != args.minutes else ()):
                row[mode] = child(mode, clip, clip + f".{mode}.bvh", args)
            file, memory, numpy = row["file"], row["memory"], row["numpy"]
            print(f"{minutes:g} min ({row['frames']:,} frames at 60 fps): file to file {file['total_s']:.2f} s, peak {file['peak_rss_mb']:,.0f} MB; "
                  f"numpy read {numpy['read_s']:.2f} + write {numpy['write_s']:.2f} s; in memory {memory['total_s']:.2f} s, "
                  f"peak {memory['peak_rss_mb']:,.0f} MB, stages: {shares(memory['stages_s'])}", flush=True)
            if memory["not_timed"]:
                print(f"  (not found, so not timed: {', '.join(memory['not_timed'])})")
        short = (find_bandai() and resolve(None, "val")) or []
        rows["commands"] = command_times(str(short[0]), folder, args.repeat) if short else {}
    quarter, whole = rows[args.minutes / 4], rows[args.minutes]
    network = quarter["network"]
    print(json.dumps(rows, indent=2))
    print(f"\nratios ({args.model}, one run on this machine):")
    print(f"- network path, windows to stitched roots, {args.minutes / 4:g} min: before (hop {BEFORE['hop']}, {BEFORE['batch_size']} windows, float32) "
          f"{network['before_s']:.2f} s / now (hop {network['chosen']['hop']}, {network['chosen']['batch_size']} windows, {network['chosen']['precision']}) "
          f"{network['chosen_s']:.2f} s = {network['before_s'] / network['chosen_s']:.2f}x "
          f"(each second's travel {network['second_travel_rms_difference_cm']:.2f} cm apart, RMS)")
    for minutes, row in ((args.minutes / 4, quarter), (args.minutes, whole)):
        floor = row["numpy"]["read_s"] + row["numpy"]["write_s"]
        print(f"- file to file against numpy's read + write, {minutes:g} min: {row['file']['total_s']:.2f} / {floor:.2f} s = {row['file']['total_s'] / floor:.2f}x")
    print(f"- {args.minutes:g} min against {args.minutes / 4:g} min, file to file: time {whole['file']['total_s'] / quarter['file']['total_s']:.2f}x, "
          f"peak memory {whole['file']['peak_rss_mb'] / quarter['file']['peak_rss_mb']:.2f}x "
          f"(in memory: {whole['memory']['total_s'] / quarter['memory']['total_s']:.2f}x, {whole['memory']['peak_rss_mb'] / quarter['memory']['peak_rss_mb']:.2f}x)")
    if rows["commands"]:
        print("- whole commands on one Bandai-Namco clip (median): " + ", ".join(f"{name} {s:.2f} s" for name, s in rows["commands"].items()))


if __name__ == "__main__":
    main()
