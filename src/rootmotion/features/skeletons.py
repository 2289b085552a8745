"""Reading one rig with a model trained on another: joints matched by the body's structure.

A model that sees only joint positions (the ``heading`` representation) does not care how a
rig orients its joints, only where the joints are. So a clip on another rig can be fed to
it once every joint the model knows is given a position on the clip's skeleton. Names
differ between rigs (``UpperLeg_L``, ``LeftUpLeg``, ``lThigh``, ``lfemur``, ``thigh_l``,
``thigh.L``, ``Bip01 L Thigh``, ``left_hip``) and so do joint counts (two spine joints or
five, a hip joint between the pelvis and the thigh or not), so joints are matched by
structure, with names read as body parts (:mod:`.bodyparts`) where they tell one:

- the *hips* are the joint where the legs branch (or the nearest joint above it named
  pelvis or hips): not necessarily the clip's root, which may sit at the floor (Unreal's
  ``root``) or above the pelvis (Bandai-Namco's ``joint_Root``, 3ds Max's ``Bip01``);
- the legs run from the hips down to the deepest joint named as a foot or toe (``foot``,
  ``ankle``, ``toe``, ``ball``), the spine from the hips to the first joint named ``head``
  (or else the last named as the neck or the spine, as Rigify's ``spine.006``), the arms
  from a spine joint down to the first wrist, or else the first hand;
- on each chain, parts are found by name in order: thigh, shin, foot, toe on a leg;
  upper arm, clavicle, forearm, hand on an arm; neck and head on the spine;
- sides come from the names; where the names leave a pair of legs or arms without sides
  and the rest pose is given, from its geometry: facing is where the toes point from the
  feet (+Z where no toe is named), and of two chains, ``a`` is on the left when
  ``((a - b) x up) . facing > 0``, ``a`` and ``b`` the mean positions of their joints (for a
  body facing +Z with Y up, the left is +X);
- a model joint takes the position of the clip joint of the same part; between two such
  joints (and from the last to the chain's end), model joints take the clip's joints one
  for one where there are as many, otherwise the point at the same fraction of the length
  between the two.

A *joint map* (:func:`load_joint_map`, ``--joint-map FILE``) names clip joints for parts and
overrides the automatic match for what it names; the rest is found as above. Keys:

- ``hips``: the joint the legs and the spine hang from (the pelvis);
- ``neck``, ``head``: the base of the neck and the head;
- ``left_thigh``, ``left_shin``, ``left_foot``, ``left_toe``: the joints at the top of the
  thigh (hip joint), the knee, the ankle and the ball of the foot; ``right_...`` the same;
- ``left_clavicle``, ``left_upper_arm``, ``left_forearm``, ``left_hand``: the joints at the
  inner end of the collar bone, the shoulder, the elbow and the wrist; ``right_...``.

A limb named in the map runs from the hips (or the spine) to the deepest joint the map
names on it (continued down to the toes of a mapped foot); unnamed parts on it are found
by name. For example (JSON; TOML ``key = "value"`` lines work as well)::

    {"hips": "pelvis", "left_thigh": "Leg1_L", "left_shin": "Leg2_L", "left_foot": "Leg3_L",
     "right_thigh": "Leg1_R", "right_shin": "Leg2_R", "right_foot": "Leg3_R"}
"""

from __future__ import annotations

import dataclasses
import json
import os
from typing import Mapping

import numpy as np

from ..errors import InputError
from .bodyparts import FOOT_WORDS, PARTS, has_words, side_of

SIDES = ("left", "right")
LIMB_PARTS = {"leg": ("thigh", "shin", "foot", "toe"), "arm": ("clavicle", "upper_arm", "forearm", "hand")}
SPINE_PARTS = ("neck", "head")
# the order parts are searched for on a chain: the upper arm first, so that a "shoulder" before it is the clavicle
_SEARCH = {"leg": ("thigh", "shin", "foot", "toe"), "arm": ("upper_arm", "clavicle", "forearm", "hand"), "spine": ("head", "neck")}
JOINT_MAP_KEYS = ("hips", *SPINE_PARTS, *(f"{side}_{part}" for side in SIDES for limb in LIMB_PARTS.values() for part in limb))
CHAINS = ("spine", "leg_left", "leg_right", "arm_left", "arm_right")
_HEAD = tuple(w for g in PARTS["head"] for w in g)
_NECK = tuple(w for g in PARTS["neck"] for w in g)
_HIPS = tuple(w for g in PARTS["hips"] for w in g)
_SPINE = tuple(w for g in PARTS["spine"] for w in g)


