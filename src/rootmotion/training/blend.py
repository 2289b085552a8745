"""Fitting the learned fusion (:class:`rootmotion.models.blend.StepBlend`) of a trained
model, after its network: ours, not the paper's.

The network's whole-clip paths on the training clips (stitched, not smoothed) are cut into
chunks of ``CHUNK_S`` seconds, and the blend is fitted so that the path it makes, each step
``w * stance foot's step + (1 - w) * network's step``, stays on the ground truth's through
each chunk (the squared drift summed over the chunk's steps, plus each step's own error):
a bias of a millimetre a step, which a step's own error hardly sees, is metres a minute.
Every data set counts alike, however many clips it has.

Measured on the three validation sets (whole clips; Bandai-Namco val / HDM05 val / CMU, MSE
cm²), against the contact rule's ramp (6.21 / 85.9 / 382), one perceptron: each step's error
alone, 5.45 / 38.4 / 411 (standing gestures drifting: bye 0.11 against the solver's 0.0025);
with the drift through 1-s chunks laid end to end 4.61 / 38.2 / 337 (seed 0), 3.90 / 36.9 /
329 (seed 1); 0.67-s chunks 4.63 / 41.2 / 326; 2-s and 4-s chunks leave out most of HDM05's
clips (1-2 s long), 62.7 and 99.6 on it; 1-s chunks every 0.5 s 3.41 / 42.3 / 351, every
0.25 s 2.59-3.11 / 34.9-41.3 / 328-360 over three seeds, 64 units 3.15 / 40.5 / 362. The mean
of three (seeds 1-3, chunks every 0.25 s, the default): 2.98 / 36.5 / 360, HDM05's sports 16.0
against one's 15.7-19.4.
"""

from __future__ import annotations

import numpy as np
import torch

from ..datasets import preprocess, resolve
from ..estimation.contacts import STEP_FEATURES, stance_points, stance_steps, step_features
from ..estimation.estimate import network_pass
from ..estimation.options import EstimateOptions
from ..features.rigs import rig_of
from ..models.blend import StepBlend

CHUNK_S = 1.0
CHUNK_HOP_S = 0.25  # between chunk starts: each step in four chunks


def blend_data(estimator, files: list, fps: float) -> list[tuple[np.ndarray, ...]]:
    """Per chunk of every clip of ``files``: its steps' features (L, F), the stance foot's
    steps, the network's and the truth's (L, 2 each, horizontal)."""
    clips = preprocess(files, fps, progress=False, rig=rig_of(estimator))
    length = max(int(round(CHUNK_S * fps)), 2)
    options = EstimateOptions(smoothing=0, plant=True)
    chunks = []
    for clip in range(len(clips)):
        features, truth = clips.clip(clip)
        if len(features) <= length:
            continue
        passed = network_pass(features, estimator, options, with_leg=True)
        stance = stance_points(passed.feet)
        steps = step_features(passed.roots, passed.feet, fps, passed.contacts, passed.leg, stance)
        held = stance_steps(passed.feet, stance)[:, [0, 2]]
        network_steps = np.diff(passed.roots, axis=0)[:, [0, 2]]
        true_steps = np.diff(np.asarray(truth, np.float64), axis=0)[:, [0, 2]]
        for first in range(0, len(steps) - length + 1, max(int(round(CHUNK_HOP_S * fps)), 1)):
            part = slice(first, first + length)
            chunks.append((steps[part], held[part], network_steps[part], true_steps[part]))
    return chunks


def fit_blend(estimator, data: list[str], split: str = "train", clips_per_set: int = 500, epochs: int = 60,
              hidden: int = 32, members: int = 3, seed: int = 1) -> StepBlend:
    """A :class:`StepBlend` of ``members`` perceptrons (seeds ``seed``, ``seed + 1``, ...) for
    ``estimator``, fitted on up to ``clips_per_set`` clips (evenly spread) of each of the
    ``data`` sets' ``split``."""
    per_set = []
    for spec in data:
        files = resolve([spec], split)
        if files:
            files = files[:: max(len(files) // clips_per_set, 1)][:clips_per_set]
            per_set.append(blend_data(estimator, files, estimator.fps))
    per_set = [chunks for chunks in per_set if chunks]
    if not per_set:
        raise ValueError("no training clips long enough to fit the fusion on")
    features, stance, network, truth = (torch.tensor(np.stack([c[i] for chunks in per_set for c in chunks]), dtype=torch.float32)
                                        for i in range(4))
    weights = torch.cat([torch.full((len(chunks),), 1.0 / len(chunks)) for chunks in per_set])
    weights /= weights.mean()  # every set alike
    blend = StepBlend(STEP_FEATURES, hidden, members)
    flat = features.reshape(-1, STEP_FEATURES)
    blend.mean.copy_(flat.mean(dim=0))
    blend.std.copy_(flat.std(dim=0).clamp_min(1e-6))
    length = features.shape[1]
    for index in range(members):
        torch.manual_seed(seed + index)
        for layer in blend.members[index]:
            if isinstance(layer, torch.nn.Linear):
                layer.reset_parameters()
        optimizer = torch.optim.Adam(blend.members[index].parameters(), 3e-3)
        for _ in range(epochs):
            for batch in torch.randperm(len(features)).split(256):
                share = blend.member(index, features[batch])[..., None]
                error = share * stance[batch] + (1 - share) * network[batch] - truth[batch]  # (B, L, 2)
                drift = (error.cumsum(dim=1) ** 2).sum(dim=-1).mean(dim=1) / length
                loss = ((drift + (error ** 2).sum(dim=-1).mean(dim=1)) * weights[batch]).mean()
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
    return blend.eval()
