import pathlib

import numpy as np
import pytest

from rootmotion import procedural
from rootmotion.errors import InputError
from rootmotion.estimation.fallback import MISSED_CONTACTS, doubt, fall_back, flying, member_spread, misses_contacts, unsure_share
from rootmotion.estimation.flight import ballistic, falls, flights
from rootmotion.motion import GRAVITY_CM_S2
from rootmotion.estimation.options import EstimateOptions

FPS = 60.0


def _contacts(frames: int, up: slice, points: int = 4) -> np.ndarray:
    contacts = np.full((frames, points), 0.9)
    contacts[up] = 0.1
    return contacts


def _jump_heights(frames: int, takeoff: int, landing: int) -> np.ndarray:
    t = np.arange(frames, dtype=np.float64)
    heights = np.full(frames, 95.0)
    inside = (t >= takeoff) & (t <= landing)
    heights[inside] += 0.5 * GRAVITY_CM_S2 / FPS ** 2 * (t[inside] - takeoff) * (landing - t[inside])
    return heights


def test_a_flight_is_a_run_of_frames_with_no_foot_down_whose_heights_fall_under_g():
    heights = _jump_heights(60, 20, 32)
    assert flights(_contacts(60, slice(21, 32)), FPS, heights) == [(20, 32)]
    assert flights(_contacts(60, slice(21, 32)), FPS, np.full(60, 95.0)) == []  # level heights: contacts the network missed
    assert flights(_contacts(60, slice(21, 60)), FPS) == []  # no landing seen
    assert flights(_contacts(60, slice(21, 22)), FPS) == []  # a frame is not a flight
    assert flights(_contacts(120, slice(10, 100)), FPS) == []  # 1.5 s of low contacts: lying, not jumping


def test_falling_heights_are_told_from_a_straight_line():
    assert falls(_jump_heights(30, 0, 29), FPS)
    assert not falls(np.linspace(90.0, 100.0, 30), FPS)
    assert not falls(95.0 - (_jump_heights(30, 0, 29) - 95.0), FPS)  # a dip is not a flight


def test_a_flight_follows_the_parabola_under_g_at_the_clip_rate_and_keeps_its_ends():
    rng = np.random.default_rng(0)
    roots = np.cumsum(rng.normal(size=(60, 3)), axis=0) + [0.0, 95.0, 0.0]
    for fps in (30.0, 60.0, 120.0):
        fallen = ballistic(roots, [(20, 34)], fps, "through")
        np.testing.assert_allclose(np.diff(fallen[20:35, 1], n=2), -GRAVITY_CM_S2 / fps ** 2)  # cm per frame², whatever the rate
        np.testing.assert_allclose(np.diff(fallen[20:35, [0, 2]], n=2, axis=0), 0.0, atol=1e-9)  # constant horizontal speed
        np.testing.assert_allclose(fallen[[20, 34]], roots[[20, 34]])
        np.testing.assert_array_equal(fallen[:20], roots[:20])
        np.testing.assert_array_equal(fallen[35:], roots[35:])


def test_a_flight_at_the_take_off_velocity_moves_the_path_after_landing_with_it():
    roots = np.zeros((40, 3))
    roots[:, 0] = np.arange(40) * 2.0  # 2 cm a frame up to take-off
    roots[20:, 0] = 40.0 + np.arange(20) * 0.5  # the network slows in the air
    fallen = ballistic(roots, [(20, 30)], FPS, "take-off")
    np.testing.assert_allclose(np.diff(fallen[17:31, 0]), 2.0)
    np.testing.assert_allclose(np.diff(fallen[30:, 0]), 0.5)  # after landing, the path's own steps
    np.testing.assert_array_equal(ballistic(roots, [(20, 30)], FPS, "network")[:, 0], roots[:, 0])
    with pytest.raises(ValueError):
        ballistic(roots, [(20, 30)], FPS, "sideways")


class _Members:
    """A stand-in for the learned fusion: members giving fixed shares per step."""

    def __init__(self, shares):
        import torch

        self.shares = torch.tensor(shares, dtype=torch.float32)
        self.members = list(range(len(shares)))

    def member(self, index, features):
        return self.shares[index]