class JointMapError(ValueError):
    """A joint map that does not fit the skeleton."""


@dataclasses.dataclass(frozen=True)
class JointMatch:
    """Model joint i sits at ``(1 - weights[i]) * p[first[i]] + weights[i] * p[second[i]]``,
    ``p`` the clip's joints and after them the ``ends``: points fixed in a joint's frame (the
    joint's index in the clip's motion -> offset; a foot's End Site,
    :func:`~rootmotion.features.rigs.toe_tips`)."""

    first: np.ndarray
    second: np.ndarray
    weights: np.ndarray
    ends: dict[int, np.ndarray] = dataclasses.field(default_factory=dict)

    def apply(self, positions: np.ndarray) -> np.ndarray:
        """Model-joint positions (..., J_model, 3) from clip-joint positions (..., J_clip, 3)."""
        w = self.weights[:, None]
        return (1.0 - w) * positions[..., self.first, :] + w * positions[..., self.second, :]


@dataclasses.dataclass(frozen=True)
class Body:
    """A skeleton read as a body: ``chains`` (a key of :data:`CHAINS` -> joints, from the
    joint the chain hangs from), ``parts`` (a key of :data:`JOINT_MAP_KEYS` -> joint)."""

    chains: dict[str, list[int]]
    parts: dict[str, int]

    def labels(self, key: str) -> dict[str, int]:
        """Part -> position on chain ``key`` of the parts found on it (its start is ``start``)."""
        chain = self.chains[key]
        prefix = "" if key == "spine" else key.split("_")[1] + "_"
        names = SPINE_PARTS if key == "spine" else LIMB_PARTS[key.split("_")[0]]
        found = {"start": 0}
        for part in names:
            joint = self.parts.get(prefix + part)
            if joint is not None and joint in chain[1:]:
                found[part] = chain.index(joint)
        return found


class _Tree:
    def __init__(self, parents: list[int]):
        self.parents = [int(p) for p in parents]
        self.children: dict[int, list[int]] = {}
        self.depth = np.zeros(len(parents), dtype=np.int64)
        for joint, parent in enumerate(self.parents):
            self.children.setdefault(parent, []).append(joint)
            if parent >= 0:
                self.depth[joint] = self.depth[parent] + 1

    def below(self, joint: int) -> list[int]:
        """``joint`` and every joint under it."""
        found, stack = [], [joint]
        while stack:
            j = stack.pop()
            found.append(j)
            stack.extend(self.children.get(j, []))
        return found

    def up(self, joint: int) -> list[int]:
        """``joint`` and its ancestors, up to the top."""
        path = []
        while joint >= 0:
            path.append(joint)
            joint = self.parents[joint]
        return path

    def path(self, start: int, end: int) -> list[int]:
        """The joints from ``start`` to ``end`` through the tree (up to their common ancestor, then down)."""
        up, down = self.up(start), self.up(end)
        shared = set(down)
        common = next(j for j in up if j in shared)
        return up[: up.index(common) + 1] + down[: down.index(common)][::-1]

    def deepest(self, start: int, test) -> list[int]:
        """The longest downward path from ``start`` to a joint that passes ``test``; empty if none."""
        best: list[int] = []
        for child in self.children.get(start, []):
            below = self.deepest(child, test)
            if len(below) > len(best):
                best = below
        if best:
            return [start, *best]
        return [start] if test(start) else []

    def shallowest(self, start: int, test) -> list[int]:
        """The downward path from ``start`` to the nearest joint (fewest steps) that passes ``test``."""
        hits = [j for j in self.below(start) if test(j)]
        if not hits:
            return []
        end = min(hits, key=lambda j: (self.depth[j], j))
        return self.path(start, end)


