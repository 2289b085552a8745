"""The reader over every real capture file in the shared Bandai-Namco data (skipped without it)."""

import numpy as np
from conftest import DATA, bandai_files, needs_bandai

from rootmotion.datasets import resolve
from rootmotion.formats.bvh import format_bvh, parse_bvh, read_bvh


@needs_bandai
def test_every_file_round_trips():
    files = bandai_files()
    assert len(files) == 2740
    worst = 0.0
    for file in files:
        motion = read_bvh(file)
        assert motion.joint_names[motion.root] == "Hips", file
        again = parse_bvh(format_bvh(motion))
        worst = max(worst, float(np.abs(again.global_positions() - motion.global_positions()).max()))
        np.testing.assert_array_equal(again.source.values, motion.source.values)
    assert worst <= 1e-4


@needs_bandai
def test_standard_split_is_used_by_default():
    sizes = {split: len(resolve(None, split)) for split in ("train", "val", "test")}
    assert sizes == {"train": 2152, "val": 197, "test": 391}
    assert all(p.is_file() for p in resolve(None, "val"))
    assert len(resolve([str(DATA)], None)) == 2740
