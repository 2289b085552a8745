"""BVH parsing throughput: rootmotion's reader against PyPI BVH readers, on Bandai-Namco.

Usage (from the repository root)::

    PYTHONPATH=src python3 benchmarks/bvh_parse.py [--data FOLDER] [--repeat N]
        [--peer-limit N] [--bvh-values-limit N] [--json FILE] [--profile]

Needs the peers: ``pip install bvhio bvh`` (bvhio is in the ``bench`` extra).

What is timed, per file, with ``time.perf_counter``:

- Every ``*.bvh.gz`` file under the data folder is decompressed ONCE, untimed, and written
  as a plain ``.bvh`` into a temporary folder on tmpfs (``/dev/shm`` when it exists, so
  "disk" is RAM). bvhio only reads from a path (``readAsBvh(path)`` calls ``open(path)``),
  so every reader is timed from the same decompressed paths: gzip is excluded for all of
  them, and reading the file (a memory copy from tmpfs) is included for all of them.
- ``rootmotion``: ``parse_bvh(open(path, "rb").read())`` -> ``Motion`` with quaternions
  for every joint and frame (plus the BVHLayout kept for lossless writing).
- ``numpy``: ``np.fromstring(block, sep=" ")`` of the frame lines after ``Frame Time``: the
  floats alone, numpy's own text parse, the yardstick the reader is held to.
- ``bvhio``: ``bvhio.readAsBvh(path)`` -> ``BvhContainer``. It is eager: while reading, it
  converts every joint's Euler channels of every frame into a quaternion
  (``SpatialTransform.Euler.toQuatFrom``, PyGLM float32) and stores a ``Pose`` per joint per
  frame, so "parse + all rotations" is what this one call does; nothing lazy is left.
  (``readAsHierarchy`` does more: it re-expresses everything relative to a rest pose; it is
  not timed here.)
- ``bvh`` (20tab) parse only: ``bvh.Bvh(open(path).read())`` -> tokens as strings; no
  floats, no rotations. Less work than the others: a lower bound on its cost.
- ``bvh`` + values: the above plus ``frames_joint_channels(joint, channels)`` for every
  joint (every channel value of every frame as a float, Euler degrees, no quaternions; the
  library has no rotation conversion). This API is very slow, so it runs on an evenly spaced
  subset (``--bvh-values-limit``, default 100 files; 0 skips it).

Rounds: each round runs every reader over its files, one reader after the other (the order
rotates from round to round); the best round (least total time) of each reader is reported.
MB is 10**6 bytes of uncompressed BVH text. ``ratio`` is rootmotion's MB/s over the
peer's, both on the peer's files (rootmotion's per-file times summed over that subset).
"""

from __future__ import annotations

import argparse
import gc
import glob
import gzip
import importlib.metadata
import json
import math
import os
import platform
import shlex
import sys
import tempfile
import time
import traceback
import warnings

import numpy as np

from rootmotion.formats.bvh import parse_bvh

DEFAULT_DATA = "/work/shared/data/bandai-namco"


# ---------------------------------------------------------------------------------------
# readers: each takes a path and returns the number of frames it read


def read_rootmotion(path: str) -> int:
    with open(path, "rb") as file:
        data = file.read()
    return parse_bvh(data).num_frames


def read_numpy(path: str) -> int:
    """The yardstick: numpy's own float-text parse of the MOTION block (after the Frame Time
    line), nothing else: no hierarchy, no checks, no rotations."""
    with open(path, "rb") as file:
        data = file.read()
    block = data[data.index(b"\n", data.index(b"Frame Time")) + 1:]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        values = np.fromstring(block, dtype=np.float64, sep=" ")
    return len(values) // len(block[: block.index(b"\n")].split())  # frames: values over the first line's count


def read_bvhio(path: str) -> int:
    import bvhio

    container = bvhio.readAsBvh(path)
    return len(container.Root.Keyframes)


def read_bvh_parse(path: str) -> int:
    import bvh

    with open(path) as file:
        mocap = bvh.Bvh(file.read())
    return len(mocap.frames)


