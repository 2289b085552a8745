"""Hostile input: files and options made to break rootmotion get one line and exit 2, within
bounded memory and time; OS failures and interrupts are one line too."""

import errno
import gzip
import json
import os
import pathlib
import signal
import subprocess
import sys
import time
import zlib

import pytest

import rootmotion
from rootmotion import procedural
from rootmotion.cli import main
from rootmotion.errors import InputError

from conftest import SAMPLE_BVH

PEAK_MB, SECONDS = 1024, 30  # the bounds, for every hostile input
HEADER = SAMPLE_BVH.split("MOTION")[0].encode()
FRAME = b"1 90 2 10 20 30 5 0 0 0 0 20 15 0 0\n"


def walk_parts() -> tuple[bytes, bytes]:
    """The HIERARCHY text and one frame line of a procedural walk: a rig the model matches,
    so that estimate gets as far as the frames."""
    from rootmotion.formats.bvh import bvh_bytes

    text = bvh_bytes(procedural.walk(seconds=0.1))
    header, motion = text.split(b"MOTION\n")
    return header, motion.split(b"\n")[2] + b"\n"

# Runs a command in a fresh Python and prints its exit code, stderr, peak memory (MB, its
# largest process) and seconds as JSON: RUSAGE_CHILDREN of the test process would include
# every earlier test's children.
_MEASURE = """
import json, resource, subprocess, sys, time
start = time.time()
done = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, timeout=120)
print(json.dumps({"rc": done.returncode, "stderr": done.stderr, "seconds": time.time() - start,
                  "peak_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}))
"""


def measured(*args: str) -> dict:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(pathlib.Path(rootmotion.__file__).parents[1]), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-c", _MEASURE, sys.executable, "-m", "rootmotion", *args],
                          capture_output=True, text=True, timeout=300, env=env)
    return json.loads(done.stdout)


