import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import torch

from rootmotion.datasets import WindowDataset, preprocess, resolve
from rootmotion.evaluation import evaluate, load_any
from rootmotion.training import TrainConfig, masked_mse, train


def tiny_config(data, out, **changes):
    settings = dict(model="attention", data=[str(data)], window=32, stride=8, batch_size=4, epochs=2,
                    model_options={"hidden": 16, "heads": 2}, out=str(out), threads=1)
    settings.update(changes)
    return TrainConfig(**settings)


def read_steps(run):
    with open(run / "steps.csv", newline="") as handle:
        return [int(row["step"]) for row in csv.DictReader(handle)]


def test_masked_mse_ignores_padding():
    prediction = torch.tensor([[[1.0, 1, 1], [100, 100, 100]]])
    target = torch.zeros(1, 2, 3)
    mask = torch.tensor([[True, False]])
    assert float(masked_mse(prediction, target, mask)) == 1.0


def test_train_writes_run_and_evaluates(tiny_dataset, tmp_path):
    run = train(tiny_config(tiny_dataset, tmp_path / "run"), progress=False)
    for name in ("config.json", "checkpoint.pt", "steps.csv", "metrics.csv", "learning_curve.png", "summary.json"):
        assert (run / name).exists(), name
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "finished" and summary["epochs"] == 2
    assert json.loads((run / "config.json").read_text())["window"] == 32
    rows = list(csv.DictReader(open(run / "metrics.csv")))
    losses = [float(r["train_loss"]) for r in rows]
    assert len(losses) == 2 and losses[1] < losses[0]
    best = torch.load(run / "best.pt", weights_only=True)  # chosen on the validation split
    assert best["val_loss"] == min(float(r["val_loss"]) for r in rows)
    estimator = load_any(str(run))
    from rootmotion.models.baselines import floor_in_legs

    assert estimator.floor_in_legs == pytest.approx(floor_in_legs(preprocess(resolve([str(tiny_dataset)], "train"), 60.0, progress=False)))
    result = evaluate(estimator, WindowDataset(preprocess(resolve([str(tiny_dataset)], "test"), 60.0, progress=False), 32, 8))
    assert result["overall"]["mse_cm2"] > 0 and set(result["per_content"]) == {"run"}
    with pytest.raises(Exception, match="--resume"):
        train(tiny_config(tiny_dataset, run), progress=False)


def test_fractional_epochs_and_gru_clipping(tiny_dataset, tmp_path):
    config = tiny_config(tiny_dataset, tmp_path / "gru", model="gru", epochs=0.5, model_options={"hidden": 16})
    assert config.grad_clip == 5.0
    run = train(config, progress=False)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "finished" and 0 < summary["epochs"] <= 0.75


def test_cosine_schedule_decays_over_the_budget(tiny_dataset, tmp_path):
    run = train(tiny_config(tiny_dataset, tmp_path / "cosine", epochs=3, lr_schedule="cosine"), progress=False)
    with open(run / "steps.csv", newline="") as handle:
        rates = [float(row["lr"]) for row in csv.DictReader(handle)]
    assert rates[0] == pytest.approx(1e-3) and rates[-1] < 0.05 * rates[0]
    assert all(later <= earlier for earlier, later in zip(rates, rates[1:]))
    constant = train(tiny_config(tiny_dataset, tmp_path / "constant", epochs=1), progress=False)
    with open(constant / "steps.csv", newline="") as handle:
        assert {float(row["lr"]) for row in csv.DictReader(handle)} == {1e-3}
    with pytest.raises(ValueError, match="unknown lr_schedule"):
        tiny_config(tiny_dataset, tmp_path / "bad", lr_schedule="step")


