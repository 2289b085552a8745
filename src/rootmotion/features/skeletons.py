"""Reading one rig with a model trained on another: joints matched by the body's structure.

A model that sees only joint positions (the ``heading`` representation) does not care how a
rig orients its joints, only where the joints are. So a clip on another rig can be fed to
it once every joint the model knows is given a position on the clip's skeleton. Names
differ between rigs (``UpperLeg_L``, ``LeftUpLeg``, ``left_hip``) and so do joint counts
(two spine joints or three), so joints are matched by structure instead:

- the skeleton below the root is cut into chains: the spine (root up to the head), two legs
  (from the root down to the last foot or toe joint) and two arms (from the spine down to
  the wrist, or the hand); sides come from the names (``_L``, ``Left``, ``left_``, ...);
- a model joint takes the position on the clip's matching chain at the same fraction of the
  chain's length: the joint itself where the two chains have as many joints, otherwise a
  point between two joints.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .paper import FOOT_WORDS
from .representations import side_of

HAND_WORDS = ("wrist", "hand")
HEAD_WORDS = ("head",)


@dataclasses.dataclass(frozen=True)
class JointMatch:
    """Model joint i sits at ``(1 - weights[i]) * p[first[i]] + weights[i] * p[second[i]]``."""

    first: np.ndarray
    second: np.ndarray
    weights: np.ndarray

    def apply(self, positions: np.ndarray) -> np.ndarray:
        """Model-joint positions (..., J_model, 3) from clip-joint positions (..., J_clip, 3)."""
        w = self.weights[:, None]
        return (1.0 - w) * positions[..., self.first, :] + w * positions[..., self.second, :]


def _children(parents: list[int]) -> dict[int, list[int]]:
    children: dict[int, list[int]] = {}
    for joint, parent in enumerate(parents):
        children.setdefault(parent, []).append(joint)
    return children


def _has(name: str, words: tuple[str, ...]) -> bool:
    return any(w in name.lower() for w in words)


def _path_down(start: int, children: dict[int, list[int]], names: list[str], words: tuple[str, ...], deepest: bool = True) -> list[int]:
    """From ``start`` down to the deepest (or the first) joint named with ``words`` on one
    path; empty if there is none."""
    def search(joint: int) -> list[int]:
        if not deepest and _has(names[joint], words):
            return [joint]
        best: list[int] = []
        for child in children.get(joint, []):
            below = search(child)
            if len(below) > len(best):
                best = below
        if best:
            return [joint, *best]
        return [joint] if _has(names[joint], words) else []
    return search(start)


def body_chains(names: list[str], parents: list[int]) -> dict[str, list[int]]:
    """Chains of the skeleton below its root (joint 0): spine, leg_left/right, arm_left/right.

    Each chain starts with the joint it hangs from (the root for legs, a spine joint for arms).
    """
    children = _children(parents)
    chains: dict[str, list[int]] = {}
    for child in children.get(0, []):
        leg = _path_down(child, children, names, FOOT_WORDS)
        side = next((side_of(names[j]) for j in leg if side_of(names[j])), None)
        if leg and side and f"leg_{side}" not in chains:
            chains[f"leg_{side}"] = [0, *leg]
    in_legs = {j for key, chain in chains.items() for j in chain[1:]}
    spine = [0, *next((p for c in children.get(0, []) if c not in in_legs and (p := _path_down(c, children, names, HEAD_WORDS))), [])]
    if len(spine) > 1:
        chains["spine"] = spine
    for joint in spine:
        for child in children.get(joint, []):
            if child in spine or child in in_legs:
                continue
            # the wrist, or the first "hand" joint (fingers below it are named Hand... too)
            arm = _path_down(child, children, names, ("wrist",), deepest=False) or _path_down(child, children, names, HAND_WORDS, deepest=False)
            side = next((side_of(names[j]) for j in arm if side_of(names[j])), None)
            if arm and side and f"arm_{side}" not in chains:
                chains[f"arm_{side}"] = [joint, *arm]
    return chains


def _fractions(chain: list[int], lengths: np.ndarray) -> np.ndarray:
    along = np.concatenate([[0.0], np.cumsum(lengths[chain[1:]])])
    return along / max(along[-1], 1e-9)


def match_joints(
    model_names: list[str],
    model_parents: list[int],
    model_lengths: np.ndarray,
    clip_names: list[str],
    clip_parents: list[int],
    clip_lengths: np.ndarray,
) -> JointMatch:
    """Where each model joint sits on the clip's skeleton. ``*_lengths`` are bone lengths
    (each joint's distance from its parent). Raises ValueError naming what cannot be matched."""
    model_chains = body_chains(model_names, model_parents)
    clip_chains = body_chains(clip_names, clip_parents)
    first = np.zeros(len(model_names), dtype=np.int64)
    second = np.zeros(len(model_names), dtype=np.int64)
    weights = np.zeros(len(model_names))
    placed = np.zeros(len(model_names), dtype=bool)
    missing = sorted(set(model_chains) - set(clip_chains))
    if missing:
        raise ValueError(f"the clip's skeleton has no {', '.join(c.replace('_', ' ') for c in missing)} "
                         f"(found: {', '.join(sorted(clip_chains)) or 'nothing'})")
    placed[0] = True  # the root is the root
    for key, chain in model_chains.items():
        source = np.asarray(clip_chains[key])
        joints = chain[1:]  # the joint a chain hangs from is placed by its own chain
        if len(source) == len(chain):
            first[joints], second[joints] = source[1:], source[1:]
        else:
            position = np.interp(_fractions(chain, model_lengths), _fractions(list(source), clip_lengths), np.arange(len(source)))[1:]
            lower = np.minimum(np.floor(position).astype(np.int64), len(source) - 1)
            upper = np.minimum(lower + 1, len(source) - 1)
            first[joints], second[joints] = source[lower], source[upper]
            weights[joints] = position - lower
        placed[joints] = True
    if not placed.all():
        left = [model_names[j] for j in np.flatnonzero(~placed)]
        raise ValueError(f"the model's joints {', '.join(left)} are on no spine, leg or arm chain")
    return JointMatch(first, second, weights)


SEGMENTS = ("legs", "hip width", "spine", "arms")


def body_segments(names: list[str], parents: list[int]) -> np.ndarray:
    """The segment (an index into :data:`SEGMENTS`) of each joint's bone, for drawing body
    proportions segment by segment (:func:`~.paper.scale_bones`).

    Legs are thigh, shank and foot together (the root trajectory scales with them); hip
    width is the root to the hip joints; the spine runs up through the neck and head; arms
    from the collar bone to the hand. Joints off these chains (fingers, toe ends) go with
    their parent; the root's entry is unused.
    """
    segment = np.full(len(names), -1)
    segment[0] = 0
    for key, chain in body_chains(names, parents).items():
        if key.startswith("leg"):
            segment[chain[1]] = 1
            segment[chain[2:]] = 0
        else:
            segment[chain[1:]] = 2 if key == "spine" else 3
    for joint in range(1, len(names)):
        if segment[joint] < 0:
            segment[joint] = segment[parents[joint]]
    return segment
