"""A folder estimated by worker processes: the same bytes as one process, bad files skipped,
nothing half-written when stopped."""

import signal
import subprocess
import sys
import time

import pytest

from rootmotion import procedural
from rootmotion.cli import main


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    takes = tmp_path_factory.mktemp("takes")
    for seed, kind in enumerate(["walk_clip", "run_clip", "walk_clip", "run_clip"]):
        getattr(procedural, kind)(seconds=4.0, fps=[60.0, 30.0][seed % 2], seed=seed).motion.save(takes / f"{seed}-{kind}.bvh")
    (takes / "2-broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n")
    return takes


def test_workers_write_what_one_process_writes_and_skip_a_bad_file(folder, tmp_path, capsys):
    codes, printed = {}, {}
    for jobs in (1, 2):
        codes[jobs] = main(["estimate", str(folder), "-o", str(tmp_path / f"jobs{jobs}"), "--jobs", str(jobs), "--csv"])
        printed[jobs] = capsys.readouterr()
    assert codes == {1: 2, 2: 2}  # the broken file fails in both, and the others are written
    assert printed[1].out == printed[2].out.replace("jobs2", "jobs1")
    assert "2-broken.bvh" in printed[2].err and printed[2].err == printed[1].err
    written = {jobs: sorted(p.name for p in (tmp_path / f"jobs{jobs}").iterdir()) for jobs in (1, 2)}
    assert written[1] == written[2] and len(written[1]) == 8  # four clips and their csv
    for name in written[1]:
        assert (tmp_path / "jobs1" / name).read_bytes() == (tmp_path / "jobs2" / name).read_bytes(), name


def test_a_stopped_folder_leaves_no_partial_file(tmp_path):
    """SIGTERM to the command while its workers estimate: it stops before the end, and every
    file left is whole (no part files; each output reads)."""
    takes, out = tmp_path / "takes", tmp_path / "out"
    takes.mkdir()
    clip = procedural.walk_clip(seconds=30.0).motion
    for index in range(40):  # far more than the time to the signal allows
        clip.save(takes / f"walk{index:02d}.bvh")
    process = subprocess.Popen([sys.executable, "-m", "rootmotion.cli", "estimate", str(takes), "-o", str(out), "--jobs", "2"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and process.poll() is None and not (out.exists() and any(out.iterdir())):
        time.sleep(0.01)  # the workers have begun writing
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=60) == 130 and "interrupted" in process.stderr.read()
    left = list(out.iterdir())
    assert len([p for p in left if not p.name.startswith(".")]) < 40
    assert not [p for p in left if p.name.startswith(".rootmotion-")]
    for written in left:
        assert main(["inspect", str(written)]) == 0  # whole files only: a truncated one fails to read


def test_main_in_process_gives_back_the_signal_handlers_it_changed(monkeypatch, tmp_path):
    """An interrupted command ignores a second Ctrl-C while it says so; a caller running
    ``main`` in its own process gets its own handlers back after it returns."""
    import rootmotion.cli as cli

    def interrupted(args):
        raise KeyboardInterrupt

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    monkeypatch.setattr(cli, "_inspect", interrupted)
    assert cli.main(["inspect", str(tmp_path / "any.bvh")]) == 130
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