def gzip_bomb(path: pathlib.Path, gibibytes: float = 2.0) -> pathlib.Path:
    """A .bvh.gz of a walk's header and the same frame line over and over: a few MB that
    inflate to ``gibibytes`` GiB (gzip members, one compressed 16 MiB chunk repeated)."""
    header, frame = walk_parts()
    chunk = frame * ((1 << 24) // len(frame))
    member = zlib.compressobj(9, zlib.DEFLATED, 31)
    member = member.compress(chunk) + member.flush()
    with open(path, "wb") as file:
        file.write(gzip.compress(header + b"MOTION\nFrames: 3\nFrame Time: 0.0333333\n"))
        for _ in range(int(gibibytes * (1 << 30)) // len(chunk)):
            file.write(member)
    return path


def hostile_files(folder: pathlib.Path, heavy: bool) -> dict[str, tuple[pathlib.Path, str]]:
    """{case: (path, what its one line says)}."""
    folder.mkdir(exist_ok=True)
    header, frame = walk_parts()
    first = header.count(b"\n") + 4  # the first frame line's number
    files = {}
    files["gzip bomb"] = (gzip_bomb(folder / "bomb.bvh.gz"), "more than 256 MiB")
    zeros = folder / "zeros.bvh.gz"
    zeros.write_bytes(gzip.compress(bytes(1 << 27), 9))
    files["gzip of zeros"] = (zeros, "binary data")
    (folder / "zero.bvh").symlink_to("/dev/zero")
    files["link to /dev/zero"] = (folder / "zero.bvh", "a device, not a regular file")
    os.mkfifo(folder / "fifo.bvh")
    files["FIFO"] = (folder / "fifo.bvh", "a FIFO, not a regular file")
    no_frame_time = folder / "no-frame-time.bvh"
    with open(no_frame_time, "wb") as file:
        file.write(header + b"MOTION\nFrames: 1000000\n")
        file.write(frame * ((20 << 20) // len(frame)))
    files["20 MB without Frame Time"] = (no_frame_time, f"line {first - 1}: expected 'Frame Time:' after MOTION")
    if heavy:
        line = folder / "line.bvh"
        with open(line, "wb") as file:
            file.write(header + b"MOTION\nFrames: 1\nFrame Time: 0.0333333\n")
            file.write(b"1 " * (100 << 20))  # one line of 200 MB
        files["200 MB line"] = (line, f"line {first}: a line longer than 1 MiB")
        garbage = folder / "garbage.bvh"
        with open(garbage, "wb") as file:
            file.write(header + b"MOTION\nFrames: 3\nFrame Time: 0.0333333\n")
            file.write(b"garbage and more garbage\n" * ((200 << 20) // 25))
        files["200 MB garbage after MOTION"] = (garbage, f"line {first}: frame has 4 values")
    return files


def check_each_file_one_line(result: dict, files: dict) -> None:
    lines = result["stderr"].splitlines()
    assert "Traceback" not in result["stderr"]
    for case, (path, said) in files.items():
        found = [line for line in lines if line.startswith(f"{path}: ")]
        assert len(found) == 1 and said in found[0], (case, lines)
    assert result["rc"] == 2


def test_inspect_refuses_hostile_files_in_one_line_each_within_memory_and_time(tmp_path):
    files = hostile_files(tmp_path / "hostile", heavy=False)
    result = measured("inspect", *map(str, (path for path, _ in files.values())))
    check_each_file_one_line(result, files)
    assert result["peak_mb"] < PEAK_MB and result["seconds"] < SECONDS * len(files), result


@pytest.mark.slow
def test_every_command_refuses_hostile_files_within_memory_and_time(tmp_path):
    """The bomb, /dev/zero, a FIFO, a 200 MB line and the rest, through estimate (streaming
    and in memory), plot and render: each one line, under 1 GB and 30 s each."""
    files = hostile_files(tmp_path / "hostile", heavy=True)
    for case, (path, said) in files.items():
        result = measured("estimate", str(path), "-o", str(tmp_path / "out.bvh"), "--jobs", "1")
        check_each_file_one_line(result, {case: (path, said)})
        assert result["peak_mb"] < PEAK_MB and result["seconds"] < SECONDS, (case, result)
    assert not (tmp_path / "out.bvh").exists() and not list(tmp_path.glob(".rootmotion-*"))
    for command in ("inspect", "plot", "render"):
        for case in ("gzip bomb", "200 MB line"):
            path, said = files[case]
            out = [] if command == "inspect" else ["-o", str(tmp_path / ("out.png" if command == "plot" else "out.gif"))]
            result = measured(command, str(path), *out)
            check_each_file_one_line(result, {case: (path, said)})
            assert result["peak_mb"] < PEAK_MB and result["seconds"] < SECONDS, (command, case, result)


def test_the_size_limit_is_named_and_can_be_raised(tmp_path, monkeypatch):
    path = tmp_path / "long.bvh"
    path.write_bytes(HEADER + b"MOTION\nFrames: 40000\nFrame Time: 0.0333333\n" + FRAME * 40000)  # 1.4 MiB
    monkeypatch.setenv("ROOTMOTION_MAX_FILE_MB", "1")
    with pytest.raises(InputError, match=r"long.bvh: is more than 1 MiB, the limit for a motion file \(ROOTMOTION_MAX_FILE_MB raises it\)"):
        rootmotion.load(path)
    monkeypatch.setenv("ROOTMOTION_MAX_FILE_MB", "2")
    assert rootmotion.load(path).num_frames == 40000
    monkeypatch.setenv("ROOTMOTION_MAX_FILE_MB", "lots")
    with pytest.raises(InputError, match="ROOTMOTION_MAX_FILE_MB must be a number"):
        rootmotion.load(path)


def test_an_npz_bomb_is_refused_before_it_is_unpacked(tmp_path, monkeypatch):
    import io

    import numpy as np

    buffer = io.BytesIO()
    np.savez_compressed(buffer, poses=np.zeros((20000, 156)), trans=np.zeros((20000, 3)), mocap_framerate=60.0)  # 25 MB of zeros
    (tmp_path / "bomb.npz").write_bytes(buffer.getvalue())
    monkeypatch.setenv("ROOTMOTION_MAX_FILE_MB", "16")
    with pytest.raises(InputError, match="bomb.npz: its arrays unpack to more than 16 MiB"):
        rootmotion.load(tmp_path / "bomb.npz")


def test_the_streamed_header_scan_is_linear(tmp_path):
    """A 20 MB and an 80 MB file whose Frame Time line is missing are refused at once, in
    about the same time (quadratic: 45 s for the 20 MB one)."""
    from rootmotion.formats.bvh import BVHFrames

    seconds = []
    for megabytes in (20, 80):
        path = tmp_path / f"no-frame-time-{megabytes}.bvh"
        with open(path, "wb") as file:
            file.write(HEADER + b"MOTION\n" + b"Frames: 10\n" + FRAME * ((megabytes << 20) // len(FRAME)))
        start = time.perf_counter()
        with pytest.raises(InputError, match="expected 'Frame Time:' after MOTION"):
            BVHFrames(path)
        seconds.append(time.perf_counter() - start)
    assert max(seconds) < 1.0, seconds
    # and a hierarchy that never reaches MOTION stops at the header limit, read once
    path = tmp_path / "endless.bvh"
    with open(path, "wb") as file:
        file.write(HEADER.replace(b"}\r\n}\r\n", b"") + b"\tOFFSET 0 0 0\n" * ((70 << 20) // 14))
    start = time.perf_counter()
    with pytest.raises(InputError, match="no MOTION line in the first 64 MiB"):
        BVHFrames(path)
    assert time.perf_counter() - start < 10


# ---------------------------------------------------------------------------------------
# text other tools write


def test_a_byte_order_mark_and_old_mac_line_ends_are_read(tmp_path, sample_bvh):
    from rootmotion.formats.bvh import BVHFrames

    expected = rootmotion.load(sample_bvh)
    variants = {"bom.bvh": b"\xef\xbb\xbf" + SAMPLE_BVH.encode(), "cr.bvh": SAMPLE_BVH.replace("\r\n", "\r").encode(),
                "bom-cr.bvh.gz": gzip.compress(b"\xef\xbb\xbf" + SAMPLE_BVH.replace("\r\n", "\r").encode())}
    for name, data in variants.items():
        (tmp_path / name).write_bytes(data)
        motion = rootmotion.load(tmp_path / name)
        assert motion.joint_names == expected.joint_names and motion.num_frames == 3, name
        assert (motion.global_positions() == expected.global_positions()).all(), name
        with BVHFrames(tmp_path / name) as frames:  # the streaming reader too
            streamed = list(frames.motions())
        assert sum(m.num_frames for m in streamed) == 3 and (streamed[0].global_positions() == expected.global_positions()).all()


@pytest.mark.slow
def test_estimate_streams_an_old_mac_file_to_a_file_that_reads(tmp_path, capsys):
    clip = procedural.walk(seconds=2.0)
    clip.save(tmp_path / "walk.bvh")
    text = (tmp_path / "walk.bvh").read_bytes()
    (tmp_path / "mac.bvh").write_bytes(b"\xef\xbb\xbf" + text.replace(b"\n", b"\r"))
    assert main(["estimate", str(tmp_path / "walk.bvh"), str(tmp_path / "mac.bvh"), "-o", str(tmp_path / "out"), "--jobs", "1"]) == 0
    unix, mac = rootmotion.load(tmp_path / "out" / "walk.bvh"), rootmotion.load(tmp_path / "out" / "mac.bvh")
    assert (unix.root_positions == mac.root_positions).all()


def test_a_negative_frame_count_is_named_and_the_frame_lines_read(tmp_path):
    path = tmp_path / "negative.bvh"
    path.write_bytes(SAMPLE_BVH.replace("Frames: 3", "Frames: -5").encode())
    with pytest.warns(rootmotion.InputWarning, match=r"negative.bvh: line 25: Frames says -5, a negative count, but the file has 3 frame lines; read 3"):
        assert rootmotion.load(path).num_frames == 3
    path.write_bytes(SAMPLE_BVH.replace("Frames: 3", "Frames: -5").split("1 90 2")[0].encode())
    with pytest.raises(InputError, match=r"no frame lines after Frame Time \(Frames says -5, a negative count\)"):
        rootmotion.load(path)


@pytest.mark.parametrize("frames", ["2", "40", "-5", "0"])
def test_estimate_of_a_lying_count_says_which_and_writes_the_lines(frames, tmp_path, capsys):
    clip = procedural.walk(seconds=1.0)
    clip.save(tmp_path / "walk.bvh")
    text = (tmp_path / "walk.bvh").read_text()
    (tmp_path / "lying.bvh").write_text(text.replace(f"Frames: {clip.num_frames}", f"Frames: {frames}"))
    assert main(["estimate", str(tmp_path / "lying.bvh"), "-o", str(tmp_path / "out.bvh"), "--jobs", "1"]) == 0
    warning = [line for line in capsys.readouterr().err.splitlines() if line.startswith("warning:")]
    assert len(warning) == 1 and f"Frames says {frames}" in warning[0] and f"has {clip.num_frames} frame lines" in warning[0]
    assert rootmotion.load(tmp_path / "out.bvh").num_frames == clip.num_frames


# ---------------------------------------------------------------------------------------
# options


REFUSED = {
    ("estimate", "--fps", "1e-9"): "argument --fps: must be a number from 1 to 1000 frames per second, got 1e-9",
    ("estimate", "--fps", "0.001"): "from 1 to 1000",
    ("estimate", "--smoothing", "1e9"): "argument --smoothing: must be auto or a number from 0 to 1000 frames, got 1e9",
    ("estimate", "--smoothing", "nan"): "from 0 to 1000 frames",
    ("estimate", "--floor", "1e9"): "argument --floor: must be a number from -100 to 100 cm, got 1e9",
    ("estimate", "--units", "1e-300"): "argument --units: units must be one of cm, m, mm, inch, cgspeed or 0.01 to 1000 centimetres per unit",
    ("estimate", "--units", "furlong"): "argument --units: units must be one of",
    ("estimate", "--hop", "0"): "argument --hop: must be a whole number from 1 to 100000, got 0",
    ("estimate", "--jobs", "0"): "argument --jobs: must be a whole number from 1 to 1024",
    ("estimate", "--root-bone", ""): "argument --root-bone: must be a joint name without spaces or braces",
    ("estimate", "--root-bone", "a b"): "got 'a b'",
    ("generate", "--seconds", "1e9"): "argument --seconds",
    ("generate", "--fps", "inf"): "argument --fps",
    ("render", "--fps", "1000"): "from 1 to 120 frames per second",
    ("train", "--lr", "-1"): "argument --lr",
    ("train", "--window", "1"): "argument --window",
    ("evaluate", "--batch-size", "0"): "argument --batch-size",
    ("fit-blend", "--kernel", "4"): "odd",
    ("fit-blend", "--network-error", "-1"): "argument --network-error",
    ("fit-contacts", "--epochs", "0"): "argument --epochs",
}


@pytest.mark.parametrize("command, flag, value", sorted(REFUSED))
def test_an_option_out_of_its_range_is_one_line_exit_2(command, flag, value, sample_bvh, tmp_path, capsys):
    args = {"estimate": [str(sample_bvh), "-o", str(tmp_path / "o.bvh")], "generate": ["walk", "-o", str(tmp_path / "o.bvh")],
            "render": [str(sample_bvh), "-o", str(tmp_path / "o.gif")], "train": [], "evaluate": ["static"], "fit-blend": ["run"],
            "fit-contacts": ["run"]}[command]
    code = main([command, *args, f"{flag}={value}"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1 and REFUSED[command, flag, value] in err, err
    assert not list(tmp_path.glob("o.*"))


def test_every_numeric_option_has_its_range_in_help():
    import argparse

    from rootmotion.cli import _Ranged, build_parser

    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    for name, command in commands.items():
        for action in command._actions:
            assert action.type not in (int, float), (name, action.option_strings)  # a number with no range
            if isinstance(action.type, _Ranged):
                assert action.type.range_text in action.help, (name, action.option_strings)


def test_jobs_are_never_more_than_the_cores_or_the_files(monkeypatch):
    import types

    from rootmotion.estimation import batch

    class Started(Exception):
        pass

    def pool(jobs, *args):
        raise Started(jobs)

    monkeypatch.setattr(batch.multiprocessing, "get_context", lambda method: types.SimpleNamespace(Pool=pool))
    for cores, files, expected in ((2, 5, 2), (8, 3, 3)):
        monkeypatch.setattr(batch, "default_jobs", lambda: cores)
        with pytest.raises(Started) as started:
            list(batch.estimate_files([("a.bvh", "b.bvh")] * files, None, None, jobs=1000))
        assert started.value.args == (expected,)


# ---------------------------------------------------------------------------------------
# OS failures and interrupts


def _no_space(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_full_disk_is_one_line_exit_2_and_nothing_left(tmp_path, monkeypatch, capsys):
    """Simulated: every write fails as on a full disk (the tmpfs test does it for real)."""
    import io

    class Full(io.RawIOBase):
        def __init__(self, descriptor, mode):
            os.close(descriptor)

        def writable(self):
            return True

        write = _no_space

    monkeypatch.setattr(os, "fdopen", Full)
    assert main(["generate", "walk", "-o", str(tmp_path / "walk.bvh")]) == 2
    assert capsys.readouterr().err == f"{tmp_path / 'walk.bvh'}: cannot write (No space left on device)\n"
    assert not list(tmp_path.iterdir())


def test_an_output_folder_that_cannot_be_written_is_one_line_per_file(tmp_path, monkeypatch, capsys):
    """Simulated: the folder refuses new files, as a read-only one does; the batch goes on."""
    import tempfile

    procedural.walk(seconds=1.0).save(tmp_path / "a.bvh")
    procedural.walk(seconds=1.0).save(tmp_path / "b.bvh")

    def read_only(*args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    assert main(["in-place", str(tmp_path / "a.bvh"), str(tmp_path / "b.bvh"), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [f"{tmp_path / 'out' / name}: cannot write (Read-only file system)" for name in ("a.bvh", "b.bvh")]


def _mount_tmpfs(folder: pathlib.Path, options: str) -> bool:
    folder.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)], capture_output=True)
    return done.returncode == 0


@pytest.mark.slow
@pytest.mark.skipif(sys.platform != "linux", reason="tmpfs is Linux's")
def test_a_real_full_disk_and_read_only_folder_are_one_line_each(tmp_path):
    """On a 64 kB tmpfs (full after the first few frames) and a read-only one; needs the
    right to mount (root), else skipped (the simulated tests above still run)."""
    full, read_only = tmp_path / "full", tmp_path / "read-only"
    if not _mount_tmpfs(full, "size=64k"):
        pytest.skip("cannot mount a tmpfs here (not root)")
    try:
        assert _mount_tmpfs(read_only, "size=64k,ro")
        procedural.walk(seconds=20.0).save(tmp_path / "walk.bvh")  # 500 kB
        (tmp_path / "other.bvh").write_bytes((tmp_path / "walk.bvh").read_bytes())
        for folder, problem in ((full, "No space left on device"), (read_only, "Read-only file system")):
            for command in (["generate", "walk", "--seconds", "20", "-o", str(folder / "walk.bvh")],
                            ["estimate", str(tmp_path / "walk.bvh"), "-o", str(folder / "walk.bvh"), "--jobs", "1"],
                            ["estimate", str(tmp_path / "walk.bvh"), str(tmp_path / "other.bvh"), "-o", str(folder), "--jobs", "2"]):
                done = subprocess.run([sys.executable, "-m", "rootmotion", *command], capture_output=True, text=True, timeout=120)
                errors = [line for line in done.stderr.splitlines() if not line.startswith("model ")]
                assert done.returncode == 2 and errors and "Traceback" not in done.stderr, done.stderr
                assert all(line.endswith(f": cannot write ({problem})") for line in errors), errors
                assert not list(folder.iterdir()), list(folder.iterdir())
    finally:
        for folder in (full, read_only):
            subprocess.run(["umount", str(folder)], capture_output=True)


@pytest.mark.slow
@pytest.mark.parametrize("stop", ["SIGINT", "SIGTERM"])
def test_an_interrupt_during_jobs_2_is_one_line_and_leaves_whole_files(stop, tmp_path):
    takes, out = tmp_path / "takes", tmp_path / "out"
    takes.mkdir()
    clip = procedural.walk_clip(seconds=30.0).motion
    for index in range(12):
        clip.save(takes / f"walk{index:02d}.bvh")
    # started as an interactive shell starts a job, with Ctrl-C's default: children inherit an ignored
    # SIGINT (a test run started as a background job has it; so does a process whose `main` returned 130)
    process = subprocess.Popen([sys.executable, "-m", "rootmotion", "estimate", str(takes), "-o", str(out), "--jobs", "2"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while time.time() < deadline and process.poll() is None and not (out.exists() and any(out.iterdir())):
        time.sleep(0.01)  # the workers are writing
    process.send_signal(getattr(signal, stop))
    assert process.wait(timeout=60) == 130
    assert process.stderr.read() == "interrupted\n"
    assert not [p for p in out.iterdir() if p.name.startswith(".rootmotion-")]
    for written in out.iterdir():
        rootmotion.load(written)


def test_a_closed_stdout_is_one_line(sample_bvh):
    process = subprocess.Popen([sys.executable, "-m", "rootmotion", "inspect", *[str(sample_bvh)] * 2000],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    process.stdout.readline()
    process.stdout.close()  # as `| head -1` does
    assert process.wait(timeout=60) == 2
    assert process.stderr.read() == "<stdout>: broken pipe (the program reading the output stopped)\n"


# ---------------------------------------------------------------------------------------
# fuzz: headers and counts mutated as well as values

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_BAD_NUMBERS = st.sampled_from(["1e308", "-1e308", "10000001", "nan", "inf", "1e999", "x", "0x10", "--1", "1e-320", "9" * 400])
_NUMBERS = st.integers(0, 15).flatmap(lambda i: _BAD_NUMBERS if i == 0 else st.floats(-1e3, 1e3).map(lambda v: f"{v:.6g}"))
_COUNTS = ["-5", "0", "1e3", "x", "", "9" * 40, "99999999999"]


@st.composite
def bvh_files(draw) -> bytes:
    """A BVH file from drawn parts (a random hierarchy, channel layouts, Frames and Frame
    Time lines that may lie or be absurd, frame lines with the wrong count or giant values,
    any line ends, a BOM), then maybe truncated, concatenated with itself or gzipped."""
    joints = draw(st.integers(1, 4))
    parents = [-1] + [draw(st.integers(0, j - 1)) for j in range(1, joints)]
    layouts = [draw(st.sampled_from([["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"],
                                     ["Zrotation", "Xrotation", "Yrotation"], [], ["Yrotation"], ["Xposition", "Xrotation"]]))
               for _ in range(joints)]

    offsets = _NUMBERS if draw(st.integers(0, 3)) == 0 else st.floats(-100, 100).map(lambda v: f"{v:.6g}")

    def joint(index: int, depth: int) -> list[str]:
        pad = "\t" * depth
        lines = [f"{pad}{'ROOT' if index == 0 else 'JOINT'} j{index}", pad + "{",
                 f"{pad}\tOFFSET {' '.join(draw(offsets) for _ in range(3))}"]
        if layouts[index]:
            lines.append(f"{pad}\tCHANNELS {len(layouts[index])} {' '.join(layouts[index])}")
        for child in (c for c, p in enumerate(parents) if p == index):
            lines += joint(child, depth + 1)
        if index not in parents:
            lines += [f"{pad}\tEnd Site", pad + "\t{", f"{pad}\t\tOFFSET 0 1 0", pad + "\t}"]
        return lines + [pad + "}"]

    channels = sum(map(len, layouts))
    frames = draw(st.integers(0, 6))
    count = draw(st.sampled_from([str(frames)] * 6 + [str(frames + 1), str(max(frames - 1, 0)), *_COUNTS]))
    frame_time = draw(st.sampled_from(["0.0333333"] * 8 + ["0", "-1", "1e-300", "1e300", "nan", "x", "0.001", "100"]))
    values = _NUMBERS if draw(st.integers(0, 2)) == 0 else st.floats(-360, 360).map(lambda v: f"{v:.6g}")
    sizes = [channels] * frames
    if frames and draw(st.integers(0, 3)) == 0:  # one line with a value too many or too few
        sizes[draw(st.integers(0, frames - 1))] += draw(st.sampled_from([-1, 1])) if channels else 1
    rows = [" ".join(draw(st.lists(values, min_size=size, max_size=size))) for size in sizes]
    lines = ["HIERARCHY", *joint(0, 0), "MOTION", f"Frames: {count}", f"Frame Time: {frame_time}", *rows]
    if draw(st.integers(0, 5)) == 0:
        del lines[draw(st.integers(0, len(lines) - 1))]  # a line lost
    end = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    data = (end.join(lines) + end).encode()
    data = (b"\xef\xbb\xbf" if draw(st.booleans()) else b"") + data
    tail = draw(st.sampled_from(["whole"] * 4 + ["truncated", "twice"]))
    if tail == "truncated":
        data = data[: draw(st.integers(0, len(data)))]
    elif tail == "twice":
        data = data + data
    return gzip.compress(data) if draw(st.booleans()) else data


@settings(max_examples=300, deadline=5000, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(bvh_files())
def test_fuzz_every_file_reads_as_a_motion_or_one_input_error(data):
    import tempfile
    import warnings

    from rootmotion.formats.bvh import BVHFrames
    from rootmotion.motion import Motion

    with tempfile.TemporaryDirectory() as folder, warnings.catch_warnings():
        warnings.simplefilter("ignore", rootmotion.InputWarning)
        path = pathlib.Path(folder) / "fuzz.bvh"
        path.write_bytes(data)
        for read in (rootmotion.load, lambda p: list(BVHFrames(p).motions())):
            try:
                result = read(path)
            except InputError as error:
                assert str(error).startswith(str(path)) and "\n" not in str(error), str(error)
                continue
            for motion in result if isinstance(result, list) else [result]:
                assert isinstance(motion, Motion) and motion.num_frames >= 1


def test_asf_and_amc_with_a_byte_order_mark_and_old_mac_line_ends_read_as_they_are(tmp_path):
    from test_asf import TINY_AMC, TINY_ASF

    expected = None
    for name, change in (("plain", lambda t: t.encode()), ("bom-cr", lambda t: b"\xef\xbb\xbf" + t.replace("\n", "\r").encode())):
        folder = tmp_path / name
        folder.mkdir()
        (folder / "tiny.asf").write_bytes(change(TINY_ASF))
        (folder / "tiny.amc").write_bytes(change(TINY_AMC))
        motion = rootmotion.load(folder / "tiny.amc")
        if expected is None:
            expected = motion
        assert motion.num_frames == expected.num_frames and (motion.global_positions() == expected.global_positions()).all()


def test_side_files_are_bounded_too(tmp_path):
    """A joint map or a clip list that is a device or far too large is one line."""
    from rootmotion.datasets.sources import collect_files
    from rootmotion.features.skeletons import load_joint_map

    with pytest.raises(InputError, match="/dev/zero: a device, not a regular file"):
        load_joint_map("/dev/zero")
    (tmp_path / "map.json").write_bytes(b" " * (2 << 20))
    with pytest.raises(InputError, match="map.json: a joint map is larger than 1 MiB"):
        load_joint_map(tmp_path / "map.json")
    (tmp_path / "clips.txt").symlink_to("/dev/zero")
    with pytest.raises(InputError, match="clips.txt: a device, not a regular file"):
        collect_files([str(tmp_path / "clips.txt")])
