"""The plausibility checks on captured clips: how many estimates of clips a body can do draw
a warning (false alarms), and which of HDM05's lieDownFloor takes do (docs/measurements.md).

Five clips of each HDM05 class and every lieDownFloor take, 50 Bandai-Namco clips and the
first 25 CMU clips (random choices seeded), each estimated by the default model in memory.

    PYTHONPATH=src python3 benchmarks/plausibility_survey.py [DATA_FOLDER]
"""

from __future__ import annotations

import collections
import csv
import pathlib
import random
import sys
import time


def clips(data: pathlib.Path) -> list[tuple[str, str, pathlib.Path, float | None]]:
    """(set, content, path, fps or None for the file's own) of the clips surveyed."""
    rng = random.Random(0)
    by_class = collections.defaultdict(list)
    for row in csv.DictReader(open(data / "hdm05" / "labels.csv")):
        by_class[row["hdm05_class"]].append(row)
    chosen = []
    for name, rows in sorted(by_class.items()):
        taken = rows if name == "lieDownFloor" else rng.sample(rows, min(5, len(rows)))
        chosen += [("hdm05", name, data / "hdm05" / row["file"], float(row["fps"])) for row in taken]
    bandai = list(csv.DictReader(open(data / "bandai-namco" / "labels.csv")))
    chosen += [("bandai-namco", row["content"], data / "bandai-namco" / row["file"], None) for row in rng.sample(bandai, 50)]
    cmu = list(csv.DictReader(open(data / "cmu" / "labels.csv")))[:25]
    chosen += [("cmu", row["content"], data / "cmu" / row["file"], float(row["fps"])) for row in cmu]
    return chosen


def main() -> None:
    import rootmotion
    from rootmotion.estimation import resolve_estimator
    from rootmotion.estimation.estimate import estimate_and_check
    from rootmotion.estimation.options import EstimateOptions
    from rootmotion.estimation.plausibility import describe

    data = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "../shared/data")
    model = resolve_estimator()
    counts: collections.Counter = collections.Counter()
    for source, content, path, fps in clips(data):
        started = time.perf_counter()
        amc = path.name.endswith((".amc", ".amc.gz"))
        motion = rootmotion.load(path, fps=fps) if amc else rootmotion.load(path)
        if fps and not amc:
            motion = motion.replace(fps=fps)
        found = estimate_and_check(motion, model, EstimateOptions())[1].implausible
        counts[(source, content, "warned" if found else "quiet")] += 1
        print(source, content, path.name, motion.num_frames, f"{time.perf_counter() - started:.1f} s", [describe(f) for f in found], flush=True)
    for key, count in sorted(counts.items()):
        print(*key, count)


if __name__ == "__main__":
    main()