def test_the_fusion_falls_back_on_the_stance_foot_where_its_members_disagree_but_not_in_flight():
    steps = np.zeros((3, 19))
    steps[:, 0], steps[:, 4], steps[:, 7] = 0.9, 2.0, 0.0  # a sure contact, moving under the root, steps agreeing
    blend = _Members([[0.2, 0.9, 0.9], [0.2, 0.2, 0.2]])  # two members: on step 0 they agree, on 1 and 2 they do not
    share, spread = member_spread(blend, steps)
    np.testing.assert_allclose(share, [0.2, 0.55, 0.55], atol=1e-6)
    np.testing.assert_allclose(spread, [0.0, 0.35, 0.35], atol=1e-6)
    contacts = np.full((4, 4), 0.9)
    contacts[2:, :] = 0.1  # step 2 -> 3 is in the air
    fused = unsure_share(blend, steps, contacts, ("spread",))
    assert fused[0] == pytest.approx(0.2) and fused[2] == pytest.approx(0.55, abs=1e-6)  # sure, and in flight: left alone
    assert 0.55 < fused[1] <= 1.0
    np.testing.assert_array_equal(flying(contacts), [False, False, True])


def test_a_pivot_still_under_the_root_is_held_by_the_stance_foot():
    steps = np.zeros((2, 19))
    steps[:, 0] = 0.9
    steps[:, 4] = [0.01, 3.0]  # legs/s of the stance point under the root: a heel turning in place, then a foot pushing off
    unsure = doubt(steps, np.zeros(2), ("pivot",))
    np.testing.assert_allclose(unsure, [1.0, 0.0])
    np.testing.assert_allclose(fall_back(np.array([0.3, 0.3]), unsure, np.array([False, False])), [1.0, 0.3])
    with pytest.raises(ValueError):
        doubt(steps, np.zeros(2), ("hunch",))


def test_unknown_fallback_signals_are_refused_in_one_line():
    with pytest.raises(InputError, match="fallback signals"):
        EstimateOptions(fallback=("spread", "hunch"))
    assert EstimateOptions(fallback=["pivot"]).fallback == ("pivot",)


def test_flight_and_fallback_change_the_default_models_estimate_of_a_run_only_where_they_say():
    from rootmotion import estimate

    clip = procedural.run_clip(seconds=3.0).motion
    plain = estimate(clip, flight=False).root_positions
    flown = estimate(clip).root_positions  # flight is on by default
    unsure = estimate(clip, fallback=True).root_positions
    assert np.isfinite(flown).all() and np.isfinite(unsure).all()
    assert 0.1 < np.abs(flown - plain).max() < 30  # its flights found, the root moved by centimetres, not metres
    assert 0.1 < np.abs(unsure - flown).max() < 100


def test_cmu_train_splits_by_subject_into_salsa_for_training_and_dance_fight_for_validation():
    from rootmotion.datasets import has_splits, resolve
    from rootmotion.datasets.sources import find_named, labels_of

    if find_named("cmu-train") is None:
        pytest.skip("cmu-train data not on this machine")
    held_out, salsa = resolve("cmu-dance-fight", "val"), resolve("cmu-salsa", "train")
    assert held_out and {row["subject"] for row in labels_of(held_out)} == {"94", "135"}
    assert salsa and {row["subject"] for row in labels_of(salsa)} == {"60", "61"}
    assert resolve("cmu-dance-fight", "train") == [] and resolve("cmu-dance-fight", "test") == []
    assert resolve("cmu-salsa", "val") == [] and resolve("cmu-salsa", "test") == []
    assert has_splits("cmu-dance-fight") and all(pathlib.Path(f).is_file() for f in held_out)
    assert sorted(held_out + salsa) == sorted(resolve("cmu-train", "train"))  # the two split cmu-train, sharing no clip


def test_a_stance_foot_held_in_3d_carries_the_root_up_onto_a_box():
    from rootmotion.estimation.ground import held_in_3d

    frames = 40
    feet = np.zeros((frames, 4, 3))
    feet[:, :, 1] = -90.0
    feet[:, 0, 1] = -95.0 + np.clip(np.arange(frames) - 10, 0, 10) * -2.0  # the stance point 20 cm further below the root
    roots = np.tile([0.0, 95.0, 0.0], (frames, 1))  # the network keeps its height
    stance, weight = np.zeros(frames - 1, dtype=int), np.ones(frames - 1)
    held = held_in_3d(roots, roots, feet, stance, weight)
    assert held[-1, 1] - held[0, 1] == pytest.approx(20.0)  # the root rose with the foot that carries it
    np.testing.assert_array_equal(held[:, [0, 2]], roots[:, [0, 2]])
    loose = held_in_3d(roots, roots, feet, stance, np.zeros(frames - 1))  # nothing planted: the network's heights
    np.testing.assert_allclose(loose[:, 1], 95.0)


