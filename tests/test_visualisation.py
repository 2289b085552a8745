"""plot and render: pictures and videos that are written whole (or not at all) and show something."""

import os

import numpy as np
import pytest
from PIL import Image

from rootmotion import procedural
from rootmotion.cli import main
from rootmotion.visualisation import plot, render

SIZE = (320, 180)


@pytest.fixture(scope="module")
def walk():
    return procedural.walk(seconds=1.0, fps=30.0)


def drifting(motion, cm_per_s=60.0):
    """A stand-in for an estimate: the same clip with its root pushed sideways, more and more."""
    t = np.arange(motion.num_frames) / motion.fps
    roots = motion.root_positions.copy()
    roots[:, 0] += cm_per_s * t
    roots[:, 1] -= 5 * t
    return motion.replace(root_positions=roots, name="drifting")


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".rootmotion-") or ".part" in p.name)


def test_plot_writes_a_png_with_content(walk, tmp_path):
    out = tmp_path / "plot.png"
    assert plot.plot_clips(walk, {"drifting": drifting(walk)}, out, title="walk") == out
    image = np.asarray(Image.open(out).convert("RGB"), dtype=np.float64)
    assert image.shape == (750, 1300, 3)
    assert image.std() > 20  # not blank
    assert leftovers(tmp_path) == []


def test_plot_resamples_other_frame_rates_and_says_so(walk, tmp_path):
    faster = procedural.walk(seconds=1.0, fps=60.0)
    aligned, note = plot.align(walk, faster)
    assert aligned.num_frames == walk.num_frames and aligned.fps == walk.fps
    assert "resampled from 61 frames at 60 fps" == note
    assert plot.align(walk, walk) == (walk, "")
    assert plot.plot_clips(walk, {"60 fps": faster}, tmp_path / "plot.svg").stat().st_size > 1000


def test_plot_rejects_unknown_formats(walk, tmp_path):
    with pytest.raises(plot.InputError, match="unknown image format"):
        plot.plot_clips(walk, {}, tmp_path / "plot.xyz")
    assert list(tmp_path.iterdir()) == []


def test_planted_feet_and_sliding(walk):
    feet = plot.foot_joints(walk)
    assert [walk.joint_names[j] for j in feet] == ["Foot_L", "Toes_L", "Foot_R", "Toes_R"]
    planted = plot.planted(walk, walk.global_positions(), feet)
    assert 0.2 < planted.mean() < 0.9  # a walk plants each foot for a good part of the time
    times = np.arange(walk.num_frames) / walk.fps
    same, slides = render._prepare_clips(["a", "b"], [walk, walk], times), render._prepare_clips(["a", "b"], [walk, drifting(walk)], times)
    assert sum(len(s) for s in same[1].sliding) == 0
    assert sum(len(s) for s in slides[1].sliding) > 10


def gif_frames(path):
    with Image.open(path) as image:
        return image.n_frames, image.size


def umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@pytest.mark.parametrize("layout", ["overlay", "side"])
def test_render_gif_and_mp4(walk, tmp_path, layout):
    import imageio_ffmpeg

    motions = {"walk": walk, "drifting": drifting(walk)}
    gif = render.render_clips(motions, tmp_path / "clip.gif", layout=layout, progress=False, size=SIZE)
    frames, size = gif_frames(gif)
    assert size == SIZE and abs(frames - walk.num_frames) <= 1
    mp4 = render.render_clips(motions, tmp_path / "clip.mp4", layout=layout, progress=False, size=SIZE)
    assert mp4.stat().st_size > 1000
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(mp4))
    assert abs(frames - walk.num_frames) <= 1 and abs(seconds - walk.num_frames / 30) < 0.1
    assert leftovers(tmp_path) == []
    assert mp4.stat().st_mode & 0o777 == gif.stat().st_mode & 0o777 == 0o666 & ~umask()  # not a temporary file's 0600


def test_render_frame_rate_is_capped_and_the_longest_clip_sets_the_length(tmp_path):
    long, short = procedural.walk(seconds=1.0, fps=60.0), procedural.walk(seconds=0.5, fps=60.0)
    assert render.output_fps([long]) == 30.0
    assert render.output_fps([procedural.walk(seconds=0.2, fps=50.0)]) == 25.0
    out = render.render_clips({"short": short, "long": long}, tmp_path / "clip.gif", progress=False, size=SIZE)
    frames, _ = gif_frames(out)
    assert abs(frames - 31) <= 1


