"""What every root estimator has, a trained :class:`~.estimator.RootEstimator` and the
baselines alike: the one interface estimation, evaluation and the command line read, so
that none of them guesses at an attribute with a default of its own."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Estimator(Protocol):
    """Features (B, N, C) and a mask (B, N) -> root positions (B, N, 3) in cm, with what
    estimating a whole clip needs to know of the estimator."""

    model_name: str  # the model registered by name, or the baseline's
    joint_names: list[str]  # the skeleton below the root, root first, the features' order
    parents: list[int] | None  # each joint's parent among joint_names; None: not known
    fps: float  # the frame rate the features are made at
    representation: Any  # what the network sees (features.representations); None for a baseline
    bone_lengths: list[float] | None  # cm, the training skeleton's; None where not kept
    offsets: list[list[float]] | None  # its rest pose, cm; None where not kept
    contact_points: list[int] | None  # the joints it also gives a contact logit for; None: no contact outputs
    smoothing: float | str  # the default Gaussian sigma in frames, or "auto" (estimation.stitch)
    plants_feet: bool  # whether estimate() plants the feet by default (estimation.contacts)
    plants_from_contacts: bool  # whether it plants from its contact outputs, not the rule
    floor_in_legs: float | None  # where its training data's feet stood, in leg lengths; None: not known
    ankle_floor_in_legs: float | None  # the same on rigs whose feet end at the ankles; None: floor_in_legs for every rig
    travel_gain: dict[str, Any] | None  # its network's travel calibration (estimation.travel); None: none
    blend: Any  # the learned fusion of the stance foot's steps (models.blend.StepBlend), or None
    licence: str | None  # the training data's terms, which the weights inherit; None: not recorded

    @property
    def window(self) -> int:
        """Frames per window."""
        ...

    def __call__(self, features: Any, mask: Any = None, with_contacts: bool = False) -> Any:
        """Root positions (B, N, 3); ``with_contacts``: and the contact logits (B, N, P), None
        for an estimator without contact outputs."""
        ...
