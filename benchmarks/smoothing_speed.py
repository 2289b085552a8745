"""What the automatic smoothing costs ``rootmotion.estimate``: validation clips (every
fifth; Bandai-Namco's: 30 fps) estimated whole, one thread, the smoothing's own time beside the
total. With ``--against FILE`` (another version's ``stitch.py``, e.g. ``git show
main:src/rootmotion/estimation/stitch.py > /tmp/stitch_main.py``), its ``smooth_like_body``
and this one's are swapped in turn over the same clips, interleaved, so that the ratio and
not this noisy machine's absolute numbers is what it tells.

    PYTHONPATH=src python3 benchmarks/smoothing_speed.py [--clips 30] [--rounds 3] [--against FILE]
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import pathlib
import sys
import time

import torch

def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="bandai-namco", help="a data spec, as `rootmotion evaluate --data` takes")
    parser.add_argument("--clips", type=int, default=30)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--against", type=pathlib.Path, help="another version's stitch.py")
    args = parser.parse_args()
    torch.set_num_threads(1)
    from rootmotion.datasets import resolve
    from rootmotion.estimation import estimate, resolve_estimator
    from rootmotion.formats import load

    module = importlib.import_module("rootmotion.estimation.estimate")
    versions = {"this": module.smooth_like_body}
    if args.against:
        spec = importlib.util.spec_from_file_location("rootmotion.estimation._other_stitch", args.against)
        other = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = other
        spec.loader.exec_module(other)
        versions["other"] = other.smooth_like_body
    motions = [load(path) for path in resolve(args.data, "val")[::5][: args.clips]]
    model = resolve_estimator(None)
    estimate(motions[0], model)  # imports and the model's first call, untimed
    total = dict.fromkeys(versions, 0.0)
    smoothing = dict.fromkeys(versions, 0.0)
    for repeat in range(args.rounds):
        order = list(versions) if repeat % 2 == 0 else list(reversed(versions))
        for name in order:
            def timed(*call, _smooth=versions[name], _name=name, **keywords):
                started = time.perf_counter()
                result = _smooth(*call, **keywords)
                smoothing[_name] += time.perf_counter() - started
                return result

            module.smooth_like_body = timed
            started = time.perf_counter()
            for motion in motions:
                estimate(motion, model)
            total[name] += time.perf_counter() - started
    frames = sum(m.num_frames for m in motions)
    print(f"{len(motions)} clips, {frames} frames, {args.rounds} rounds, one thread")
    for name in versions:
        print(f"{name}: estimate {total[name]:.2f} s, of it smoothing {smoothing[name]:.2f} s ({100 * smoothing[name] / total[name]:.1f} %)")
    if "other" in versions:
        print(f"this against other: estimate {100 * (total['this'] / total['other'] - 1):+.1f} %")


if __name__ == "__main__":
    main()
