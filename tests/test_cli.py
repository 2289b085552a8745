import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import rootmotion
from rootmotion.cli import main


def test_inspect_text_and_json(sample_bvh, capsys):
    assert main(["inspect", str(sample_bvh)]) == 0
    out = capsys.readouterr().out
    assert "3 frames at 30 fps" in out and "root mixamorig:Hips" in out
    assert main(["inspect", "--json", str(sample_bvh)]) == 0
    (row,) = json.loads(capsys.readouterr().out)
    assert row["frames"] == 3 and row["joints"] == 3 and row["root"] == "mixamorig:Hips"
    assert abs(row["distance_travelled_cm"] - 2 * 2**0.5) < 0.01


def test_inspect_shows_centimetres_whatever_the_files_unit(tmp_path, capsys):
    from rootmotion import procedural
    from rootmotion.units import scaled

    walk = procedural.walk(seconds=1.0)
    walk.save(tmp_path / "cm.bvh")
    scaled(walk, 0.01).save(tmp_path / "m.bvh")
    assert main(["inspect", "--json", str(tmp_path / "cm.bvh"), str(tmp_path / "m.bvh")]) == 0
    in_cm, in_m = json.loads(capsys.readouterr().out)
    assert (in_cm["units"], in_m["units"]) == ("cm", "m")
    assert abs(in_m["skeleton_height_cm"] - in_cm["skeleton_height_cm"]) < 0.1 and in_cm["skeleton_height_cm"] > 100
    assert main(["inspect", str(tmp_path / "m.bvh"), "--units", "cm"]) == 0  # told otherwise: a 1.7-cm body
    assert "(the file in" not in (out := capsys.readouterr().out) and " cm, travelled" in out and "height 1." in out
    from rootmotion.cli import _load_compared

    reference, _, others = _load_compared(str(tmp_path / "cm.bvh"), [str(tmp_path / "m.bvh")])  # what plot and render draw
    np.testing.assert_allclose(others["m.bvh"][1].global_positions(), reference.global_positions(), atol=1e-3)


def test_bad_file_is_one_line_exit_2_and_the_rest_go_on(sample_bvh, tmp_path, capsys):
    bad = tmp_path / "broken.bvh"
    bad.write_text(sample_bvh.read_text().replace("2 91 3", "2 nan 3"))
    assert main(["inspect", str(bad), str(sample_bvh)]) == 2
    captured = capsys.readouterr()
    assert captured.err.strip().count("\n") == 0
    assert str(bad) in captured.err and "line 28" in captured.err
    assert "sample.bvh" in captured.out