def test_sliding_loss_follows_the_evaluation_contact_rule():
    import numpy as np

    from rootmotion import procedural
    from rootmotion.features import foot_joints, motion_features, split_features
    from rootmotion.features.contacts import foot_contacts
    from rootmotion.training.loop import masked_sliding

    clip = procedural.walk_clip(seconds=4.0).motion
    features, truth = motion_features(clip)
    joints = [clip.joint_names[j] for j in clip.descendants()]
    feet = split_features(features, len(joints))[1][None, :, [j - 1 for j in foot_joints(joints)]]
    drifting = truth + np.arange(len(truth))[:, None] * [0.3, 0.0, 0.1]  # cm per frame
    mask = np.ones((1, len(truth)), bool)
    planted = foot_contacts((truth[:, None] + feet[0])[None], clip.fps, 85.0, mask)
    steps = np.diff((drifting[:, None] + feet[0])[..., [0, 2]], axis=0)[None]
    expected = (steps**2).sum(-1)[planted].mean()
    as_torch = lambda array: torch.from_numpy(np.asarray(array, dtype=np.float64))
    loss = masked_sliding(as_torch(drifting[None]), as_torch(truth[None]), as_torch(feet), torch.from_numpy(mask), clip.fps,
                          torch.tensor([85.0], dtype=torch.float64))
    assert planted.sum() > 100 and float(loss) == pytest.approx(expected, rel=1e-9) and expected > 0.05


def test_fine_tuning_starts_from_a_checkpoint(tiny_dataset, tmp_path):
    first = train(tiny_config(tiny_dataset, tmp_path / "first", epochs=3, representation="heading"), progress=False)
    tuned = train(tiny_config(tiny_dataset, tmp_path / "tuned", epochs=1, init_from=str(first), model_options={},
                              foot_sliding_weight=1.0), progress=False)
    config = json.loads((tuned / "config.json").read_text())
    assert config["model_options"]["hidden"] == 16 and config["representation"] == "heading"  # the checkpoint's network
    with open(first / "steps.csv", newline="") as handle:
        first_losses = [float(row["loss"]) for row in csv.DictReader(handle)]
    with open(tuned / "steps.csv", newline="") as handle:
        tuned_first = float(next(csv.DictReader(handle))["loss"])
    assert tuned_first < first_losses[0]  # it did not start from scratch


def test_non_finite_gradient_stops_cleanly(tiny_dataset, tmp_path):
    run = train(tiny_config(tiny_dataset, tmp_path / "nan", lr=1e30, epochs=5), progress=False)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"].startswith("stopped: non-finite gradient"), summary["status"]
    checkpoint = torch.load(run / "checkpoint.pt", weights_only=True)
    assert all(torch.isfinite(v).all() for v in checkpoint["estimator_state"].values())


def _cli(*args):
    return [sys.executable, "-m", "rootmotion", *args]


