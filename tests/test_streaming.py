"""Estimating BVH files a block of frames at a time gives what the whole clip in memory gives."""

import gzip
import pathlib

import numpy as np
import pytest

import rootmotion
from rootmotion import procedural
from rootmotion.estimation import estimate, estimate_file, resolve_estimator
from rootmotion.formats.bvh import BVHFrames, read_bvh


def _long_walk(path, seconds=12.0, fps=60.0):
    clip = procedural.walk_clip(seconds=seconds, fps=fps).motion
    clip.save(path)
    return read_bvh(path)


@pytest.mark.parametrize("fps, suffix", [(60.0, ".bvh"), (30.0, ".bvh.gz")])  # same rate as the model; resampled
def test_streamed_estimate_is_the_whole_clip_estimate(tmp_path, fps, suffix):
    source, target = tmp_path / f"walk{suffix}", tmp_path / f"walk-root{suffix}"
    clip = _long_walk(source, fps=fps)
    model = resolve_estimator(None)  # windows, stitching, planting and smoothing all on
    floor = 0.0 if suffix.endswith(".gz") else None
    written = estimate_file(source, target, model, block_bytes=4000, floor=floor)  # dozens of blocks, windows across them
    with BVHFrames(source, 4000) as frames:
        blocks = sum(1 for _ in frames.blocks())
    assert blocks > 20
    streamed, whole = read_bvh(target), estimate(clip, model, floor=floor)
    np.testing.assert_allclose(streamed.root_positions, whole.root_positions, atol=1e-5)
    np.testing.assert_array_equal(streamed.rotations, clip.rotations)
    np.testing.assert_allclose(written.root_positions, whole.global_positions()[:, whole.root], atol=1e-5)
    assert written.root == "Hips" and written.fps == fps
    # the header and every channel but the root's three positions are the input's own text
    read = lambda path: gzip.decompress(path.read_bytes()) if suffix.endswith(".gz") else path.read_bytes()
    before, after = read(source).split(b"\n"), read(target).split(b"\n")
    head = next(i for i, line in enumerate(before) if line.startswith(b"Frame Time"))
    assert after[: head + 1] == before[: head + 1]
    root_columns = slice(3, 6)  # after joint_Root's 3 rotations
    for old, new in zip(before[head + 1 :: 97], after[head + 1 :: 97]):
        old, new = old.split(), new.split()
        assert old[:3] == new[:3] and old[6:] == new[6:] and old[root_columns] != new[root_columns]


@pytest.mark.parametrize("damage, message", [
    (lambda lines, at: lines.__setitem__(at, lines[at].replace(b" ", b" x", 1)), "not a number"),
    (lambda lines, at: lines.__setitem__(at, lines[at].rsplit(b" ", 1)[0]), "values, expected"),
    (lambda lines, at: lines.__setitem__(-2, lines[-2].rsplit(b" ", 3)[0]), "truncated MOTION"),
    (lambda lines, at: lines.__setitem__(at, b"1e308 " + lines[at].split(b" ", 1)[1]), "beyond"),
])
def test_bad_frames_deep_in_a_file_are_named_and_nothing_is_written(tmp_path, damage, message):
    source, target = tmp_path / "walk.bvh", tmp_path / "out.bvh"
    _long_walk(source)
    lines = source.read_bytes().split(b"\n")
    at = len(lines) - 300
    damage(lines, at)
    source.write_bytes(b"\n".join(lines))
    with pytest.raises(rootmotion.InputError, match=message) as streamed:
        estimate_file(source, target, "default", block_bytes=4000)
    with pytest.raises(rootmotion.InputError) as whole:
        read_bvh(source)
    assert str(streamed.value) == str(whole.value)  # same file, line and problem as the whole-file reader
    assert not target.exists() and list(tmp_path.iterdir()) == [source]


@pytest.mark.parametrize("frames_line", [b"Frames: 999999999", b"Frames: 100", b"Frames: 1000"])
def test_a_frames_count_that_disagrees_reads_the_lines_and_warns(tmp_path, frames_line):
    """More frame lines than Frames says, fewer, or a count no file of this size holds: the
    lines are estimated (through the whole-clip reader, which warns once), as when the
    count is right."""
    source, target, honest = tmp_path / "walk.bvh", tmp_path / "out.bvh", tmp_path / "honest-root.bvh"
    clip = _long_walk(source, seconds=3.0)
    estimate_file(source, honest, "default", block_bytes=4000)
    text = source.read_bytes()
    count = next(line for line in text.split(b"\n") if line.startswith(b"Frames:"))
    source.write_bytes(text.replace(count, frames_line))
    with pytest.warns(rootmotion.InputWarning, match=f"line \\d+: Frames says {frames_line.split()[1].decode()} but the file has {clip.num_frames}"):
        estimate_file(source, target, "default", block_bytes=4000)
    np.testing.assert_array_equal(read_bvh(target).root_positions, read_bvh(honest).root_positions)


