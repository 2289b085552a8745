import torch

from rootmotion.cli import main
from rootmotion.pretrained import SHIPPED


def test_the_open_model_was_trained_and_chosen_on_no_bandai_namco_file():
    """The open model's terms rest on what trained it: its checkpoint lists every file of its
    train and validation splits, and none is Bandai-Namco's (CC BY-NC 4.0)."""
    saved = torch.load(SHIPPED["open"].path(), map_location="cpu", weights_only=True)
    data = saved["estimator"]["training_data"]
    files = data["train"] + data["val"]
    assert data["train"] and data["val"] and "bandai-namco" not in data["data"]
    assert {name.split("/")[0] for name in files} <= {"procedural", "procedural-back", "hdm05", "cmu-train", "cmu"}
    assert not [name for name in files if "bandai" in name.lower() or name.split("/")[-1].startswith("dataset-")]
    assert saved["estimator"]["licence"].startswith("commercial use allowed")


def test_the_default_model_records_its_data_and_its_terms():
    saved = torch.load(SHIPPED["default"].path(), map_location="cpu", weights_only=True)
    assert "bandai-namco" in saved["estimator"]["training_data"]["data"]
    assert saved["estimator"]["licence"].startswith("non-commercial use only")


def test_the_default_model_never_saw_cmus_dance_and_karate_its_held_out_validation_set():
    """cmu-dance-fight (CMU subjects 94 and 135) measures the default on content from a studio
    it was not trained on: none of its clips is in the default's recorded train or val files."""
    data = torch.load(SHIPPED["default"].path(), map_location="cpu", weights_only=True)["estimator"]["training_data"]
    files = data["train"] + data["val"]
    assert "cmu-train" not in data["data"] and any(name.startswith("cmu-salsa/") for name in data["train"])
    assert not [name for name in files if name.split("/")[-1].startswith(("94_", "135_"))]


def test_the_open_model_estimates_out_of_the_box_and_says_its_terms(tmp_path, capsys):
    from rootmotion import procedural

    procedural.walk(seconds=2.0, fps=30.0).save(tmp_path / "walk.bvh")
    assert main(["estimate", str(tmp_path / "walk.bvh"), "--model", "open", "-o", str(tmp_path / "out.bvh")]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first == "model: open (commercial use allowed: CC BY-SA 3.0, with attribution, see rootmotion/pretrained/OPEN_MODEL_CARD.md)"
    assert (tmp_path / "out.bvh").is_file()
