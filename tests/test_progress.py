"""A folder of files shows its progress on a terminal, and nothing of it elsewhere."""

import sys

import pytest

from rootmotion import procedural
from rootmotion.cli import main


@pytest.fixture
def folder(tmp_path):
    for index in range(3):
        procedural.walk_clip(seconds=1.0).motion.save(tmp_path / f"walk{index}.bvh")
    return tmp_path


@pytest.mark.parametrize("quiet", [False, True])
def test_a_folder_shows_files_done_and_time_left_on_a_terminal(folder, tmp_path_factory, capsys, monkeypatch, quiet):
    monkeypatch.setattr(sys.stdout, "isatty", lambda: True)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    out = tmp_path_factory.mktemp("out")
    assert main(["in-place", str(folder), "-o", str(out), *(["--quiet"] if quiet else [])]) == 0
    captured = capsys.readouterr()
    assert captured.out.count(" -> ") == 3  # each file still said, above the bar
    if quiet:
        assert "3/3" not in captured.err
    else:
        assert "3/3" in captured.err and "<00:00" in captured.err  # files done, time left


def test_no_progress_bar_when_not_on_a_terminal(folder, tmp_path_factory, capsys):
    assert main(["in-place", str(folder), "-o", str(tmp_path_factory.mktemp("out"))]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out.count(" -> ") == 3