def read_bvh_values(path: str) -> int:
    import bvh

    with open(path) as file:
        mocap = bvh.Bvh(file.read())
    for joint in mocap.get_joints_names():
        mocap.frames_joint_channels(joint, mocap.joint_channels(joint))
    return len(mocap.frames)


READERS = {
    "rootmotion": ("rootmotion", read_rootmotion, "read bytes + parse_bvh -> Motion (quaternions, all frames)"),
    "numpy": ("numpy", read_numpy, "read bytes + np.fromstring of the MOTION block: floats only (the yardstick)"),
    "bvhio": ("bvhio", read_bvhio, "readAsBvh(path): parse + quaternion Pose per joint per frame (eager)"),
    "bvh-parse": ("bvh", read_bvh_parse, "Bvh(text): parse only, tokens as strings"),
    "bvh-values": ("bvh", read_bvh_values, "Bvh(text) + frames_joint_channels for every joint (floats, Euler)"),
}


# ---------------------------------------------------------------------------------------
# set-up


def find_files(folder: str) -> list[str]:
    files = sorted(glob.glob(os.path.join(folder, "**", "*.bvh.gz"), recursive=True))
    if not files:
        files = sorted(glob.glob(os.path.join(folder, "**", "*.bvh"), recursive=True))
    return files


def evenly_spaced(count: int, limit: int) -> list[int]:
    """A fixed subset of ``limit`` indices out of ``count``, evenly spaced (all when limit<=0)."""
    if limit <= 0 or limit >= count:
        return list(range(count))
    return sorted({int(i * count / limit) for i in range(limit)})


def version_of(package: str) -> str:
    if package == "rootmotion":
        import rootmotion

        return rootmotion.__version__
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return "?"


def machine() -> dict:
    model = "?"
    try:
        with open("/proc/cpuinfo") as file:
            for line in file:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "usable_cores": usable,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
    }


def short_frames(data: bytes) -> bool:
    """Fewer frame lines than ``Frames:`` says. bvhio would loop forever on such a file
    (its readline loop never stops at end of file), so it is not given those."""
    try:
        _, _, motion = data.partition(b"\nMOTION")
        lines = motion.split(b"\n")
        frames = int(lines[1].split()[1])
        return sum(1 for line in lines[3:] if line.strip()) < frames
    except (IndexError, ValueError):
        return True


# ---------------------------------------------------------------------------------------
# checks


def check_agreement(path: str) -> dict:
    """On one file: frames, joints, joint names and rotations of every reader agree."""
    import bvh
    import bvhio

    with open(path, "rb") as file:
        motion = parse_bvh(file.read())
    container = bvhio.readAsBvh(path)
    layout = [joint for joint, _, _ in container.Root.layout()]
    with open(path) as file:
        mocap = bvh.Bvh(file.read())
    result = {
        "file": os.path.basename(path),
        "rootmotion": {"frames": motion.num_frames, "joints": motion.num_joints},
        "bvhio": {"frames": len(container.Root.Keyframes), "declared_frames": container.FrameCount, "joints": len(layout)},
        "bvh": {"frames": len(mocap.frames), "declared_frames": mocap.nframes, "joints": len(mocap.get_joints_names())},
    }
    result["names_agree"] = [j.Name for j in layout] == motion.joint_names == mocap.get_joints_names()
    # bvhio quaternions (w, x, y, z), PyGLM float32, against rootmotion's float64 ones
    theirs = np.array([[[k.Rotation.w, k.Rotation.x, k.Rotation.y, k.Rotation.z] for k in joint.Keyframes] for joint in layout])
    theirs = theirs.transpose(1, 0, 2)  # (T, J, 4)
    ours = motion.rotations
    if theirs.shape == ours.shape:
        # angle between the rotations from the chord to the nearer of q and -q (accurate for
        # small angles, unlike arccos of a float32 dot product)
        chord = np.minimum(np.linalg.norm(theirs - ours, axis=-1), np.linalg.norm(theirs + ours, axis=-1))
        result["bvhio_max_rotation_angle_diff_deg"] = float(np.degrees(4 * np.arcsin(np.clip(chord / 2, 0, 1))).max())
        hips = motion.root
        their_root = np.array([[k.Position.x, k.Position.y, k.Position.z] for k in layout[hips].Keyframes])
        result["bvhio_max_root_position_diff"] = float(np.abs(their_root - motion.root_positions).max())
    result["agree"] = (
        result["names_agree"]
        and result["rootmotion"]["frames"] == result["bvhio"]["frames"] == result["bvh"]["frames"]
        and result["rootmotion"]["joints"] == result["bvhio"]["joints"] == result["bvh"]["joints"]
        and result.get("bvhio_max_rotation_angle_diff_deg", 1e9) < 1e-3
    )
    return result