def _label(chain: list[int], names: list[str], kind: str, given: dict[str, int]) -> dict[str, int]:
    """Part -> joint on ``chain`` (below its start): ``given`` ones, then the others by name in
    the order of :data:`_SEARCH`, each between the parts already found before and after it."""
    order = SPINE_PARTS if kind == "spine" else LIMB_PARTS[kind]
    at = {part: chain.index(joint) for part, joint in given.items()}
    mapped = [at[p] for p in order if p in at]
    if mapped != sorted(set(mapped)):
        raise JointMapError(f"joint map: the {kind}'s {', '.join(p for p in order if p in at)} are not in this order along it")
    for part in _SEARCH[kind]:
        if part in at:
            continue
        rank = order.index(part)
        lo = max([at[p] for p in order[:rank] if p in at], default=0) + 1
        hi = min([at[p] for p in order[rank + 1:] if p in at], default=len(chain))
        for group in PARTS[part]:
            hit = next((i for i in range(lo, hi) if has_words(names[chain[i]], group)), None)
            if hit is not None:
                at[part] = hit
                break
    return {part: chain[i] for part, i in at.items()}


def _chain_side(chain: list[int], names: list[str]) -> str | None:
    return next((side for j in chain if (side := side_of(names[j]))), None)


def _facing(legs: list[dict[str, int]], positions: np.ndarray) -> np.ndarray:
    """Where the body faces at rest (a unit vector on the ground plane): from the feet to the
    toes, averaged over the legs (part -> joint) that have both; +Z where none has."""
    steps = [positions[parts["toe"]] - positions[parts["foot"]] for parts in legs if "foot" in parts and "toe" in parts]
    forward = np.mean(steps, axis=0) * [1.0, 0.0, 1.0] if steps else np.zeros(3)
    norm = np.linalg.norm(forward)
    return forward / norm if norm > 1e-6 else np.array([0.0, 0.0, 1.0])


def _assign_sides(candidates: list[list[int]], taken: dict[str, list[int]], shared: set[int], names: list[str],
                  positions: np.ndarray | None, facing: np.ndarray | None) -> dict[str, list[int]]:
    """Side -> chain for the ``candidates`` not overlapping the chains already ``taken`` (in
    joints other than the ``shared`` ones they all start with): by name; the pair that names
    leave undecided by the rest pose's geometry (module docstring)."""
    own = lambda chain: [j for j in chain if j not in shared]
    taken_joints = {j for chain in taken.values() for j in own(chain)}
    candidates = [c for c in candidates if not set(own(c)) & taken_joints]
    sides = dict(taken)
    undecided = []
    for chain in candidates:
        side = _chain_side(own(chain), names)
        if side and side not in sides:
            sides[side] = chain
        elif side is None:
            undecided.append(chain)
    free = [s for s in SIDES if s not in sides]
    if positions is None or not undecided or not free:
        return sides
    if len(free) == 1 and len(undecided) == 1:  # the other side is known: this is the one left
        return {**sides, free[0]: undecided[0]}
    if len(undecided) < 2:
        return sides
    centre = [positions[own(c)].mean(axis=0) for c in undecided[:2]]
    first_left = np.dot(np.cross(centre[0] - centre[1], [0.0, 1.0, 0.0]), facing) > 0
    return {**sides, **dict(zip(("left", "right") if first_left else ("right", "left"), undecided[:2]))}