def test_a_root_without_position_channels_gets_them(tmp_path):
    source, target = tmp_path / "still.bvh", tmp_path / "still-root.bvh"
    _long_walk(source, seconds=3.0)
    header, frames = source.read_bytes().split(b"MOTION\n", 1)
    lines = header.split(b"\n")  # Hips becomes the ROOT, without joint_Root above it and without translation
    top = next(i for i, line in enumerate(lines) if line.startswith(b"ROOT"))
    hips = next(i for i, line in enumerate(lines) if line.strip() == b"JOINT Hips")
    lines[hips] = b"ROOT Hips"
    lines[hips + 3] = lines[hips + 3].replace(b"CHANNELS 6 Xposition Yposition Zposition", b"CHANNELS 3")
    closing = max(i for i, line in enumerate(lines) if line.strip() == b"}")
    lines = lines[:top] + lines[hips:closing] + lines[closing + 1 :]
    counts, frames = frames.split(b"\n", 2)[:2], frames.split(b"\n", 2)[2]
    rows = [b" ".join(line.split()[6:]) for line in frames.splitlines()]
    source.write_bytes(b"\n".join(lines) + b"MOTION\n" + b"\n".join(counts + rows) + b"\n")
    assert read_bvh(source).root_positions.std(axis=0).max() == 0  # no translation at all
    written = estimate_file(source, target, "default")  # the header changes: estimated in memory
    estimated = read_bvh(target)
    assert estimated.joint_names[estimated.root] == "Hips" and estimated.source.channels[0][:3] == ["Xposition", "Yposition", "Zposition"]
    assert estimated.distance_travelled() > 100  # cm: the walk goes somewhere now
    np.testing.assert_allclose(written.root_positions, estimated.global_positions()[:, 0], atol=1e-5)


def test_interrupted_streaming_leaves_nothing(tmp_path, monkeypatch):
    import rootmotion.formats.bvh as bvh

    source, target = tmp_path / "walk.bvh", tmp_path / "out.bvh.gz"
    _long_walk(source, seconds=6.0)
    written = []

    def splice_then_stop(*args):
        written.append(1)
        if len(written) == 3:  # Ctrl-C with two blocks already in the output
            raise KeyboardInterrupt
        return real(*args)

    real = bvh._splice
    monkeypatch.setattr(bvh, "_splice", splice_then_stop)
    with pytest.raises(KeyboardInterrupt):
        estimate_file(source, target, "default", block_bytes=4000)
    assert list(tmp_path.iterdir()) == [source]


def test_fps_overrides_a_header_that_lies(tmp_path):
    """A 30 fps clip whose header says 60: with fps=30 the estimate is the honest file's, and
    the file written keeps its own header."""
    honest, lying = tmp_path / "honest.bvh", tmp_path / "lying.bvh"
    _long_walk(honest, seconds=4.0, fps=30.0)
    lying.write_bytes(honest.read_bytes().replace(b"Frame Time: 0.03333333", b"Frame Time: 0.01666667"))
    assert read_bvh(lying).fps == 60.0
    estimate_file(honest, tmp_path / "honest-root.bvh", "default", block_bytes=4000)
    estimate_file(lying, tmp_path / "lying-root.bvh", "default", block_bytes=4000, fps=30.0)
    np.testing.assert_allclose(read_bvh(tmp_path / "lying-root.bvh").root_positions, read_bvh(tmp_path / "honest-root.bvh").root_positions,
                               atol=1e-5)
    assert read_bvh(tmp_path / "lying-root.bvh").fps == 60.0


def test_a_rig_without_toes_streams_with_its_end_site_toes(tmp_path):
    """The Daz rig's toes come from its End Sites (features.rigs.toe_tips): on every block
    of a streamed file as in the whole clip."""
    source, target = tmp_path / "daz.bvh", tmp_path / "daz-root.bvh"
    source.write_bytes(gzip.decompress((pathlib.Path(rootmotion.__file__).parent / "data" / "cmu-35_01.bvh.gz").read_bytes()))
    estimate_file(source, target, "default", block_bytes=20000, fps=120.0)  # about 20 frames a block
    whole = estimate(read_bvh(source), "default", fps=120.0)
    np.testing.assert_allclose(read_bvh(target).root_positions, whole.root_positions, atol=1e-4)