# ---------------------------------------------------------------------------------------
# timing


def time_reader(reader, paths: list[str], indices: list[int]) -> dict:
    """One pass of ``reader`` over ``paths[indices]``: per-file seconds, frames, failures."""
    seconds = np.full(len(paths), np.nan)
    frames = np.zeros(len(paths), dtype=np.int64)
    failures = []
    clock = time.perf_counter
    gc.collect()
    for i in indices:
        start = clock()
        try:
            count = reader(paths[i])
        except Exception as error:  # a peer failing on a file is a result, not a crash
            seconds[i] = clock() - start
            failures.append({"file": os.path.basename(paths[i]), "error": f"{type(error).__name__}: {error}"[:300]})
            continue
        seconds[i] = clock() - start
        frames[i] = count
    return {"seconds": seconds, "frames": frames, "failures": failures}


def summarise(run: dict, sizes: np.ndarray, indices: list[int]) -> dict:
    idx = np.array(indices)
    ok = np.array([f > 0 for f in run["frames"][idx]])
    seconds = float(np.nansum(run["seconds"][idx]))
    megabytes = float(sizes[idx].sum()) / 1e6
    frames = int(run["frames"][idx].sum())
    return {
        "files": len(indices),
        "failed": int((~ok).sum()),
        "MB": megabytes,
        "seconds": seconds,
        "MB_per_s": megabytes / seconds if seconds else math.nan,
        "frames": frames,
        "frames_per_s": frames / seconds if seconds else math.nan,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", default=os.environ.get("ROOTMOTION_BANDAI", DEFAULT_DATA), help="folder with the Bandai-Namco *.bvh.gz files (default: $ROOTMOTION_BANDAI or %(default)s)")
    parser.add_argument("--repeat", type=int, default=1, help="rounds; the best round of each reader is reported (default 1)")
    parser.add_argument("--peer-limit", type=int, default=0, help="time bvhio and bvh-parse on N evenly spaced files only (default 0: all files)")
    parser.add_argument("--bvh-values-limit", type=int, default=100, help="files for the slow bvh + frames_joint_channels reader (default 100; 0 skips it)")
    parser.add_argument("--readers", default="rootmotion,numpy,bvhio,bvh-parse,bvh-values", help="comma-separated subset of: " + ", ".join(READERS))
    parser.add_argument("--tmp", default="/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None, help="where the decompressed .bvh files go (default /dev/shm)")
    parser.add_argument("--json", help="save the numbers to this file")
    parser.add_argument("--profile", action="store_true", help="after timing, cProfile rootmotion over all files and print the top functions")
    args = parser.parse_args(argv)

    command = " ".join(shlex.quote(a) for a in [os.path.basename(sys.executable), *sys.argv])
    if os.environ.get("PYTHONPATH"):
        command = f"PYTHONPATH={shlex.quote(os.environ['PYTHONPATH'])} {command}"
    command = f"cd {shlex.quote(os.getcwd())} && {command}"
    readers = [r.strip() for r in args.readers.split(",") if r.strip()]
    unknown = [r for r in readers if r not in READERS]
    if unknown:
        parser.error(f"unknown reader(s): {', '.join(unknown)}")
    if "rootmotion" not in readers:
        readers.insert(0, "rootmotion")
    if args.bvh_values_limit == 0 and "bvh-values" in readers:
        readers.remove("bvh-values")
    for name in list(readers):
        package = READERS[name][0]
        if package != "rootmotion":
            try:
                __import__(package)
            except ImportError:
                print(f"skipping {name}: `pip install {package}` first", file=sys.stderr)
                readers.remove(name)

    files = find_files(args.data)
    if not files:
        print(f"no *.bvh.gz files under {args.data}", file=sys.stderr)
        return 1

    # untimed: decompress everything once, into tmpfs
    print(f"decompressing {len(files)} files from {args.data} ...", file=sys.stderr, flush=True)
    tmp = tempfile.TemporaryDirectory(prefix="bvh_parse_", dir=args.tmp)
    paths, sizes, short = [], [], []
    for i, source in enumerate(files):
        with open(source, "rb") as file:
            data = file.read()
        if data[:2] == b"\x1f\x8b":
            data = gzip.decompress(data)
        path = os.path.join(tmp.name, f"{i:05d}_{os.path.basename(source).removesuffix('.gz')}")
        with open(path, "wb") as file:
            file.write(data)
        paths.append(path)
        sizes.append(len(data))
        if short_frames(data):
            short.append(i)
    sizes = np.array(sizes, dtype=np.int64)
    print(f"{sizes.sum() / 1e6:.1f} MB of BVH text in {tmp.name}", file=sys.stderr, flush=True)

    every = list(range(len(paths)))
    peer_subset = evenly_spaced(len(paths), args.peer_limit)
    subsets = {
        "rootmotion": every,
        "bvhio": [i for i in peer_subset if i not in set(short)],
        "bvh-parse": peer_subset,
        "numpy": every,
        "bvh-values": evenly_spaced(len(paths), args.bvh_values_limit),
    }

    check = None
    if any(r != "rootmotion" for r in readers) and {"bvhio", "bvh-parse", "bvh-values"} & set(readers):
        try:
            check = check_agreement(paths[0])
        except Exception:
            check = {"error": traceback.format_exc(limit=2)}
        print(f"agreement check: {json.dumps(check)}", file=sys.stderr, flush=True)

    for name in readers:  # warm-up, untimed: imports, first-call caches
        READERS[name][1](paths[0])
    load_before = os.getloadavg()
    rounds: dict[str, list[dict]] = {name: [] for name in readers}
    for round_number in range(args.repeat):
        order = readers[round_number % len(readers):] + readers[: round_number % len(readers)]
        for name in order:
            run = time_reader(READERS[name][1], paths, subsets[name])
            rounds[name].append(run)
            summary = summarise(run, sizes, subsets[name])
            print(f"round {round_number + 1}/{args.repeat} {name:<11} {summary['files']:>5} files {summary['seconds']:8.2f} s {summary['MB_per_s']:8.2f} MB/s  failed {summary['failed']}", file=sys.stderr, flush=True)
    load_after = os.getloadavg()

    # best round per reader; ratios use rootmotion's best round restricted to the peer's files
    best = {name: min(runs, key=lambda run: float(np.nansum(run["seconds"][subsets[name]]))) for name, runs in rounds.items()}
    results = {}
    for name in readers:
        summary = summarise(best[name], sizes, subsets[name])
        ours = summarise(best["rootmotion"], sizes, subsets[name])
        summary["rootmotion_MB_per_s_same_files"] = ours["MB_per_s"]
        summary["ratio_rootmotion_over_peer"] = ours["MB_per_s"] / summary["MB_per_s"]
        summary["rounds_seconds"] = [float(np.nansum(run["seconds"][subsets[name]])) for run in rounds[name]]
        summary["version"] = version_of(READERS[name][0])
        summary["what"] = READERS[name][2]
        summary["subset"] = "all" if len(subsets[name]) == len(paths) else f"{len(subsets[name])} evenly spaced of {len(paths)}"
        summary["failures"] = best[name]["failures"]
        results[name] = summary

    info = machine()
    print()
    print(f"## BVH parse throughput: {len(paths)} Bandai-Namco files, {sizes.sum() / 1e6:.1f} MB uncompressed")
    print()
    print(f"Machine: {info['cpu']}, {info['cores']} cores ({info['usable_cores']} usable), Python {info['python']}, numpy {info['numpy']}; load average {load_before[0]:.2f} before, {load_after[0]:.2f} after")
    print(f"Command: `{command}`")
    print(f"Timed per file: read the decompressed .bvh from tmpfs ({args.tmp or tempfile.gettempdir()}) + parse; gzip excluded. Best of {args.repeat} round(s). MB = 10^6 bytes.")
    print()
    print("| reader | version | work | files | MB | seconds | MB/s | frames/s | rootmotion/peer |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|")
    for name in readers:
        r = results[name]
        files_text = f"{r['files']}" + ("" if r["subset"] == "all" else " (subset)") + (f", {r['failed']} failed" if r["failed"] else "")
        ratio = "1.00" if name == "rootmotion" else f"{r['ratio_rootmotion_over_peer']:.2f}"
        print(f"| {name} | {r['version']} | {r['what']} | {files_text} | {r['MB']:.1f} | {r['seconds']:.2f} | {r['MB_per_s']:.2f} | {r['frames_per_s']:,.0f} | {ratio} |")
    print()
    for name in readers:
        r = results[name]
        if r["subset"] != "all":
            print(f"- {name}: timed on a fixed subset ({r['subset']}); its ratio compares with rootmotion's time on the same files ({r['rootmotion_MB_per_s_same_files']:.2f} MB/s).")
        if r["failures"]:
            print(f"- {name} failed on {len(r['failures'])} file(s), e.g. {r['failures'][0]['file']}: {r['failures'][0]['error']}")
    if short:
        print(f"- {len(short)} file(s) have fewer frame lines than declared; bvhio was not given them (it would loop forever).")
    if check is not None:
        if "error" in check:
            print(f"- agreement check on one file failed to run: {check['error']}")
        else:
            print(
                f"- agreement check on {check['file']}: frames rootmotion/bvhio/bvh = {check['rootmotion']['frames']}/{check['bvhio']['frames']}/{check['bvh']['frames']}, "
                f"joints = {check['rootmotion']['joints']}/{check['bvhio']['joints']}/{check['bvh']['joints']}, names agree: {check['names_agree']}, "
                f"bvhio rotations max diff {check.get('bvhio_max_rotation_angle_diff_deg', float('nan')):.2g} deg, root position max diff {check.get('bvhio_max_root_position_diff', float('nan')):.2g} -> {'agree' if check['agree'] else 'DISAGREE'}"
            )
    if len(rounds["rootmotion"]) > 1:
        for name in readers:
            print(f"- {name} rounds (s): " + ", ".join(f"{s:.2f}" for s in results[name]["rounds_seconds"]))

    profile_text = None
    if args.profile:
        import cProfile
        import io
        import pstats

        profiler = cProfile.Profile()
        profiler.enable()
        for path in paths:
            read_rootmotion(path)
        profiler.disable()
        stream = io.StringIO()
        pstats.Stats(profiler, stream=stream).sort_stats("tottime").print_stats(10)
        profile_text = stream.getvalue()
        print()
        print("cProfile of rootmotion over all files (top 10 by own time):")
        print("```")
        print(profile_text.strip())
        print("```")

    if args.json:
        with open(args.json, "w") as file:
            json.dump(
                {
                    "command": command,
                    "machine": info,
                    "load_average_before_after": [load_before, load_after],
                    "data": os.path.abspath(args.data),
                    "files": len(paths),
                    "MB": float(sizes.sum()) / 1e6,
                    "repeat": args.repeat,
                    "timed": "per file: read decompressed .bvh from tmpfs + parse; gzip excluded",
                    "results": results,
                    "agreement_check": check,
                    "short_files_skipped_for_bvhio": [os.path.basename(paths[i]) for i in short],
                    "profile": profile_text,
                },
                file,
                indent=2,
            )
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