def read_body(names: list[str], parents: list[int], positions: np.ndarray | None = None,
              joint_map: Mapping[str, str] | None = None) -> Body:
    """The skeleton's chains and parts (see the module docstring). ``positions``, optional, are
    the joints' rest positions (J, 3), used only for sides that names do not tell;
    ``joint_map`` (part key -> joint name) overrides the automatic match for what it names.
    Raises ValueError for a joint map that does not fit the skeleton."""
    tree = _Tree(parents)
    given = _resolve_map(joint_map or {}, names)
    is_foot = np.array([has_words(n, FOOT_WORDS) for n in names], dtype=bool)
    is_foot[[j for key, j in given.items() if key.endswith(("_foot", "_toe"))]] = True
    foot_below = is_foot.copy()  # a foot, or a leg joint the map names, at or below the joint
    foot_below[[j for key, j in given.items() if key.split("_", 1)[-1] in LIMB_PARTS["leg"]]] = True
    for joint in range(len(names) - 1, 0, -1):
        if tree.parents[joint] >= 0:
            foot_below[tree.parents[joint]] |= foot_below[joint]
    # the hips: where the legs branch, or the nearest joint above named as the pelvis
    branch = given.get("hips", 0)
    while len(legs := [c for c in tree.children.get(branch, []) if foot_below[c]]) == 1:
        branch = legs[0]
    if len(legs) < 2:  # not two legs below: no branch to find
        branch = given.get("hips", 0)
        legs = [c for c in tree.children.get(branch, []) if foot_below[c]]
    hips = given.get("hips", next((j for j in tree.up(branch) if has_words(names[j], _HIPS)), branch))
    if "hips" not in given and "head" not in given:
        # a pelvis beside the spine (Daz Genesis, Reallusion CC): the hips are the joint both hang from
        has_head = lambda joint: any(has_words(names[j], _HEAD) or has_words(names[j], _NECK) for j in tree.below(joint))
        if not has_head(hips):
            hips = next((j for j in tree.up(hips) if has_head(j)), hips)
    parts: dict[str, int] = {"hips": hips}
    chains: dict[str, list[int]] = {}

    def limb(kind: str, side: str, end_test, deepest: bool) -> list[int] | None:
        """The chain of a limb the map names parts of: to the deepest of them, continued down
        to its end (the toes of a foot; the wrist or hand of an arm)."""
        named = {p: given[f"{side}_{p}"] for p in LIMB_PARTS[kind] if f"{side}_{p}" in given}
        if not named:
            return None
        low = max(named.values(), key=lambda j: tree.depth[j])
        search = tree.deepest if deepest else tree.shallowest
        end = (search(low, end_test) or [low])[-1]
        start = hips if kind == "leg" else next((j for j in tree.up(end) if j in chains.get("spine", [])), hips)
        chain = tree.path(start, end)
        off = [f"{side}_{p} ({names[j]})" for p, j in named.items() if j not in chain[1:]]
        if off:
            raise JointMapError(f"joint map: {', '.join(off)} not on the {side} {kind} from {names[start]} to {names[end]}")
        return chain

    def add(kind: str, sides: dict[str, list[int]]) -> None:
        for side, chain in sides.items():
            chains[f"{kind}_{side}"] = chain
            parts.update({f"{side}_{p}": j for p, j in _label(chain, names, kind, _given_on(given, side, kind, chain)).items()})

    # legs
    mapped = {s: c for s in SIDES if (c := limb("leg", s, lambda j: is_foot[j], True))}
    candidates = [tree.path(hips, tree.deepest(c, lambda j: is_foot[j])[-1]) for c in legs] if len(legs) >= 2 else []
    facing = None
    if positions is not None:
        facing = _facing([_label(c, names, "leg", _given_on(given, s, "leg", c)) for s, c in mapped.items()]
                         + [_label(c, names, "leg", {}) for c in candidates], positions)
    add("leg", _assign_sides(candidates, mapped, set(tree.path(hips, branch)), names, positions, facing))
    in_legs = {j for key, chain in chains.items() for j in chain[1:]} - set(tree.path(hips, branch))
    # spine
    head = given.get("head")
    if head is None:
        outside = [j for j in tree.below(hips) if j not in in_legs and j != hips]
        # the first joint named head; else the last named neck, or spine (Rigify's spine.006)
        for words in (_HEAD, _NECK, _SPINE):
            hits = [j for j in outside if has_words(names[j], words)]
            if hits:
                head = min(hits, key=lambda j: (tree.depth[j], j)) if words is _HEAD else max(hits, key=lambda j: (tree.depth[j], -j))
                break
    if head is not None:
        spine = tree.path(hips, head)
        chains["spine"] = spine
        spine_given = {p: given[p] for p in SPINE_PARTS if p in given and given[p] in spine[1:]}
        if "neck" in given and "neck" not in spine_given:
            raise JointMapError(f"joint map: neck ({names[given['neck']]}) is not between the hips ({names[hips]}) and the head ({names[head]})")
        parts.update(_label(spine, names, "spine", spine_given))
        # arms
        is_wrist = lambda j: has_words(names[j], PARTS["hand"][0])
        is_hand = lambda j: has_words(names[j], PARTS["hand"][1])
        mapped = {s: c for s in SIDES if (c := limb("arm", s, lambda j: is_wrist(j) or is_hand(j), False))}
        candidates = []
        for joint in spine:
            for child in tree.children.get(joint, []):
                if child in spine or child in in_legs:
                    continue
                arm = tree.shallowest(child, is_wrist) or tree.shallowest(child, is_hand)
                if arm:
                    candidates.append([joint, *arm])
        add("arm", _assign_sides(candidates, mapped, set(spine), names, positions, facing))
    return Body(chains, parts)


