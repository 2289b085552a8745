"""A trained model with everything needed to use it: normalisation, skeleton, frame rate.

The networks see standardised inputs and predict standardised outputs (network-friendly
scales) of a representation (:mod:`rootmotion.features.representations`), while the
estimator takes the paper's features and maps back to root positions in centimetres, so the training loss is the paper's
MSE on the root position in cm^2. A checkpoint stores the estimator whole: model name and
constructor arguments, weights, normalisation, the features' joint names and the fps.
"""

from __future__ import annotations

import copy
import os
import pickle
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from ..errors import InputError
from ..features.representations import make_representation
from . import build
from .blend import StepBlend
from .footcontacts import FootContacts


class RootEstimator(nn.Module):
    """Features (B, N, C) and mask (B, N) -> root positions (B, N, 3) in centimetres."""

    def __init__(
        self,
        model_name: str,
        model_config: dict[str, Any],
        joint_names: list[str],
        fps: float,
        feature_mean: Tensor,
        feature_std: Tensor,
        target_mean: Tensor,
        target_std: Tensor,
        representation: dict[str, Any] | None = None,
        parents: list[int] | None = None,
        bone_lengths: list[float] | None = None,
        offsets: list[list[float]] | None = None,
        contact_points: list[int] | None = None,
        licence: str | None = None,
        floor_in_legs: float | None = None,
        ankle_floor_in_legs: float | None = None,
        blend: dict[str, int] | None = None,
        foot_contacts: dict[str, int] | None = None,
        unfamiliar_blend: dict[str, int] | None = None,
        travel_gain: dict[str, Any] | None = None,
        training_data: dict[str, list[str]] | None = None,
    ):
        super().__init__()
        self.licence = licence  # one line: the training data's terms, which the weights inherit
        # what the weights were trained and chosen on, where shipped: the data specs and each
        # split's files, relative to their set's folder ({"data": [...], "train": [...], "val": [...]})
        self.training_data = training_data
        # ours: where the training data's feet stood, in leg lengths (models.baselines.floor_in_legs),
        # the floor that planted feet are put on (rootmotion.estimation.contacts.plant_on_contacts)
        self.floor_in_legs = None if floor_in_legs is None else float(floor_in_legs)
        # ours: the same for rigs whose feet end at the ankles (no toe joints: their lowest foot point
        # stands higher, models.baselines.floors_in_legs); None: the one floor for every rig
        self.ankle_floor_in_legs = None if ankle_floor_in_legs is None else float(ankle_floor_in_legs)
        # ours: the learned fusion of the stance foot's steps with the network's (rootmotion.models.blend),
        # fitted after the network (rootmotion.training.blend); None: the contact rule's confidence
        self.blend = None if blend is None else StepBlend(**blend)
        # ours, for content unlike the training data (EstimateOptions.unfamiliar): contacts read from
        # the feet alone (rootmotion.models.footcontacts, fitted by rootmotion.training.contacts) and a
        # fusion that reads them, fitted on the network's paths given a made-up drift (rootmotion.training.blend)
        self.foot_contacts = None if foot_contacts is None else FootContacts(**foot_contacts)
        self.unfamiliar_blend = None if unfamiliar_blend is None else StepBlend(**unfamiliar_blend)
        # ours: the network's travel calibrated to other studios' capture ({"slope", "largest", "fitted_on"},
        # rootmotion.estimation.travel), fitted by rootmotion.training.travel; None: left as it is
        self.travel_gain = travel_gain
        self.model_name = model_name
        self.model = build(model_name, **model_config)
        self.joint_names = list(joint_names)
        self.parents = None if parents is None else [int(p) for p in parents]
        self.bone_lengths = None if bone_lengths is None else [float(b) for b in bone_lengths]  # cm, the training skeleton's
        self.offsets = None if offsets is None else [[float(v) for v in o] for o in offsets]  # its rest pose, cm
        # ours: the joints (features' indices) the network also gives a contact logit for, after the root
        self.contact_points = None if not contact_points else [int(j) for j in contact_points]
        self.representation = make_representation(representation, self.joint_names, self.parents)
        self.fps = float(fps)
        self.register_buffer("feature_mean", torch.as_tensor(feature_mean, dtype=torch.float32))
        self.register_buffer("feature_std", torch.as_tensor(feature_std, dtype=torch.float32).clamp_min(1e-6))
        self.register_buffer("target_mean", torch.as_tensor(target_mean, dtype=torch.float32))
        self.register_buffer("target_std", torch.as_tensor(target_std, dtype=torch.float32).clamp_min(1e-6))

    # sigma, in frames at ``fps``, of the Gaussian that ``estimate`` passes the stitched
    # trajectory through, or "auto": its steps smoothed as much as the body's own jitter
    # asks (rootmotion.estimation.stitch.smooth_like_body)
    smoothing: float | str = "auto"
    # whether ``estimate`` holds the feet this estimator puts on the ground:
    # see rootmotion.estimation.contacts
    plants_feet = True
    # whether a model with contact outputs fuses its path with the stance foot where they
    # say it is down, rather than planting the feet its estimate shows low and slow
    # (rootmotion.estimation.contacts.plant_on_contacts; reports/generalisation.md)
    plants_from_contacts = True

    @property
    def fuses_unfamiliar(self) -> bool:
        """Whether it has what ``EstimateOptions.unfamiliar`` needs: contacts from the feet alone and their fusion."""
        return self.foot_contacts is not None and self.unfamiliar_blend is not None

    @property
    def window(self) -> int:
        return self.model.window

    def forward(self, features: Tensor, mask: Tensor | None = None, with_contacts: bool = False):
        """Root positions (B, N, 3) in cm; ``with_contacts``: and, for a model with
        ``contact_points``, the logit (B, N, P) that each of those joints is planted from
        frame t to t+1 (None for a model without)."""
        inputs, context = self.representation.encode(features, mask)
        normalised = (inputs - self.feature_mean) / self.feature_std
        if mask is not None:
            normalised = normalised.masked_fill(~mask[..., None], 0.0)
        network_dtype = next(self.model.parameters()).dtype  # float32, or another: see with_network_in
        raw = self.model(normalised.to(network_dtype), mask).to(normalised.dtype)
        roots = self.representation.decode(raw[..., :3] * self.target_std + self.target_mean, context)
        if not with_contacts:
            return roots
        return roots, (raw[..., 3:] if self.contact_points else None)

    def with_contacts(self, points: list[int]) -> "RootEstimator":
        """A copy that also predicts contacts of the joints ``points``: its network widened
        by one output per point (the model must take an ``outputs`` option, as the
        attention model does), the root's outputs unchanged."""
        if not hasattr(self.model, "widened"):
            raise ValueError(f"the {self.model_name} model cannot predict contacts (it has no outputs option)")
        other = copy.deepcopy(self)
        other.model = self.model.widened(3 + len(points))
        other.contact_points = [int(j) for j in points]
        return other

    def with_network_in(self, dtype: torch.dtype) -> "RootEstimator":
        """A copy whose network holds its weights in ``dtype`` (inputs, normalisation and
        outputs stay float32). On CPUs that multiply bfloat16 natively this runs faster than
        autocast, which casts the activations around every layer."""
        other = copy.deepcopy(self)
        other.model.to(dtype)
        return other

    def description(self) -> dict[str, Any]:
        """Everything but the weights: enough to rebuild the estimator."""
        return {
            "model_name": self.model_name,
            "model_config": self.model.config(),
            "joint_names": self.joint_names,
            "fps": self.fps,
            "representation": self.representation.config(),
            "parents": self.parents,
            "bone_lengths": self.bone_lengths,
            "offsets": self.offsets,
            **({"contact_points": self.contact_points} if self.contact_points else {}),
            **({"licence": self.licence} if self.licence else {}),
            **({"floor_in_legs": self.floor_in_legs} if self.floor_in_legs is not None else {}),
            **({"ankle_floor_in_legs": self.ankle_floor_in_legs} if self.ankle_floor_in_legs is not None else {}),
            **({"blend": self.blend.config()} if self.blend is not None else {}),
            **({"foot_contacts": self.foot_contacts.config()} if self.foot_contacts is not None else {}),
            **({"unfamiliar_blend": self.unfamiliar_blend.config()} if self.unfamiliar_blend is not None else {}),
            **({"travel_gain": self.travel_gain} if self.travel_gain else {}),
            **({"training_data": self.training_data} if self.training_data else {}),
        }

    def checkpoint(self) -> dict[str, Any]:
        return {"estimator": self.description(), "estimator_state": self.state_dict()}

    @classmethod
    def from_checkpoint(cls, checkpoint: dict[str, Any]) -> "RootEstimator":
        state = checkpoint["estimator_state"]
        estimator = cls(
            **checkpoint["estimator"],
            feature_mean=state["feature_mean"],
            feature_std=state["feature_std"],
            target_mean=state["target_mean"],
            target_std=state["target_std"],
        )
        estimator.load_state_dict(state)
        return estimator.eval()


