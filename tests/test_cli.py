import json
import subprocess
import sys

import numpy as np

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
    assert code == 2 and "broken.bvh" in captured.err and captured.err.count("\n") == 1
    assert (tmp_path / "out" / "walk.bvh").exists() and not (tmp_path / "out" / "broken.bvh").exists()
    assert (tmp_path / "out" / "walk.root.csv").read_text().startswith("frame,time_s,x_cm,y_cm,z_cm\n0,")
    estimated = rootmotion.load(tmp_path / "out" / "walk.bvh")
    original = rootmotion.load(folder / "walk.bvh")
    assert estimated.num_frames == original.num_frames
    np.testing.assert_array_equal(estimated.source.values[:, 9:], original.source.values[:, 9:])  # only the root moved
    assert not list((tmp_path / "out").glob("*.part"))


def test_estimate_without_a_shipped_model_says_so(sample_bvh, capsys):
    import rootmotion.pretrained as pretrained

    if pretrained.DEFAULT_CHECKPOINT.exists():
        return
    assert main(["estimate", str(sample_bvh)]) == 2
    assert "no default model" in capsys.readouterr().err


def test_demo_writes_everything(tiny_dataset, tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "--data", str(tiny_dataset), "--window", "32", "--stride", "8", "--batch-size", "4", "--epochs", "1",
                 "--representation", "heading", "--model-option", "hidden=16", "--model-option", "heads=2",
                 "--out", str(run), "--quiet", "--threads", "1"]) == 0
    out = tmp_path / "demo"
    assert main(["demo", "--model", str(run), "--out", str(out), "--no-video", "--quiet"]) == 0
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


def test_estimate_refuses_floor_with_keep_height(tmp_path, capsys):
    from rootmotion import procedural

    procedural.walk(seconds=0.5, fps=30.0).save(tmp_path / "walk.bvh")
    assert main(["estimate", str(tmp_path / "walk.bvh"), "--keep-height", "--floor", "0", "-o", str(tmp_path / "out.bvh")]) == 2
    assert "--floor" in capsys.readouterr().err and not (tmp_path / "out.bvh").exists()
