"""Contacts read from the feet alone against the network's contact outputs, and the default's
shipped fusion told to hold the stance foot wherever they say it is down (docs/measurements.md,
"What contacts can and cannot give"): a :class:`rootmotion.models.footcontacts.FootContacts`
fitted as ``rootmotion fit-contacts`` fits it, on ``--train``; its precision and recall on
each validation set beside the network's; then the whole-clip MSE and sliding with the
fusion's share set to 1 where its probability of the stance point is over ``--above``. (The
fusion refitted on these contacts is ``rootmotion fit-blend --unfamiliar``.)

    python docs/pose_contacts.py [--train bandai-namco,hdm05,cmu-salsa]
        [--sets cmu-dance-fight,hdm05,cmu,bandai-namco] [--above 0.5]
"""

import argparse
import importlib

import numpy as np

from rootmotion.datasets import WindowDataset, preprocess, resolve
from rootmotion.evaluation.evaluate import contact_scores, evaluate, load_any
from rootmotion.features.rigs import rig_of
from rootmotion.training.contacts import fit_foot_contacts

estimate = importlib.import_module("rootmotion.estimation.estimate")  # the package's `estimate` is the function
parser = argparse.ArgumentParser()
parser.add_argument("--train", default="bandai-namco,hdm05,cmu-salsa")
parser.add_argument("--sets", default="cmu-dance-fight,hdm05,cmu,bandai-namco")
parser.add_argument("--above", type=float, default=0.5)
args = parser.parse_args()
estimator = load_any("default")
estimator.foot_contacts = fit_foot_contacts(estimator, args.train.split(","))
learned = estimate.learned_stance


def held_where_down(blend, passed, fps, fallback=False):
    stance, share = learned(blend, passed, fps, fallback)
    down = estimator.foot_contacts.probabilities(passed.feet, passed.leg, fps)
    at_stance = np.minimum(down[:-1], down[1:])[np.arange(len(stance)), stance]
    return stance, np.where(at_stance > args.above, 1.0, share)


for spec in args.sets.split(","):
    windows = WindowDataset(preprocess(resolve(spec, "val"), estimator.fps, progress=False, rig=rig_of(estimator)), estimator.window, 16)
    scores = contact_scores(estimator, windows)
    estimate.learned_stance = held_where_down
    overall = evaluate(estimator, windows, whole_clips=True)["overall"]
    estimate.learned_stance = learned
    print(f"{spec}: contacts, precision / recall: the feet alone {scores['feet_precision']:.3f} / {scores['feet_recall']:.3f}, "
          f"the network's {scores['contact_precision']:.3f} / {scores['contact_recall']:.3f}; held where the feet alone say down "
          f"(p > {args.above}): MSE {overall['mse_cm2']:.2f} cm², sliding {overall['foot_sliding_cm'] / overall['foot_sliding_true_cm']:.2f}x the truth's",
          flush=True)
