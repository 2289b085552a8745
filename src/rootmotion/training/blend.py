"""Fitting the learned fusion (:class:`rootmotion.models.blend.StepBlend`) of a trained
model, after its network: ours, not the paper's.

The network's whole-clip paths on the training clips (stitched, not smoothed) are cut into
chunks of ``CHUNK_S`` seconds, and the blend is fitted so that the path it makes, each step
``w * stance foot's step + (1 - w) * network's step``, stays on the ground truth's through
each chunk (the squared drift summed over the chunk's steps, plus each step's own error):
a bias of a millimetre a step, which a step's own error hardly sees, is metres a minute.
Every data set counts alike, however many clips it has.

How the chunks, the kernel and the seeds were chosen: ``docs/measurements.md``, "Notes moved from the code".
"""

from __future__ import annotations

import pathlib

import numpy as np
import torch

from ..datasets import preprocess, resolve
from ..estimation.contacts import STEP_FEATURES, stance_steps
from ..estimation.estimate import fusion_inputs, network_pass
from ..estimation.options import EstimateOptions
from ..features.rigs import rig_of
from ..models.blend import StepBlend

CHUNK_S = 1.0
CHUNK_HOP_S = 0.25  # between chunk starts: each step in four chunks


NETWORK_ERROR_SMOOTHING_S = 0.3  # the sigma of the made-up velocity errors (network_error)


def network_error(count: int, fps: float, leg: float, largest: float, rng: np.random.Generator) -> np.ndarray:
    """(count, 3) a made-up horizontal error of a network's root path: smooth velocity errors
    (a Gaussian of ``NETWORK_ERROR_SMOOTHING_S``) whose RMS is drawn log-uniformly from a
    hundredth of ``largest`` (legs/s) to all of it, summed into a drift."""
    from scipy.ndimage import gaussian_filter1d

    velocity = gaussian_filter1d(rng.standard_normal((count, 2)), NETWORK_ERROR_SMOOTHING_S * fps, axis=0, mode="wrap")
    velocity *= largest * 10 ** rng.uniform(-2.0, 0.0) / max(float(np.sqrt((velocity ** 2).sum(axis=1).mean())), 1e-12)
    drift = np.zeros((count, 3))
    drift[:, [0, 2]] = np.cumsum(velocity * leg / fps, axis=0)
    return drift


def blend_data(estimator, files: list, fps: float, margin: int = 0, largest_error: float = 0.0,
               seed: int = 1, unfamiliar: bool = False) -> list[tuple[np.ndarray, ...]]:
    """Per chunk of every clip of ``files``: its steps' features (L + 2 ``margin``, F: the
    steps either side that a blend reading several steps sees, repeated at the clip's ends
    as it pads them in use), the stance foot's steps, the network's and the truth's (L, 2
    each, horizontal). ``largest_error`` (legs/s): the network's path is given a made-up
    drift (:func:`network_error`) first, as large as its errors on capture it never saw,
    which on its own training clips it does not make. ``unfamiliar``: the contacts are the
    estimator's read from the feet alone, as ``EstimateOptions.unfamiliar`` reads them."""
    rng = np.random.default_rng(seed)
    clips = preprocess(files, fps, progress=False, rig=rig_of(estimator))
    length = max(int(round(CHUNK_S * fps)), 2)
    options = EstimateOptions(smoothing=0, plant=True, unfamiliar=unfamiliar)
    chunks = []
    for clip in range(len(clips)):
        features, truth = clips.clip(clip)
        if len(features) <= length:
            continue
        passed = network_pass(features, estimator, options, with_leg=True)
        if largest_error > 0:
            passed = passed._replace(roots=passed.roots + network_error(len(passed.roots), fps, passed.leg, largest_error, rng))
        stance, steps = fusion_inputs(passed, fps)
        padded = np.pad(steps, ((margin, margin), (0, 0)), mode="edge")
        held = stance_steps(passed.feet, stance)[:, [0, 2]]
        network_steps = np.diff(passed.roots, axis=0)[:, [0, 2]]
        true_steps = np.diff(np.asarray(truth, np.float64), axis=0)[:, [0, 2]]
        for first in range(0, len(steps) - length + 1, max(int(round(CHUNK_HOP_S * fps)), 1)):
            part = slice(first, first + length)
            chunks.append((padded[first:first + length + 2 * margin], held[part], network_steps[part], true_steps[part]))
    return chunks


def training_files(spec: str, split: str, count: int) -> list:
    """Up to ``count`` clips of the data set ``spec``'s ``split``, evenly spread over it."""
    files = resolve([spec], split)
    return files[:: max(len(files) // count, 1)][:count]


def fit_blend(estimator, data: list[str], split: str = "train", clips_per_set: int = 500, epochs: int = 60,
              hidden: int = 32, members: int = 3, seed: int = 1, kernel: int = 15, largest_error: float = 0.0,
              unfamiliar: bool = False) -> StepBlend:
    """A :class:`StepBlend` of ``members`` small networks (seeds ``seed``, ``seed + 1``, ...),
    each reading ``kernel`` steps, for ``estimator``, fitted on up to ``clips_per_set`` clips
    (evenly spread) of each of the ``data`` sets' ``split``; ``largest_error`` and ``unfamiliar``: see :func:`blend_data`."""
    per_set = []
    for spec in data:
        files = training_files(spec, split, clips_per_set)
        if files:
            per_set.append(blend_data(estimator, files, estimator.fps, kernel // 2, largest_error, seed, unfamiliar))
    per_set = [chunks for chunks in per_set if chunks]
    if not per_set:
        raise ValueError("no training clips long enough to fit the fusion on")
    features, stance, network, truth = (torch.tensor(np.stack([c[i] for chunks in per_set for c in chunks]), dtype=torch.float32)
                                        for i in range(4))
    weights = torch.cat([torch.full((len(chunks),), 1.0 / len(chunks)) for chunks in per_set])
    weights /= weights.mean()  # every set alike
    blend = StepBlend(STEP_FEATURES, hidden, members, kernel, fitted_on=[pathlib.Path(spec).name for spec in data])
    length, margin = truth.shape[1], kernel // 2
    flat = features[:, margin:margin + length].reshape(-1, STEP_FEATURES)
    blend.mean.copy_(flat.mean(dim=0))
    blend.std.copy_(flat.std(dim=0).clamp_min(1e-6))
    for index in range(members):
        torch.manual_seed(seed + index)
        for layer in blend.members[index].modules():
            if isinstance(layer, (torch.nn.Linear, torch.nn.Conv1d)):
                layer.reset_parameters()
        optimizer = torch.optim.Adam(blend.members[index].parameters(), 3e-3)
        for _ in range(epochs):
            for batch in torch.randperm(len(features)).split(256):
                share = blend.member(index, features[batch])[:, margin:margin + length, None]
                error = share * stance[batch] + (1 - share) * network[batch] - truth[batch]  # (B, L, 2)
                drift = (error.cumsum(dim=1) ** 2).sum(dim=-1).mean(dim=1) / length
                loss = ((drift + (error ** 2).sum(dim=-1).mean(dim=1)) * weights[batch]).mean()
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
    return blend.eval()
