"""Fitting a trained model's contacts from the feet alone
(:class:`rootmotion.models.footcontacts.FootContacts`), after its network and before its
fusion: ours, not the paper's.

The targets are the one contact rule (:func:`rootmotion.features.contacts.contact_labels`)
on the ground truth of the training clips, the inputs the foot points relative to the root
that the estimate has anyway; the clips are cut into chunks of ``CHUNK_S`` seconds, half a
chunk apart, every chunk of every set counting alike (as measured: ``docs/measurements.md``,
"What contacts can and cannot give").
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from ..datasets import preprocess
from ..features.contacts import contact_cues, contact_labels
from ..features.layout import FeatureLayout
from ..features.rigs import rig_of
from ..models.footcontacts import FootContacts
from .blend import training_files

CHUNK_S = 4.0


def contact_chunks(estimator, files: list, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """The cues (chunks, L, C) and the contact labels (chunks, L, F) of every clip of
    ``files`` long enough for a chunk, at the estimator's contact points."""
    clips = preprocess(files, fps, progress=False, rig=rig_of(estimator))
    layout = FeatureLayout.of(estimator.joint_names, estimator.parents, feet=estimator.contact_points)
    length = max(int(round(CHUNK_S * fps)), 2)
    cues, labels = [], []
    for clip in range(len(clips)):
        features, truth = (np.asarray(array, np.float64) for array in clips.clip(clip))
        if len(features) < length:
            continue
        feet = layout.foot_positions(features)
        leg = float(layout.leg_length(features[None])[0])
        clip_cues = contact_cues(feet, leg, fps)
        clip_labels = contact_labels((truth[:, None] + feet)[None], fps, leg)[0].astype(np.float32)
        for first in range(0, len(features) - length + 1, length // 2):
            cues.append(clip_cues[first:first + length])
            labels.append(clip_labels[first:first + length])
    if not cues:
        return np.zeros((0, length, 1), np.float32), np.zeros((0, length, 1), np.float32)
    return np.stack(cues), np.stack(labels)


def fit_foot_contacts(estimator, data: list[str], split: str = "train", clips_per_set: int = 300, epochs: int = 10,
                      seed: int = 0) -> FootContacts:
    """A :class:`FootContacts` for ``estimator`` (which must have contact points), fitted on up
    to ``clips_per_set`` clips (evenly spread) of each of the ``data`` sets' ``split``."""
    if not estimator.contact_points:
        raise ValueError("the model has no contact points to read")
    per_set = []
    for spec in data:
        files = training_files(spec, split, clips_per_set)
        if files:
            per_set.append(contact_chunks(estimator, files, estimator.fps))
    per_set = [found for found in per_set if len(found[0])]
    if not per_set:
        raise ValueError("no training clips long enough to fit the contacts on")
    cues = torch.from_numpy(np.concatenate([c for c, _ in per_set]))
    labels = torch.from_numpy(np.concatenate([l for _, l in per_set]))
    torch.manual_seed(seed)
    detector = FootContacts(points=len(estimator.contact_points))
    flat = cues.reshape(-1, cues.shape[-1])
    detector.mean.copy_(flat.mean(dim=0))
    detector.std.copy_(flat.std(dim=0).clamp_min(1e-6))
    optimizer = torch.optim.Adam(detector.parameters(), 2e-3)
    for _ in range(epochs):
        for batch in torch.randperm(len(cues)).split(64):
            loss = F.binary_cross_entropy_with_logits(detector(cues[batch]), labels[batch])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
    return detector.eval()
