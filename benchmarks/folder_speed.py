"""A folder of clips estimated by one process and by worker processes, side by side.

Copies ``--clips`` evenly spaced Bandai-Namco clips (gzip BVH, as shipped) into a temporary
folder, then times ``rootmotion estimate FOLDER -o OUT --jobs N`` as a user runs it (a
fresh process each time: start-up, model loads, workers and all, wall clock), for every
``--jobs`` value, in rounds whose order alternates; the best round of each is reported, and
each one's throughput against ``--jobs 1``. The outputs of every run are compared byte for
byte with the first run's. The same command on a folder of one clip, best of the rounds
too, is the fixed cost (Python, torch's import, the model, the workers' start), shown
beside the rest: the clips' own work.

    PYTHONPATH=src python3 benchmarks/folder_speed.py [--clips 200] [--jobs 1 2] [--rounds 2]
"""

from __future__ import annotations

import argparse
import filecmp
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=200)
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    from rootmotion.datasets import find_bandai, resolve

    if not find_bandai():
        raise SystemExit("needs the Bandai-Namco data ($ROOTMOTION_BANDAI)")
    files = resolve(None, "test")
    chosen = [files[int(i * len(files) / args.clips)] for i in range(min(args.clips, len(files)))]
    with tempfile.TemporaryDirectory() as folder:
        takes = os.path.join(folder, "takes")
        os.makedirs(takes)
        for path in chosen:
            shutil.copy(path, takes)
        megabytes = sum(os.path.getsize(os.path.join(takes, name)) for name in os.listdir(takes)) / 1e6
        one = os.path.join(folder, "one")
        os.makedirs(one)
        shutil.copy(chosen[0], one)
        best: dict[int, float] = {}
        fixed: dict[int, float] = {}
        first_out = None
        for round_number in range(args.rounds):
            order = args.jobs if round_number % 2 == 0 else list(reversed(args.jobs))
            for jobs in order:
                out = os.path.join(folder, f"out-{jobs}-{round_number}")
                started = time.perf_counter()
                subprocess.run([sys.executable, "-m", "rootmotion.cli", "estimate", takes, "-o", out, "--jobs", str(jobs)],
                               check=True, stdout=subprocess.DEVNULL)
                seconds = time.perf_counter() - started
                best[jobs] = min(best.get(jobs, seconds), seconds)
                first_out = first_out or out
                same = filecmp.cmpfiles(first_out, out, sorted(os.listdir(first_out)), shallow=False)
                identical = not same[1] and not same[2] and len(os.listdir(out)) == len(os.listdir(first_out))
                print(f"round {round_number + 1} --jobs {jobs}: {seconds:.1f} s, outputs identical to the first run's: {identical}", flush=True)
                if out != first_out:
                    shutil.rmtree(out)
                started = time.perf_counter()
                subprocess.run([sys.executable, "-m", "rootmotion.cli", "estimate", one, "-o", out + "-one", "--jobs", str(jobs)],
                               check=True, stdout=subprocess.DEVNULL)
                fixed[jobs] = min(fixed.get(jobs, math.inf), time.perf_counter() - started)
        print(f"\n{len(chosen)} Bandai-Namco test clips ({megabytes:.1f} MB of gzip BVH), best of {args.rounds} rounds, wall clock:\n")
        print("| --jobs | seconds | clips/s | against --jobs 1 | one clip (the fixed cost), s | the clips' work, s | its speed against --jobs 1 |")
        print("|---:|---:|---:|---:|---:|---:|---:|")
        work = {jobs: best[jobs] - fixed[jobs] for jobs in args.jobs}
        for jobs in args.jobs:
            ratio, work_ratio = best[min(args.jobs)] / best[jobs], work[min(args.jobs)] / work[jobs]
            print(f"| {jobs} | {best[jobs]:.1f} | {len(chosen) / best[jobs]:.2f} | {ratio:.2f}x | {fixed[jobs]:.1f} | {work[jobs]:.1f} | {work_ratio:.2f}x |")


if __name__ == "__main__":
    main()