def _given_on(given: dict[str, int], side: str, kind: str, chain: list[int]) -> dict[str, int]:
    return {p: given[f"{side}_{p}"] for p in LIMB_PARTS[kind] if f"{side}_{p}" in given and given[f"{side}_{p}"] in chain[1:]}


def _resolve_map(joint_map: Mapping[str, str], names: list[str]) -> dict[str, int]:
    unknown = [k for k in joint_map if k not in JOINT_MAP_KEYS]
    if unknown:
        raise JointMapError(f"joint map: unknown key {', '.join(map(repr, unknown))} (keys: {', '.join(JOINT_MAP_KEYS)})")
    absent = [f"{k} ({v!r})" for k, v in joint_map.items() if v not in names]
    if absent:
        raise JointMapError(f"joint map: no joint named {', '.join(absent)} at or below the clip's root")
    return {k: names.index(v) for k, v in joint_map.items()}


def body_chains(names: list[str], parents: list[int], positions: np.ndarray | None = None,
                joint_map: Mapping[str, str] | None = None) -> dict[str, list[int]]:
    """Chains of the skeleton: spine, leg_left/right, arm_left/right (see :func:`read_body`).

    Each chain starts with the joint it hangs from (the hips for the spine and legs, a spine
    joint for arms).
    """
    return read_body(names, parents, positions, joint_map).chains


def rest_positions(offsets: np.ndarray, parents: list[int]) -> np.ndarray:
    """(J, 3) joint positions at rest (no rotations) from offsets (J, 3), parents first."""
    positions = np.array(offsets, dtype=np.float64)
    positions[0] = 0.0
    for joint in range(1, len(parents)):
        positions[joint] += positions[parents[joint]]
    return positions


def _steps(chain: list[int], parents: list[int], lengths: np.ndarray) -> np.ndarray:
    """Distances between consecutive joints of a chain, which may go up the tree as well as down."""
    return np.array([lengths[b] if parents[b] == a else lengths[a] for a, b in zip(chain[:-1], chain[1:])])


def _place(model: list[int], model_steps: np.ndarray, model_labels: dict[str, int],
           clip: list[int], clip_steps: np.ndarray, clip_labels: dict[str, int]):
    """(first, second, weights) for model chain positions 1..M-1 on the clip chain."""
    anchors = [(model_labels[p], clip_labels[p]) for p in model_labels if p in clip_labels]
    anchors.sort()
    if anchors[-1][0] < len(model) - 1 and anchors[-1][1] < len(clip) - 1:
        anchors.append((len(model) - 1, len(clip) - 1))  # the chains' ends
    model_along = np.concatenate([[0.0], np.cumsum(model_steps)])
    clip_along = np.concatenate([[0.0], np.cumsum(clip_steps)])
    first = np.full(len(model), clip[anchors[-1][1]])  # past the last anchor: at it
    second, weights = first.copy(), np.zeros(len(model))
    source = np.asarray(clip)
    for (m0, c0), (m1, c1) in zip(anchors[:-1], anchors[1:]):
        inside = np.arange(m0 + 1, m1 + 1)
        if m1 - m0 == c1 - c0:
            first[inside] = second[inside] = source[c0 + 1: c1 + 1]
            continue
        span = lambda along, a, b: (along[a: b + 1] - along[a]) / max(along[b] - along[a], 1e-9)
        position = np.interp(span(model_along, m0, m1)[1:], span(clip_along, c0, c1), np.arange(c0, c1 + 1))
        lower = np.minimum(np.floor(position).astype(np.int64), c1)
        upper = np.minimum(lower + 1, c1)
        first[inside], second[inside], weights[inside] = source[lower], source[upper], position - lower
    return first[1:], second[1:], weights[1:]