def check_skeleton(expected: list[str], found: list[str], where: str) -> None:
    """Refuse clips whose skeleton is not the one the estimator was trained on."""
    if expected != found:
        missing = [j for j in expected if j not in found]
        extra = [j for j in found if j not in expected]
        detail = "; ".join(filter(None, [
            f"missing {', '.join(missing)}" if missing else "",
            f"not in the model: {', '.join(extra)}" if extra else "",
        ])) or "same joints in another order"
        raise InputError(f"skeleton does not match the model's ({len(expected)} joints): {detail}", where)


def check_rest_pose(expected: list[list[float]] | None, found: np.ndarray, joint_names: list[str], where: str) -> None:
    """Refuse a rig whose bones point elsewhere at rest than the training rig's: a model that
    reads local rotations would read them in the wrong frames and give garbage."""
    if expected is None:
        return
    expected = np.asarray(expected)
    lengths = np.linalg.norm(expected, axis=-1) * np.linalg.norm(found, axis=-1)
    usable = lengths > 1.0  # bones of at least 1 cm in both rigs
    cosine = np.einsum("ij,ij->i", expected, found)[usable] / lengths[usable]
    off = [joint_names[j] for j in np.flatnonzero(usable)[cosine < np.cos(np.radians(45))]]
    if off:
        raise InputError(
            f"the rig's rest pose is not the model's (the bones of {', '.join(off[:4])}{' ...' if len(off) > 4 else ''} "
            "point elsewhere): this model reads joint rotations, so it only fits its own rig; "
            "use a model trained with --representation heading", where)


def load_estimator(path: str | os.PathLike, device: str | torch.device = "cpu") -> RootEstimator:
    """A :class:`RootEstimator` from a checkpoint file, or from a run folder's checkpoint."""
    path = os.fspath(path)
    if os.path.isdir(path):
        path = os.path.join(path, "checkpoint.pt")
    try:
        checkpoint = torch.load(path, map_location=device, weights_only=True)
        return RootEstimator.from_checkpoint(checkpoint).to(device)
    except FileNotFoundError:
        raise InputError("no such checkpoint", path) from None
    except (KeyError, RuntimeError, ValueError, OSError, EOFError, pickle.UnpicklingError) as error:
        raise InputError(f"not a rootmotion checkpoint ({type(error).__name__}: {str(error)[:80]})", path) from None
