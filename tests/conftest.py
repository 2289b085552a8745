import os
import pathlib

import numpy as np
import pytest

DATA = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "bandai-namco"
DATA = pathlib.Path(os.environ.get("ROOTMOTION_BANDAI", DATA))

# A small BVH that exercises the awkward parts: mixed Euler orders, a 3-channel and a
# 6-channel joint, position channels in odd order on a non-root joint, an End Site, a
# joint name with a colon and one with a space, tabs and CRLF line ends.
SAMPLE_BVH = (
    "HIERARCHY\r\n"
    "ROOT mixamorig:Hips\r\n"
    "{\r\n"
    "\tOFFSET 0 90 0\r\n"
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n"
    "\tJOINT Left Leg\r\n"
    "\t{\r\n"
    "\t\tOFFSET 10 -40 0\r\n"
    "\t\tCHANNELS 3 Xrotation Yrotation Zrotation\r\n"
    "\t\tEnd Site\r\n"
    "\t\t{\r\n"
    "\t\t\tOFFSET 0 -45 0\r\n"
    "\t\t}\r\n"
    "\t}\r\n"
    "\tJOINT Spine {\r\n"
    "\t\tOFFSET 0 20 0\r\n"
    "\t\tCHANNELS 6 Zposition Xposition Yposition Yrotation Zrotation Xrotation\r\n"
    "\t\tEnd Site\r\n"
    "\t\t{\r\n"
    "\t\t\tOFFSET 0 30 0\r\n"
    "\t\t}\r\n"
    "\t}\r\n"
    "}\r\n"
    "MOTION\r\n"
    "Frames: 3\r\n"
    "Frame Time: 0.0333333\r\n"
    "1 90 2 10 20 30   5 0 0\t0 0 20 15 0 0\r\n"
    "2 91 3 11 21 31 5 1 0 0 0 20 15 2 1\r\n"
    "3 92 4 12 22 32 5 2 0 0 0 20 15 4 2\r\n"
)


@pytest.fixture
def sample_bvh(tmp_path):
    path = tmp_path / "sample.bvh"
    path.write_bytes(SAMPLE_BVH.encode())
    return path


def bandai_files():
    if not DATA.is_dir():
        return []
    return sorted(DATA.glob("dataset-*/*.bvh.gz"))


needs_bandai = pytest.mark.skipif(
    not DATA.is_dir(), reason=f"Bandai-Namco data not found at {DATA} (set ROOTMOTION_BANDAI)"
)


def assert_same_rotation(q1, q2, atol=1e-8):
    q1, q2 = np.asarray(q1), np.asarray(q2)
    err = np.minimum(np.abs(q1 - q2).max(axis=-1), np.abs(q1 + q2).max(axis=-1))
    assert err.max() <= atol, err.max()


def write_tiny_dataset(folder, clips=6, seconds=1.2, fps=30.0):
    """A dataset folder laid out like Bandai-Namco's: clips/, labels.csv, splits/*.txt,
    of procedural walks and runs (known roots, real feet), small enough to train on in seconds."""
    from rootmotion import procedural

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "clips").mkdir(exist_ok=True)
    (folder / "splits").mkdir(exist_ok=True)
    rows, names = ["file,content"], []
    for index in range(clips):
        content = "walk" if index % 2 == 0 else "run"
        speed = 100.0 + 15 * index if content == "walk" else 300.0 + 20 * index
        make = procedural.walk if content == "walk" else procedural.run
        motion = make(seconds=seconds, fps=fps, speed_cm_s=speed)
        name = f"clips/{content}_{index:03d}.bvh"
        motion.save(folder / name)
        rows.append(f"{name},{content}")
        names.append(name)
    (folder / "labels.csv").write_text("\n".join(rows) + "\n")
    (folder / "splits" / "train.txt").write_text("\n".join(names[:-2]) + "\n")
    (folder / "splits" / "val.txt").write_text(names[-2] + "\n")
    (folder / "splits" / "test.txt").write_text(names[-1] + "\n")
    return folder


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    return write_tiny_dataset(tmp_path_factory.mktemp("tiny-data"))


@pytest.fixture(autouse=True)
def _private_cache(tmp_path_factory, monkeypatch):
    """Every test preprocesses into a cache of its own session, never the user's."""
    monkeypatch.setenv("ROOTMOTION_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))