def test_killed_run_resumes_without_gap(tiny_dataset, tmp_path):
    settings = tiny_config(tiny_dataset, tmp_path / "resume", epochs=6, checkpoint_minutes=0.0).to_dict()
    config_file = tmp_path / "settings.json"
    config_file.write_text(json.dumps(settings))
    run = tmp_path / "resume"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    process = subprocess.Popen(_cli("train", "--config", str(config_file), "--quiet"), env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline:
        if (run / "steps.csv").exists() and len(read_steps(run)) >= 5 and (run / "checkpoint.pt").exists():
            break
        assert process.poll() is None, process.stderr.read().decode()
        time.sleep(0.05)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert not (run / "summary.json").exists()
    done = subprocess.run(_cli("train", "--resume", "--out", str(run), "--quiet"), env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "finished"
    steps = read_steps(run)
    assert steps == list(range(1, summary["steps"] + 1))  # no gap, no repeat
    epochs = [float(r["epoch"]) for r in csv.DictReader(open(run / "metrics.csv"))]
    assert epochs == [1, 2, 3, 4, 5, 6]


def test_ddp_two_processes_gloo(tiny_dataset, tmp_path):
    run = tmp_path / "ddp"
    settings = tiny_config(tiny_dataset, run, epochs=2, device="cpu").to_dict()
    config_file = tmp_path / "ddp.json"
    config_file.write_text(json.dumps(settings))
    command = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2",
               "-m", "rootmotion", "train", "--config", str(config_file), "--quiet"]
    done = subprocess.run(command, env={**os.environ, "OMP_NUM_THREADS": "1"}, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "finished" and summary["world_size"] == 2
    single = json.loads((train(tiny_config(tiny_dataset, tmp_path / "single", epochs=2), progress=False) / "summary.json").read_text())
    assert summary["steps"] * 2 >= single["steps"]  # each rank takes half an epoch's windows
    assert summary["steps"] < single["steps"]


def test_reproduce_writes_the_report(tiny_dataset, tmp_path):
    from rootmotion.evaluation.reproduce import reproduce

    out = reproduce(epochs=1, out=tmp_path / "reports", data=[str(tiny_dataset)], models=["attention"], threads=1, progress=False)
    table = (out / "table1.md").read_text()
    assert "1 epochs per model" in table
    for row in ("proposed (attention)", "static baseline", "kinematic baseline", "ground truth"):
        assert row in table, row
    results = json.loads((out / "results.json").read_text())
    assert [r["model"] for r in results["results"]] == ["attention", "static", "kinematic"]
    assert results["results"][0]["weights"] == "lowest val loss, epoch 1"  # chosen on val, not the last state
    assert (out / "learning_curves.png").stat().st_size > 0 and (out / "trajectories.png").stat().st_size > 0
    # issued again, it reuses the finished run instead of training anew
    before = (out / "runs" / "attention" / "checkpoint.pt").stat().st_mtime_ns
    reproduce(epochs=1, out=out, data=[str(tiny_dataset)], models=["attention"], threads=1, progress=False)
    assert (out / "runs" / "attention" / "checkpoint.pt").stat().st_mtime_ns == before


@pytest.mark.parametrize("augmentation", [dict(augment_yaw=True), dict(augment_tempo=0.3, augment_proportions=0.3, representation="heading")])
def test_augmented_training_runs(tiny_dataset, tmp_path, augmentation):
    run = train(tiny_config(tiny_dataset, tmp_path / "augmented", epochs=1, **augmentation), progress=False)
    config = json.loads((run / "config.json").read_text())
    assert all(config[key] == value for key, value in augmentation.items())
    assert json.loads((run / "summary.json").read_text())["status"] == "finished"


def test_resume_refuses_other_settings(tiny_dataset, tmp_path):
    run = train(tiny_config(tiny_dataset, tmp_path / "run", epochs=1), progress=False)
    with pytest.raises(Exception, match="cannot resume with other settings for: window"):
        train(tiny_config(tiny_dataset, run, epochs=2, window=16), resume=True, progress=False)
    resumed = train(tiny_config(tiny_dataset, run, epochs=2), resume=True, progress=False)  # a larger budget is fine
    assert json.loads((resumed / "summary.json").read_text())["epochs"] == 2


def test_reproduce_needs_a_split(tmp_path, sample_bvh):
    from rootmotion import InputError
    from rootmotion.evaluation.reproduce import reproduce

    with pytest.raises(InputError, match="splits"):
        reproduce(epochs=1, out=tmp_path / "r", data=[str(sample_bvh)], progress=False)


def test_ship_writes_weights_and_a_model_card(tiny_dataset, tmp_path):
    from rootmotion.models.estimator import load_estimator
    from rootmotion.pretrained.ship import ship

    run = train(tiny_config(tiny_dataset, tmp_path / "run", epochs=1, representation="heading"), progress=False)
    shipped = ship(run, [str(tiny_dataset)], tmp_path / "default.pt")
    card = (tmp_path / "MODEL_CARD.md").read_text()
    assert f"- {tiny_dataset} (under its own terms)" in card and "kinematic baseline" in card and "heading" in card
    assert "--whole-clips" in card and card.count("| kinematic baseline |") == 5  # whole clips, per window, per content, two demo clips
    assert load_estimator(shipped).licence.startswith("see the training data's terms")
    assert shipped.stat().st_size < (run / "checkpoint.pt").stat().st_size  # no optimiser state
    estimator = load_estimator(shipped)
    assert estimator.representation.name == "heading" and estimator.bone_lengths


def test_the_card_names_the_sets_its_fusion_was_fitted_on(tiny_dataset, tmp_path):
    """Both shipped models' fusions are fitted on some of their training sets only (where their
    network errs): fit_blend records which in the checkpoint, and the card says them; a fusion
    that records none is said to be fitted on the training sets."""
    from rootmotion.models.estimator import load_estimator
    from rootmotion.pretrained.ship import ship
    from rootmotion.training.blend import fit_blend

    run = train(tiny_config(tiny_dataset, tmp_path / "run", epochs=1, representation="heading", contact_weight=1.0), progress=False)
    estimator = load_estimator(run)
    estimator.blend = fit_blend(estimator, [str(tiny_dataset)], epochs=2)
    fused = tmp_path / "fused.pt"
    torch.save(estimator.checkpoint(), fused)
    assert load_estimator(fused).blend.fitted_on == [tiny_dataset.name]
    estimator.blend.fitted_on = None
    unrecorded = tmp_path / "unrecorded.pt"
    torch.save(estimator.checkpoint(), unrecorded)
    for weights, said in ((fused, f"on the train splits of {tiny_dataset.name}, each set alike"),
                          (unrecorded, "on the training sets' train splits, each set alike")):
        shipped = ship(run, [str(tiny_dataset)], tmp_path / "open.pt", name="open", weights=weights)
        card = shipped.with_name("OPEN_MODEL_CARD.md").read_text()
        assert "- Fusion: " in card and said in card


def test_contact_outputs_are_learnt_beside_the_root(tiny_dataset, tmp_path):
    """--contact-weight widens a trained network by a contact logit per foot point (the root's
    outputs unchanged at the start) and trains it against the one contact rule's labels."""
    from rootmotion.models.estimator import load_estimator

    first = train(tiny_config(tiny_dataset, tmp_path / "first", epochs=2, representation="heading"), progress=False)
    plain = load_estimator(first)
    widened = plain.with_contacts([15, 16, 19, 20])
    features, _, mask = next(iter(torch.utils.data.DataLoader(WindowDataset(preprocess(resolve(str(tiny_dataset), "val"), 30.0), 32, 8),
                                                                batch_size=4)))
    roots, logits = widened(features, mask, with_contacts=True)
    torch.testing.assert_close(roots, plain(features, mask))
    assert logits.shape == (*features.shape[:2], 4) and float(logits.abs().max()) == 0.0
    tuned = train(tiny_config(tiny_dataset, tmp_path / "tuned", epochs=3, init_from=str(first), model_options={}, contact_weight=10.0),
                  progress=False)
    estimator = load_estimator(tuned)
    from rootmotion.features import foot_joints

    assert estimator.contact_points == foot_joints(estimator.joint_names)
    _, logits = estimator(features, mask, with_contacts=True)
    assert float(logits.abs().max()) > 0.0  # learnt


def test_generalisation_report_has_every_row_per_set(tiny_dataset, tmp_path):
    from rootmotion.evaluation.generalisation import format_report, generalisation

    run = train(tiny_config(tiny_dataset, tmp_path / "run", epochs=1, representation="heading", contact_weight=1.0), progress=False)
    results = generalisation(str(run), {"again": str(run)}, sets=[("tiny val", str(tiny_dataset), "val"),
                                                                   ("nowhere", str(tmp_path / "none"), "val")], progress=False)
    rows = results["tiny val"]["rows"]
    assert list(rows) == ["fused, learned (default)", "without flight (--no-flight)", "smoothing the held steps like the rest (before)",
                          "falling back where unsure (--fallback)",
                          *(f"falling back by {label} alone" for label in ("ensemble spread", "pivots", "contacts near 0.5", "steps that disagree")),
                          "fused by the contact rule (before the learned fusion)",
                          "fused, told the floor (as the solver)",
                          "fused, at the network's ground level", "fused, the stance foot held in 3D (--ground stance)",
                          "feet planted by the rule",
                          "network only", "earlier default (rule, 1-frame Gaussian)", "stance-foot solver",
                          "stance-foot solver at the model's floor", "again"]
    assert rows["again"]["overall"]["mse_cm2"] == rows["fused, learned (default)"]["overall"]["mse_cm2"]
    assert rows["feet planted by the rule"]["overall"]["mse_cm2"] != rows["again"]["overall"]["mse_cm2"]
    assert 0 <= results["tiny val"]["contacts"]["contact_precision"] <= 1
    assert "missing" in results["nowhere"]
    text = format_report(results, "rootmotion generalisation x")
    assert "## tiny val" in text and "| stance-foot solver |" in text and "Not on this machine" in text
    content = next(iter(rows["network only"]["per_content"]))
    assert f"| {content} | network only | " in text and f"| {content} | stance-foot solver | " in text  # every measure per content
    from rootmotion.evaluation.generalisation import _cell

    assert [_cell(v) for v in (0.00251, 4.7321, 14323.52)] == ["0.00251", "4.73", "14,323.5"]  # a gesture's digits kept


def test_generalisation_scores_each_model_on_its_own_rig(tiny_dataset, tmp_path, monkeypatch):
    """Two models may match another studio's joints differently: each compared model is
    scored on the clips put onto its own rig, as `rootmotion estimate` would put them."""
    from rootmotion.evaluation import generalisation as module

    run = train(tiny_config(tiny_dataset, tmp_path / "run", epochs=1, representation="heading", contact_weight=1.0), progress=False)
    rigs, preprocess = [], module.preprocess
    monkeypatch.setattr(module, "rig_of", lambda estimator: f"rig of {estimator.model_name} {id(estimator)}")

    def recorded(files, fps, progress=True, rig=None):
        rigs.append(rig)
        return preprocess(files, fps, progress=progress)

    monkeypatch.setattr(module, "preprocess", recorded)
    module.generalisation(str(run), {"again": str(run)}, sets=[("tiny val", str(tiny_dataset), "val")], progress=False)
    assert len(rigs) == 2 and rigs[0] != rigs[1]  # the compared model loaded apart, on its own rig


def test_mirror_augmentation_trains(tiny_dataset, tmp_path):
    run = train(tiny_config(tiny_dataset, tmp_path / "run", epochs=1, representation="heading", augment_mirror=True), progress=False)
    assert json.loads((run / "config.json").read_text())["augment_mirror"] is True


def test_data_shares_draw_each_set_by_its_share():
    import numpy as np

    from rootmotion.training.loop import SetShares

    shares = SetShares([np.arange(90), np.arange(90, 100)], [1.0, 1.0])
    drawn = shares.draw(100, torch.Generator().manual_seed(3))
    assert len(drawn) == 100 and sum(i >= 90 for i in drawn) == 50  # the small set half the epoch
    assert sorted(set(i for i in drawn if i >= 90)) == list(range(90, 100))  # each of its windows, 5 times
    assert all(drawn.count(i) == 5 for i in range(90, 100))
    assert len(set(i for i in drawn if i < 90)) == 50  # the large one cut short, no window twice
    assert drawn == shares.draw(100, torch.Generator().manual_seed(3))
    assert sum(i >= 90 for i in SetShares([np.arange(90), np.arange(90, 100)], [3.0, 0.0]).draw(100, torch.Generator())) == 0
    with pytest.raises(ValueError, match="one share"):
        TrainConfig(data=["a", "b"], data_shares=[1.0])


def test_training_with_data_shares_balances_two_sets(tmp_path):
    from conftest import write_tiny_dataset

    from rootmotion.training.loop import SetShares

    large, small = write_tiny_dataset(tmp_path / "large", clips=8), write_tiny_dataset(tmp_path / "small", clips=4)
    import dataclasses

    config = dataclasses.replace(tiny_config(large, tmp_path / "run", epochs=1), data=[str(large), str(small)], data_shares=[1, 1])
    run = train(config, progress=False)
    assert json.loads((run / "config.json").read_text())["data_shares"] == [1.0, 1.0]
    windows = WindowDataset(preprocess(resolve([str(large), str(small)], "train"), 60.0, progress=False), 32, 8)
    shares = SetShares.of(windows, [resolve([str(large)], "train"), resolve([str(small)], "train")], [1, 1])
    assert [len(m) for m in shares.members] == [len(WindowDataset(preprocess(resolve([str(d)], "train"), 60.0, progress=False), 32, 8))
                                                for d in (large, small)]
    assert sum(len(m) for m in shares.members) == len(windows)


def test_learned_fusion_is_fitted_kept_in_the_checkpoint_and_used(tiny_dataset, tmp_path):
    import numpy as np

    from rootmotion.cli import main
    from rootmotion.estimation import stitched_trajectory
    from rootmotion.estimation.contacts import STEP_FEATURES
    from rootmotion.models.estimator import load_estimator
    from rootmotion.training.blend import blend_data, fit_blend

    run = train(tiny_config(tiny_dataset, tmp_path / "run", epochs=1, representation="heading", contact_weight=1.0), progress=False)
    estimator = load_estimator(run)
    files = resolve([str(tiny_dataset)], "train")
    chunks = blend_data(estimator, files, estimator.fps, margin=7)  # the steps either side its 15-step kernel reads
    assert chunks and chunks[0][0].shape == (74, STEP_FEATURES) and chunks[0][3].shape == (60, 2)
    estimator.blend = fit_blend(estimator, [str(tiny_dataset)], epochs=200)
    assert estimator.blend.config()["kernel"] == 15
    features, stance, network, truth = (torch.tensor(np.stack([c[i] for c in chunks]), dtype=torch.float32) for i in range(4))
    drift = lambda share: float((((share * stance + (1 - share) * network - truth).cumsum(1)) ** 2).sum(-1).mean())
    with torch.no_grad():
        learned = estimator.blend(features)[:, 7:67, None]
    assert 0 <= float(learned.min()) and float(learned.max()) <= 1
    assert drift(learned) < min(drift(torch.zeros_like(learned)), drift(torch.ones_like(learned)), drift(torch.full_like(learned, 0.5)))
    path = tmp_path / "blended.pt"
    torch.save(estimator.checkpoint(), path)
    loaded = load_estimator(path)
    assert loaded.blend is not None and loaded.blend.config() == estimator.blend.config()
    clip = preprocess(resolve([str(tiny_dataset)], "val"), 60.0, progress=False).clip(0)[0]
    learned_path = stitched_trajectory(clip, loaded)
    np.testing.assert_allclose(learned_path, stitched_trajectory(clip, estimator))
    assert not np.allclose(learned_path, stitched_trajectory(clip, loaded, blend=False))  # the rule's ramp instead
    # the command writes the fitted model, the run's own keys kept; a model without contacts is refused
    assert main(["fit-blend", str(run / "best.pt"), "--data", str(tiny_dataset), "--out", str(tmp_path / "cli.pt")]) == 0
    written = torch.load(tmp_path / "cli.pt", weights_only=True)
    assert "blend" in written["estimator"] and "val_loss" in written
    plain = train(tiny_config(tiny_dataset, tmp_path / "plain", epochs=1), progress=False)
    assert main(["fit-blend", str(plain)]) == 2
    assert main(["fit-blend", str(run / "best.pt"), "--kernel", "4"]) == 2  # a kernel without a middle step: one line


def test_contacts_from_the_feet_alone_are_fitted_kept_and_read_by_the_unfamiliar_fusion(tmp_path):
    """fit_foot_contacts learns the contact rule from the feet (far better than the base
    rate's guess on its own clips); with --unfamiliar the estimate's pass reads its
    probabilities in place of the network's and the fusion fitted on them; without, nothing
    changes; the checkpoint keeps both; a model without them refuses --unfamiliar in one line;
    the commands write them, each refusing a model that lacks what it needs."""
    import numpy as np
    import torch.nn.functional as F
    from conftest import write_tiny_dataset

    from rootmotion.cli import main
    from rootmotion.errors import InputError
    from rootmotion.estimation import stitched_trajectory
    from rootmotion.estimation.estimate import network_pass
    from rootmotion.estimation.options import EstimateOptions
    from rootmotion.models.estimator import load_estimator
    from rootmotion.training.blend import fit_blend
    from rootmotion.training.contacts import contact_chunks, fit_foot_contacts

    data = write_tiny_dataset(tmp_path / "data", clips=6, seconds=5.0)  # clips longer than a 4 s chunk
    run = train(tiny_config(data, tmp_path / "run", epochs=1, representation="heading", contact_weight=1.0), progress=False)
    estimator = load_estimator(run)
    cues, labels = contact_chunks(estimator, resolve([str(data)], "train"), estimator.fps)
    assert cues.shape[:2] == labels.shape[:2] == (len(cues), 240) and labels.shape[2] == len(estimator.contact_points)
    detector = fit_foot_contacts(estimator, [str(data)], epochs=150)
    rate = torch.from_numpy(labels).mean()
    with torch.no_grad():
        fitted = F.binary_cross_entropy_with_logits(detector(torch.from_numpy(cues)), torch.from_numpy(labels))
    guess = F.binary_cross_entropy(rate.expand(labels.shape), torch.from_numpy(labels))
    assert float(fitted) < 0.5 * float(guess)
    clip = preprocess(resolve([str(data)], "val"), 60.0, progress=False).clip(0)[0]
    with pytest.raises(InputError, match="fit-contacts"):
        stitched_trajectory(clip, estimator, unfamiliar=True)
    estimator.foot_contacts = detector
    familiar = network_pass(clip, estimator, EstimateOptions(), with_leg=True)
    unfamiliar = network_pass(clip, estimator, EstimateOptions(unfamiliar=True), with_leg=True)
    np.testing.assert_allclose(unfamiliar.contacts, detector.probabilities(unfamiliar.feet, unfamiliar.leg, estimator.fps), atol=1e-6)
    assert not np.allclose(familiar.contacts, unfamiliar.contacts)
    np.testing.assert_array_equal(familiar.roots, unfamiliar.roots)
    estimator.blend = fit_blend(estimator, [str(data)], epochs=5)
    estimator.unfamiliar_blend = fit_blend(estimator, [str(data)], epochs=5, largest_error=1.0, unfamiliar=True)
    path = tmp_path / "with-feet.pt"
    torch.save(estimator.checkpoint(), path)
    loaded = load_estimator(path)
    assert loaded.foot_contacts.config() == detector.config() and loaded.unfamiliar_blend is not None
    np.testing.assert_allclose(stitched_trajectory(clip, loaded, unfamiliar=True), stitched_trajectory(clip, estimator, unfamiliar=True))
    assert not np.allclose(stitched_trajectory(clip, loaded, unfamiliar=True), stitched_trajectory(clip, loaded, unfamiliar=False))
    out = tmp_path / "cli.pt"
    assert main(["fit-blend", str(run / "best.pt"), "--unfamiliar", "--data", str(data), "--out", str(out)]) == 2  # no contacts from the feet yet
    assert main(["fit-contacts", str(run / "best.pt"), "--data", str(data), "--epochs", "1", "--out", str(out)]) == 0
    assert main(["fit-blend", str(out), "--unfamiliar", "--network-error", "1", "--data", str(data)]) == 0
    written = torch.load(out, weights_only=True)
    assert {"foot_contacts", "unfamiliar_blend"} <= set(written["estimator"]) and "blend" not in written["estimator"] and "val_loss" in written
    plain = train(tiny_config(data, tmp_path / "plain", epochs=1), progress=False)
    assert main(["fit-contacts", str(plain)]) == 2


def test_the_fusion_can_be_fitted_on_a_network_that_errs(tiny_dataset, tmp_path):
    """blend_data's made-up drift moves the network's steps by a smooth error whose RMS is
    within the range drawn (a hundredth of the largest to all of it, in legs/s), and leaves
    the stance foot's steps and the truth's as they were."""
    import numpy as np

    from rootmotion.models.estimator import load_estimator
    from rootmotion.training.blend import blend_data, network_error

    error = network_error(600, 60.0, 80.0, 0.5, np.random.default_rng(3))
    speed = np.sqrt((np.diff(error[:, [0, 2]], axis=0) ** 2).sum(axis=1).mean()) * 60.0 / 80.0  # legs/s
    assert 0.005 <= speed <= 0.5 and np.all(error[:, 1] == 0)
    rough = np.abs(np.diff(error[:, 0], n=2)).mean() / np.abs(np.diff(error[:, 0])).mean()
    assert rough < 0.1  # smooth velocities, not white noise (whose second difference is larger than its first)
    run = train(tiny_config(tiny_dataset, tmp_path / "run", epochs=1, representation="heading", contact_weight=1.0), progress=False)
    estimator = load_estimator(run)
    files = resolve([str(tiny_dataset)], "train")
    clean, drifted = blend_data(estimator, files, estimator.fps), blend_data(estimator, files, estimator.fps, largest_error=0.5)
    assert len(clean) == len(drifted)
    for (_, held, network, truth), (_, held_d, network_d, truth_d) in zip(clean, drifted):
        np.testing.assert_array_equal(held, held_d)
        np.testing.assert_array_equal(truth, truth_d)
    assert any(not np.allclose(c[2], d[2]) for c, d in zip(clean, drifted))