def test_console_entry_point_runs(sample_bvh):
    result = subprocess.run([sys.executable, "-m", "rootmotion", "inspect", str(sample_bvh)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "frames" in result.stdout


def test_generate_then_inspect(tmp_path, capsys):
    out = tmp_path / "walk.bvh.gz"
    assert main(["generate", "walk", "-o", str(out), "--seconds", "1", "--fps", "30"]) == 0
    assert main(["inspect", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    (row,) = json.loads(printed[printed.index("["):])
    assert row["frames"] == 31 and row["root"] == "Hips" and row["distance_travelled_cm"] > 100


def test_generate_set_draws_the_kinds_asked_for_and_refuses_unknown_ones(tmp_path, capsys):
    assert main(["generate", "set", "-o", str(tmp_path / "s"), "--clips", "2", "--seconds", "5", "--kinds", "walk-back"]) == 0
    assert sorted(p.name for p in (tmp_path / "s" / "clips").iterdir())[0].startswith("procedural-walk-back-")
    assert "walk-back" in (tmp_path / "s" / "labels.csv").read_text()
    assert main(["generate", "set", "-o", str(tmp_path / "t"), "--kinds", "walk,moonwalk"]) == 2
    assert "unknown kind 'moonwalk'" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()


def test_generate_writes_bvh_and_refuses_what_cannot_hold_its_body(tmp_path, capsys):
    assert main(["generate", "run", "-o", str(tmp_path / "r.npz")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith(f"{tmp_path / 'r.npz'}: generate writes BVH") and not (tmp_path / "r.npz").exists()
    assert main(["generate", "run", "-o", str(tmp_path / "r.bvh"), "--seconds", "1"]) == 0 and (tmp_path / "r.bvh").is_file()


def test_train_and_evaluate_commands(tiny_dataset, tmp_path, capsys):
    run = tmp_path / "run"
    code = main(["train", "--data", str(tiny_dataset), "--window", "32", "--stride", "8", "--batch-size", "4", "--epochs", "1",
                 "--model-option", "hidden=16", "--model-option", "heads=2", "--out", str(run), "--quiet", "--threads", "1"])
    assert code == 0 and (run / "checkpoint.pt").exists()
    capsys.readouterr()
    assert main(["evaluate", str(run), "--data", str(tiny_dataset), "--stride", "8", "--json", "--quiet"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["split"] == "test" and result["parameters"] > 0 and not result["whole_clips"]
    assert main(["evaluate", str(run), "--data", str(tiny_dataset), "--stride", "8", "--json", "--quiet", "--whole-clips",
                 "--no-plant-feet", "--precision", "float32"]) == 0
    whole = json.loads(capsys.readouterr().out)
    assert whole["whole_clips"] and whole["windows"] == result["windows"] and whole["overall"]["mse_cm2"] > 0
    assert main(["evaluate", str(run), "--data", str(tiny_dataset), "--whole-clips", "--precision", "half", "--quiet"]) == 2
    assert main(["evaluate", "kinematic", "--data", str(tiny_dataset), "--window", "32", "--quiet"]) == 0
    assert "kinematic" in capsys.readouterr().out
    assert main(["evaluate", str(tmp_path / "missing"), "--data", str(tiny_dataset), "--quiet"]) == 2


def test_estimate_batch_reports_bad_files_and_goes_on(tiny_dataset, tmp_path, capsys):
    from rootmotion import procedural

    run = tmp_path / "run"
    assert main(["train", "--data", str(tiny_dataset), "--window", "32", "--stride", "8", "--batch-size", "4", "--epochs", "1",
                 "--model-option", "hidden=16", "--model-option", "heads=2", "--out", str(run), "--quiet", "--threads", "1"]) == 0
    folder = tmp_path / "in"
    folder.mkdir()
    procedural.walk(seconds=1.0, fps=30.0).save(folder / "walk.bvh")
    (folder / "broken.bvh").write_text("HIERARCHY\nROOT a\n{\n")
    capsys.readouterr()
    code = main(["estimate", str(folder), "--model", str(run), "-o", str(tmp_path / "out"), "--csv", "--npz"])
    captured = capsys.readouterr()
    errors = [line for line in captured.err.splitlines() if not line.startswith("warning: ")]  # a 1-epoch model's walk may slide
    assert code == 2 and len(errors) == 1 and "broken.bvh" in errors[0]
    assert (tmp_path / "out" / "walk.bvh").exists() and not (tmp_path / "out" / "broken.bvh").exists()
    assert (tmp_path / "out" / "walk.root.csv").read_text().startswith("frame,time_s,x_cm,y_cm,z_cm\n0,")
    estimated = rootmotion.load(tmp_path / "out" / "walk.bvh")
    original = rootmotion.load(folder / "walk.bvh")
    assert estimated.num_frames == original.num_frames
    np.testing.assert_array_equal(estimated.source.values[:, 9:], original.source.values[:, 9:])  # only the root moved
    assert not list((tmp_path / "out").glob("*.part"))


def test_estimate_without_a_shipped_model_says_so(sample_bvh, tmp_path, monkeypatch, capsys):
    import rootmotion.pretrained as pretrained

    monkeypatch.setattr(pretrained, "DEFAULT_CHECKPOINT", tmp_path / "missing" / "default.pt")
    assert main(["estimate", str(sample_bvh)]) == 2
    err = capsys.readouterr().err
    assert "no default model" in err and err.count("\n") == 1
    assert not (sample_bvh.parent / "sample-root.bvh").exists()


def test_estimate_refuses_to_replace_its_input_without_overwrite(tmp_path, capsys):
    from rootmotion import procedural

    clip = tmp_path / "walk.bvh"
    procedural.walk(seconds=1.0, fps=30.0).save(clip)
    before = clip.read_bytes()
    assert main(["estimate", str(clip), "-o", str(clip)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--overwrite" in err and str(clip) in err
    assert main(["estimate", str(clip), "-o", str(tmp_path)]) == 2  # the same file through a folder
    capsys.readouterr()
    assert clip.read_bytes() == before
    assert main(["estimate", str(clip), "-o", str(clip), "--overwrite"]) == 0
    assert clip.read_bytes() != before and rootmotion.load(clip).num_frames == 31
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.bvh"]


def test_bad_values_exit_2_and_write_nothing(sample_bvh, tmp_path, capsys):
    huge = tmp_path / "huge.bvh"
    huge.write_text(sample_bvh.read_text().replace("2 91 3", "2 1e308 3"))
    assert main(["estimate", str(huge), "-o", str(tmp_path / "out.bvh")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "huge.bvh: line 28: value 1e308 is beyond" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["huge.bvh", "sample.bvh"]


def test_a_header_that_lies_warns_once_and_stays_small(tmp_path):
    """Frames: 999999999 over three frame lines: read the lines, one warning, little memory."""
    from rootmotion import procedural

    clip = tmp_path / "walk.bvh"
    procedural.walk(seconds=2.0, fps=30.0).save(clip)
    text = clip.read_text()
    count = next(line for line in text.splitlines() if line.startswith("Frames:"))
    clip.write_text(text.replace(count, "Frames: 999999999"))
    code = ("import sys\nfrom rootmotion import cli\ncode = cli.main(sys.argv[1:])\n"
            "print([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1])\nsys.exit(code)\n")
    result = subprocess.run([sys.executable, "-c", code, "estimate", str(clip), "-o", str(tmp_path / "out.bvh")],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stderr.count("\n") == 1 and result.stderr.startswith(f"warning: {clip}: line ")
    assert "Frames says 999999999 but the file has 61 frame lines" in result.stderr
    assert int(result.stdout.split()[-1]) < 1 << 20  # kB: under 1 GB
    assert rootmotion.load(tmp_path / "out.bvh").num_frames == 61


def test_a_missing_extra_is_named_in_one_line(sample_bvh, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # as if the plot extra were not installed
    assert main(["plot", str(sample_bvh), "-o", str(tmp_path / "out.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'rootmotion[plot]'" in err
    assert not (tmp_path / "out.png").exists()


def test_the_demos_picture_and_video_draw_the_same_clips_in_the_same_colours(tmp_path, monkeypatch):
    """The input, the default model and the baseline, in one order after the truth: clip i
    takes colour i in both (the video drew the model blue, the baseline orange and no input,
    where the picture drew them orange and green)."""
    from rootmotion import demo
    from rootmotion.visualisation import plot, render

    drawn = {}
    monkeypatch.setattr(plot, "plot_clips", lambda truth, others, out, **_: drawn.setdefault("plot", [truth.name, *others]) and out)
    monkeypatch.setattr(render, "render_clips", lambda clips, out, **_: drawn.setdefault("video", list(clips)) and out)
    demo.run_demo(tmp_path, progress=False, procedural_clip=True)
    assert drawn["plot"] == ["ground truth", "input (root removed)", "default model", "kinematic baseline"]
    assert drawn["video"] == drawn["plot"]


def test_demo_writes_everything(tiny_dataset, tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "--data", str(tiny_dataset), "--window", "32", "--stride", "8", "--batch-size", "4", "--epochs", "1",
                 "--representation", "heading", "--model-option", "hidden=16", "--model-option", "heads=2",
                 "--out", str(run), "--quiet", "--threads", "1"]) == 0
    out = tmp_path / "demo"
    assert main(["demo", "--model", str(run), "--out", str(out), "--no-video", "--quiet", "--procedural"]) == 0
    printed = capsys.readouterr().out
    assert "kinematic baseline" in printed and "ground truth" in printed
    report = json.loads((out / "metrics.json").read_text())
    assert set(report["metrics"]) == {"model", "kinematic baseline"}
    for name in ("demo-input.bvh", "demo-truth.bvh", "demo-model.bvh", "demo-kinematic.bvh", "demo.png"):
        assert (out / name).stat().st_size > 0, name
    truth = rootmotion.load(out / "demo-truth.bvh")
    kinematic = rootmotion.load(out / "demo-kinematic.bvh")
    walking = slice(0, 200)  # the walk: planted feet, so the kinematic baseline is exact
    np.testing.assert_allclose(kinematic.global_positions()[walking, 1], truth.global_positions()[walking, 1], atol=0.05)


def test_killed_command_leaves_no_partial_file(tmp_path):
    """SIGTERM while the output is being written: neither it nor its temporary file remains."""
    import signal
    import time

    out = tmp_path / "out"
    out.mkdir()
    marker = tmp_path / "writing"
    code = (
        "import os, sys, time\n"
        "from rootmotion import cli\n"
        "real = os.replace\n"
        "def slow(source, target):\n"
        "    open(sys.argv[2], 'w').close()\n"
        "    time.sleep(30)\n"
        "    real(source, target)\n"
        "os.replace = slow\n"
        "sys.exit(cli.main(['generate', 'walk', '-o', sys.argv[1], '--seconds', '1']))\n"
    )
    process = subprocess.Popen([sys.executable, "-c", code, str(out / "walk.bvh"), str(marker)])
    deadline = time.time() + 60
    while not marker.exists() and time.time() < deadline and process.poll() is None:
        time.sleep(0.05)
    assert marker.exists()
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=30) != 0
    assert list(out.iterdir()) == []


def test_estimate_refuses_clashing_outputs(tmp_path, capsys):
    from rootmotion import procedural

    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        procedural.walk(seconds=0.5, fps=30.0).save(tmp_path / folder / "walk.bvh")
    assert main(["estimate", str(tmp_path / "a"), str(tmp_path / "b"), "-o", str(tmp_path / "out"), "--model", "x"]) == 2
    assert "same output" in capsys.readouterr().err
    assert main(["estimate", str(tmp_path / "a"), str(tmp_path / "b"), "-o", str(tmp_path / "out.bvh"), "--model", "x"]) == 2
    assert "output folder" in capsys.readouterr().err


def test_a_folder_of_folders_keeps_its_subfolders_under_the_output(tmp_path):
    import argparse

    from rootmotion import procedural
    from rootmotion.cli import _inputs_and_targets

    for performer in ("p1", "p2"):  # a take of one name per performer
        (tmp_path / "takes" / performer).mkdir(parents=True)
        procedural.walk(seconds=0.5, fps=30.0).save(tmp_path / "takes" / performer / "take.bvh")
    procedural.walk(seconds=0.5, fps=30.0).save(tmp_path / "takes" / "top.bvh")
    args = argparse.Namespace(inputs=[str(tmp_path / "takes")], out=str(tmp_path / "out"), overwrite=False)
    targets = {pathlib.Path(source).relative_to(tmp_path / "takes"): pathlib.Path(target).relative_to(tmp_path / "out")
               for source, target in _inputs_and_targets(args, "-root")}
    assert targets == {pathlib.Path(p): pathlib.Path(p) for p in ("p1/take.bvh", "p2/take.bvh", "top.bvh")}


def test_estimate_refuses_floor_with_keep_height(tmp_path, capsys):
    from rootmotion import procedural

    procedural.walk(seconds=0.5, fps=30.0).save(tmp_path / "walk.bvh")
    assert main(["estimate", str(tmp_path / "walk.bvh"), "--keep-height", "--floor", "0", "-o", str(tmp_path / "out.bvh")]) == 2
    assert "--floor" in capsys.readouterr().err and not (tmp_path / "out.bvh").exists()


def test_a_shipped_model_is_named_and_an_unknown_name_is_one_line(sample_bvh, capsys):
    from rootmotion.pretrained import SHIPPED

    assert {"default", "open"} <= set(SHIPPED) and SHIPPED["open"].commercial and not SHIPPED["default"].commercial
    assert main(["estimate", str(sample_bvh), "--model", "nonesuch"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nonesuch" in err


@pytest.mark.parametrize("command", [["--help"], ["estimate", "--help"], ["inspect", "CLIP"], ["in-place", "CLIP", "-o", "OUT.bvh"],
                                     ["plot", "CLIP", "-o", "OUT.png"]])
def test_commands_that_run_no_network_do_not_import_torch(command, sample_bvh, tmp_path):
    """Importing torch is most of a command's start-up (seconds on a small machine): a text
    edit, a summary or a picture of files should not pay for it; nor, but for the picture,
    for scipy (half of what was left of ``in-place``'s start-up)."""

    args = [str(sample_bvh) if a == "CLIP" else str(tmp_path / a) if a.startswith("OUT") else a for a in command]
    unwanted = ["torch"] + (["scipy"] if command[0] != "plot" else [])
    script = ("import sys\nfrom rootmotion.cli import main\ntry:\n    code = main(%r)\nexcept SystemExit as exit:\n    code = exit.code\n"
              "imported = [m for m in %r if m in sys.modules]\nassert not imported, f'{imported} imported'\nsys.exit(code)" % (args, unwanted))
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-500:]


def test_every_estimate_names_the_models_terms_in_one_short_line(tmp_path, capsys):
    from rootmotion import procedural
    from rootmotion.pretrained import terms

    procedural.walk(seconds=1.0, fps=30.0).save(tmp_path / "walk.bvh")
    assert main(["estimate", str(tmp_path / "walk.bvh"), "-o", str(tmp_path / "out.bvh")]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first == "model: default (non-commercial use only: CC BY-NC 4.0, see rootmotion/pretrained/MODEL_CARD.md)"
    assert terms("run/best.pt", None) == "its terms are those of the data it was trained on"
    assert terms("run/best.pt", "see the training data's terms") == "see the training data's terms"


def test_every_flag_of_every_command_is_in_the_command_line_docs():
    """docs/command-line.md is where a user looks a flag up: each command's part of it names
    every flag that command takes."""
    import argparse
    import re

    from rootmotion.cli import build_parser

    doc = (pathlib.Path(__file__).parents[1] / "docs" / "command-line.md").read_text()
    parts = {part.split(None, 1)[0]: part for part in doc.split("\n- `rootmotion ")[1:]}
    commands = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices
    missing = [f"{name} {action.option_strings[-1]}" for name, parser in commands.items() for action in parser._actions
               if action.option_strings and "--help" not in action.option_strings
               and not any(re.search(re.escape(flag) + r"(?![\w-])", parts.get(name, "")) for flag in action.option_strings)]
    assert not missing, missing