def test_rendered_frames_show_a_person(walk, tmp_path):
    """The body stands upright in the picture and fills a fair part of its height."""
    times = np.arange(walk.num_frames) / walk.fps
    clips = render._prepare_clips(["walk"], [walk], times)
    camera = render._make_camera(clips, 30.0, 16 / 9)
    for k in (0, len(times) // 2, len(times) - 1):
        xy, depth = camera.project(clips[0].positions[clips[0].frames[k]], k)
        assert (depth > 0).all() and (np.abs(xy[:, 0]) < 16 / 9).all() and (np.abs(xy[:, 1]) < 1).all()
        head, toes = xy[walk.index("Head"), 1], xy[walk.index("Toes_L"), 1]
        assert head - toes > 0.8  # upright, and over 40 % of the picture's height
        # the camera sees the clip's right side (it walks towards +Z, its left is +X): not mirrored
        assert depth[walk.index("UpperArm_R")] < depth[walk.index("UpperArm_L")]


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_interrupted_render_leaves_nothing_behind(walk, tmp_path, monkeypatch, suffix):
    drawn = []
    draw = render._draw_frame

    def interrupt_after_three(scene, k, trail_seconds):
        if len(drawn) == 3:
            raise KeyboardInterrupt
        drawn.append(k)
        draw(scene, k, trail_seconds)

    monkeypatch.setattr(render, "_draw_frame", interrupt_after_three)
    out = tmp_path / f"clip{suffix}"
    with pytest.raises(KeyboardInterrupt):
        render.render_clips({"walk": walk}, out, progress=False, size=SIZE)
    assert drawn == [0, 1, 2]
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def clip_files(walk, tmp_path):
    reference, estimate = tmp_path / "walk.bvh", tmp_path / "estimate.bvh"
    walk.save(reference)
    drifting(walk).save(estimate)
    return reference, estimate


def test_cli_plot_and_render(clip_files, tmp_path, capsys):
    reference, estimate = clip_files
    png, mp4 = tmp_path / "plot.png", tmp_path / "clip.mp4"
    assert main(["plot", str(reference), "--compare", str(estimate), "-o", str(png), "--title", "walk"]) == 0
    assert main(["render", str(reference), "--compare", str(estimate), "-o", str(mp4), "--quiet", "--layout", "side"]) == 0
    assert png.stat().st_size > 1000 and mp4.stat().st_size > 1000
    assert capsys.readouterr().out.split() == [str(png), str(mp4)]


@pytest.mark.parametrize("command", ["plot", "render"])
def test_cli_bad_input_is_one_line_exit_2(clip_files, tmp_path, capsys, command):
    reference, _ = clip_files
    out = str(tmp_path / ("out.png" if command == "plot" else "out.gif"))
    broken = tmp_path / "broken.bvh"
    broken.write_text("not a motion\n")
    for argv in ([str(tmp_path / "missing.bvh"), "-o", out], [str(reference), "--compare", str(broken), "-o", out]):
        assert main([command, *argv]) == 2
        error = capsys.readouterr().err
        assert error.strip() and error.strip().count("\n") == 0
        assert "missing.bvh" in error or "broken.bvh" in error
    wrong = str(tmp_path / ("out.txt"))
    assert main([command, str(reference), "-o", wrong]) == 2
    assert "format" in capsys.readouterr().err
    assert not (tmp_path / "out.png").exists() and not (tmp_path / "out.gif").exists()


def test_cli_render_names_joints_that_differ_but_plot_needs_only_the_root(clip_files, sample_bvh, tmp_path, capsys):
    reference, _ = clip_files
    assert main(["render", str(reference), "--compare", str(sample_bvh), "-o", str(tmp_path / "x.gif"), "--quiet"]) == 2
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0 and "sample.bvh" in error and "joints differ" in error and "Hips" in error
    assert main(["plot", str(reference), "--compare", str(sample_bvh), "-o", str(tmp_path / "x.png")]) == 0
