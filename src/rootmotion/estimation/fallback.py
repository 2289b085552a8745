"""Falling back on the stance foot where the learned fusion does not know (ours).

On capture no one here trained on (ballet's arabesques, a sideways dribble) the fusion gives
the network's steps a share that a foot lock would not: the network travels while a foot
stays down. The fusion's own doubt shows it: its members disagree (:func:`member_spread`),
the stance point's contact probability is near 0.5, or the network's step and the stance
foot's part by more than a body moves under a planted foot; and where the stance point
hardly moves under the root (a pivot about a heel or toe, a relevé) the network's travel
is its own error; where no foot point is down
(flight, :func:`flying`) the stance foot has nothing to say and the fusion is left alone.
Each signal's share of doubt rises linearly between the two ends of its ramp below (the
ends that cost the validation sets least, ``docs/measurements.md``). Off by default: on
every validation set each signal costs MSE, the fusion having been fitted on capture of
the same studios.
"""

from __future__ import annotations

import numpy as np

SPREAD_RAMP = (0.25, 0.4)  # the members' standard deviation of the share: no doubt up to the first, full from the second
NEAR_HALF_RAMP = (0.1, 0.0)  # |probability - 0.5| of the stance point: no doubt from the first, full from the second down
DISAGREE_RAMP = (6.0, 12.0)  # legs/s between the network's step and the stance foot's
PIVOT_RAMP = (0.2, 0.05)  # legs/s of the stance point under the root: no doubt from the first, full from the second down
SIGNALS = ("spread", "near_half", "disagree", "pivot")
USED = ("spread", "pivot")  # those the estimate falls back by (``--fallback``)
FLYING_BELOW = 0.5  # every foot point's contact probability under this: no foot down


MISSED_CONTACTS = 0.08  # of a clip's frames and foot points: down by the feet, not by the network


def missed_share(network: np.ndarray, feet: np.ndarray) -> float:
    """The share of a clip's frames and foot points where the contacts read from the feet
    alone (``feet``, (T, P), :class:`~rootmotion.models.footcontacts.FootContacts`) say down
    and the network's contact probabilities (T, P) say not."""
    return float(((feet > 0.5) & (network <= 0.5)).mean())


def misses_contacts(network: np.ndarray, feet: np.ndarray) -> bool:
    """Whether the network misses the contacts the feet show: its :func:`missed_share` above
    ``MISSED_CONTACTS``. Where it does, the clip is unlike the network's training (Indian
    dance, karate from another studio), and its fusion would trust a network that is lost;
    the threshold: ``docs/measurements.md``, "Unfamiliar by the clip"."""
    return missed_share(network, feet) > MISSED_CONTACTS


def _ramp(values: np.ndarray, ends: tuple[float, float]) -> np.ndarray:
    low, high = ends
    return np.clip((values - low) / (high - low), 0.0, 1.0)


def member_spread(blend, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mean share (S,) of the fusion's members for the step features ``steps`` (S, F)
    and their standard deviation (S,; 0 for a fusion of one member)."""
    import torch

    with torch.inference_mode():
        features = torch.from_numpy(steps).float()
        shares = torch.stack([blend.member(i, features) for i in range(len(blend.members))]).double().numpy()
    return shares.mean(axis=0), shares.std(axis=0)


def flying(contacts: np.ndarray) -> np.ndarray:
    """(T-1,) which steps t -> t+1 have no foot point down at either end, by the network's
    contact probabilities ``contacts`` (T, P)."""
    up = contacts.max(axis=1) < FLYING_BELOW
    return up[:-1] & up[1:]


def doubt(steps: np.ndarray, spread: np.ndarray, signals: tuple[str, ...] = SIGNALS) -> np.ndarray:
    """(S,) how unsure the fusion is of each step, 0-1: the most doubtful of ``signals``
    (:data:`SIGNALS`) read from the step features ``steps`` (laid out as
    :func:`~rootmotion.estimation.contacts.step_features` does) and the members' ``spread``."""
    stance_probability, stance_speed, disagreement = steps[:, 0], steps[:, 4], steps[:, 7]
    found = {"spread": lambda: _ramp(spread, SPREAD_RAMP),
             "near_half": lambda: _ramp(np.abs(stance_probability - 0.5), NEAR_HALF_RAMP),
             "disagree": lambda: _ramp(disagreement, DISAGREE_RAMP),
             "pivot": lambda: _ramp(stance_speed, PIVOT_RAMP)}
    unknown = set(signals) - set(found)
    if unknown:
        raise ValueError(f"unknown doubt signals {sorted(unknown)}: use {', '.join(SIGNALS)}")
    return np.max([found[name]() for name in signals], axis=0) if signals else np.zeros(len(steps))


def fall_back(share: np.ndarray, unsure: np.ndarray, up: np.ndarray) -> np.ndarray:
    """The stance foot's share (S,) moved towards all of the step by the doubt ``unsure``
    (S,), except in the steps ``up`` (S,) where no foot is down."""
    return np.where(up, share, share + unsure * (1.0 - share))


def unsure_share(blend, steps: np.ndarray, contacts: np.ndarray, signals: tuple[str, ...] | None = None) -> np.ndarray:
    """(S,) the learned fusion's share of the stance foot for the step features ``steps``
    (S, F), fallen back on the stance foot by its doubt (:func:`doubt` of ``signals``, None:
    :data:`USED`) outside flight (:func:`flying` of the contact probabilities ``contacts``, (S + 1, P))."""
    share, spread = member_spread(blend, steps)
    return fall_back(share, doubt(steps, spread, USED if signals is None else signals), flying(contacts))