def match_joints(
    model_names: list[str],
    model_parents: list[int],
    model_lengths: np.ndarray,
    clip_names: list[str],
    clip_parents: list[int],
    clip_lengths: np.ndarray,
    clip_positions: np.ndarray | None = None,
    joint_map: Mapping[str, str] | None = None,
) -> JointMatch:
    """Where each model joint sits on the clip's skeleton. ``*_lengths`` are bone lengths
    (each joint's distance from its parent); ``clip_positions`` the clip's rest pose (J, 3),
    optional, for sides the names do not tell; ``joint_map`` as in :func:`read_body`.
    Raises ValueError naming what cannot be matched."""
    model = read_body(model_names, model_parents)
    clip = read_body(clip_names, clip_parents, clip_positions, joint_map)
    missing = [c for c in CHAINS if c in model.chains and c not in clip.chains]
    if missing:
        raise ValueError(f"the clip's skeleton has no {' or '.join(_chain_name(c) for c in missing)} "
                         f"(found: {', '.join(_chain_name(c) for c in CHAINS if c in clip.chains) or 'nothing'}; "
                         f"{_looked_for(missing)})")
    first = np.zeros(len(model_names), dtype=np.int64)
    second = np.zeros(len(model_names), dtype=np.int64)
    weights = np.zeros(len(model_names))
    placed = np.zeros(len(model_names), dtype=bool)
    first[model.parts["hips"]] = second[model.parts["hips"]] = clip.parts["hips"]
    placed[model.parts["hips"]] = True
    for key, chain in model.chains.items():
        joints = chain[1:]  # the joint a chain hangs from is placed by its own chain
        source = clip.chains[key]
        first[joints], second[joints], weights[joints] = _place(
            chain, _steps(chain, model_parents, model_lengths), model.labels(key),
            source, _steps(source, clip_parents, clip_lengths), clip.labels(key))
        placed[joints] = True
    if not placed.all():
        left = [model_names[j] for j in np.flatnonzero(~placed)]
        raise ValueError(f"the model's joints {', '.join(left)} are on no spine, leg or arm chain")
    return JointMatch(first, second, weights)


def _chain_name(key: str) -> str:
    return key if key == "spine" else " ".join(key.split("_")[::-1])


def _looked_for(missing: list[str]) -> str:
    """What the missing chains would have been, in a few words."""
    words = lambda ws: ", ".join(ws[:-1]) + " or " + ws[-1]
    what = []
    if any(c.startswith("leg") for c in missing):
        what.append(f"a leg runs from the hips down to a joint named {words(list(FOOT_WORDS))}")
    if "spine" in missing:
        what.append("the spine from the hips to a joint named head")
    if any(c.startswith("arm") for c in missing):
        what.append("an arm from the spine down to a joint named wrist or hand")
    return "; ".join(what) + ", a side from l/r/left/right in its names or from the rest pose"


def load_joint_map(path: str | os.PathLike) -> dict[str, str]:
    """A joint map (part key -> clip joint name, keys in the module docstring) from a JSON or
    TOML file (``.toml``; anything else is read as JSON)."""
    from ..files import read_small_file

    data = read_small_file(path, "a joint map")
    try:
        if os.fspath(path).lower().endswith(".toml"):
            import tomllib

            joint_map = tomllib.loads(data.decode("utf-8"))
        else:
            joint_map = json.loads(data)
    except (OSError, ValueError) as error:
        raise InputError(f"cannot read the joint map: {error}", path) from None
    if not isinstance(joint_map, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in joint_map.items()):
        raise InputError('a joint map is one table of part names to joint names, e.g. {"hips": "pelvis", "left_foot": "foot_l"}', path)
    unknown = [k for k in joint_map if k not in JOINT_MAP_KEYS]
    if unknown:
        raise InputError(f"unknown joint map key {', '.join(map(repr, unknown))} (keys: {', '.join(JOINT_MAP_KEYS)})", path)
    return joint_map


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