def test_generalisation_sets_keeps_only_the_sets_of_the_data_named(tmp_path, monkeypatch):
    from rootmotion.cli import main
    from rootmotion.evaluation import generalisation as report

    asked = []
    monkeypatch.setattr(report, "generalisation", lambda model, others, sets, progress: asked.append(sets) or {})
    assert main(["generalisation", "default", "--sets", "bandai-namco", "cmu-dance-fight", "--out", str(tmp_path / "r.md"), "--quiet"]) == 0
    assert [data for _, data, _ in asked[0]] == ["bandai-namco", "bandai-namco", "cmu-dance-fight"]
    assert "--sets bandai-namco cmu-dance-fight" in (tmp_path / "r.md").read_text()
    assert main(["generalisation", "--out", str(tmp_path / "all.md"), "--quiet"]) == 0
    assert asked[1] == list(report.SETS)


def test_a_clip_is_unfamiliar_where_its_feet_show_contacts_the_network_misses():
    network = _contacts(100, slice(40, 60))  # 20 of 100 frames up
    assert not misses_contacts(network, network)
    assert MISSED_CONTACTS < 0.1
    assert not misses_contacts(network, _contacts(100, slice(40, 55)))  # down by the feet alone: 5 frames x 4 points, 5 %
    missed = _contacts(100, slice(40, 60))
    missed[40:60, :2] = 0.9  # one foot down throughout: 20 frames x 2 of 4 points, 10 %
    assert misses_contacts(network, missed)
    assert not misses_contacts(missed, network)  # the network down where the feet are not is not a miss


@pytest.mark.parametrize("clip_name", ["94_04", "135_04"])
def test_the_default_reads_the_feet_alone_on_another_studios_dance_and_karate_and_not_on_a_walk(clip_name):
    from rootmotion import estimate, load
    from rootmotion.datasets.sources import find_named

    folder = find_named("cmu-train")
    if folder is None:
        pytest.skip("cmu-train data not on this machine")
    clip = load(folder / "cmu-daz" / f"{clip_name}.bvh.gz").frames(1, 1201)
    auto = estimate(clip, fps=120, units=1.2791).root_positions
    np.testing.assert_allclose(auto, estimate(clip, fps=120, units=1.2791, unfamiliar=True).root_positions)
    assert not np.allclose(auto, estimate(clip, fps=120, units=1.2791, unfamiliar=False).root_positions)
    walk = procedural.walk(seconds=4.0)
    np.testing.assert_allclose(estimate(walk).root_positions, estimate(walk, unfamiliar=False).root_positions)


def test_the_one_line_result_says_where_the_clips_own_feet_made_it_unfamiliar(tmp_path, capsys):
    """`rootmotion estimate` says so of a karate clip from another studio, where the default
    decided it by the clip's feet, and not where the user asked for it or of a walk."""
    from rootmotion import load
    from rootmotion.cli import UNFAMILIAR_NOTE, main
    from rootmotion.datasets.sources import find_named

    folder = find_named("cmu-train")
    if folder is None:
        pytest.skip("cmu-train data not on this machine")
    karate, walk = tmp_path / "karate.bvh", tmp_path / "walk.bvh"
    load(folder / "cmu-daz" / "135_04.bvh.gz").frames(1, 1201).save(karate)
    procedural.walk(seconds=4.0).save(walk)
    lines = {}
    for name, path, extra in (("auto", karate, []), ("asked", karate, ["--unfamiliar"]), ("walk", walk, [])):
        assert main(["estimate", str(path), "-o", str(tmp_path / f"{name}-root.bvh"), "--quiet", *extra]) == 0
        lines[name] = [line for line in capsys.readouterr().out.splitlines() if " -> " in line]
    assert lines["auto"][0].endswith(UNFAMILIAR_NOTE)
    assert not any(UNFAMILIAR_NOTE in line for line in lines["asked"] + lines["walk"])
