"""The Motion type: a skeleton and its animation, the one shape every part of rootmotion shares.

Conventions (stated here once, followed everywhere):

- Units are centimetres, Y is up, X and Z are the ground plane. Readers convert to this
  (AMASS: metres and Z up become centimetres and Y up; FBX and glTF through Blender
  likewise); BVH has no unit field and is read in its own, which :mod:`rootmotion.units`
  tells from the skeleton before anything is estimated. Gravity is ``GRAVITY_CM_S2`` in them.
- Rotations are unit quaternions (w, x, y, z), local to the parent joint (see
  :mod:`rootmotion.kinematics.quaternions`).
- Joints are in depth-first order, ``parents[j] < j``; the hierarchy's top has parent -1.
- ``root`` is the joint that carries the translation. It need not be the top of the
  hierarchy: Bandai-Namco files put a static ``joint_Root`` above the moving ``Hips``.
  ``root_positions`` is that joint's translation in its parent's frame, which is the world
  whenever its ancestors stay at rest (they do in every file we know of).
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any, Callable, Sequence

import numpy as np

from .kinematics import forward_kinematics

GRAVITY_CM_S2 = 981.0  # g, down the Y axis, in the units above


@dataclasses.dataclass(eq=False)
class Motion:
    """A clip: skeleton (names, parents, offsets) plus per-frame rotations and root translation.

    ``offsets`` is (J, 3), each joint's position in its parent's frame at rest; a file that
    animates bone lengths gives (T, J, 3). The root's own offset is unused: ``root_positions``
    replaces it. ``source`` carries what a reader needs to write the file back losslessly
    (BVH channel layout and values); writers use it only where the frames still match it.
    ``units`` is "cm" where the reader knew the file's unit and converted (ASF/AMC, AMASS,
    FBX and glTF), None where the file cannot say (BVH: :mod:`rootmotion.units` tells it).
    """

    fps: float
    joint_names: list[str]
    parents: np.ndarray
    offsets: np.ndarray
    rotations: np.ndarray
    root_positions: np.ndarray
    root: int = 0
    name: str = ""
    source: Any = dataclasses.field(default=None, repr=False)
    units: str | None = None

    def __post_init__(self) -> None:
        self.parents = np.asarray(self.parents, dtype=np.int64)
        self.offsets = np.asarray(self.offsets, dtype=np.float64)
        self.rotations = np.asarray(self.rotations, dtype=np.float64)
        self.root_positions = np.asarray(self.root_positions, dtype=np.float64)
        joints = len(self.joint_names)
        frames = self.rotations.shape[0] if self.rotations.ndim == 3 else -1
        checks = [
            (self.parents.shape == (joints,), f"parents has shape {self.parents.shape}, expected ({joints},)"),
            (self.rotations.shape == (frames, joints, 4), f"rotations has shape {self.rotations.shape}, expected (T, {joints}, 4)"),
            (self.root_positions.shape == (frames, 3), f"root_positions has shape {self.root_positions.shape}, expected ({frames}, 3)"),
            (self.offsets.shape in ((joints, 3), (frames, joints, 3)), f"offsets has shape {self.offsets.shape}, expected ({joints}, 3)"),
            (bool(np.all(self.parents < np.arange(joints))), "joints are not ordered parents first"),
            (0 <= self.root < joints, f"root index {self.root} is not a joint"),
            (self.fps > 0 and np.isfinite(self.fps), f"fps must be positive, got {self.fps}"),
        ]
        for ok, problem in checks:
            if not ok:
                raise ValueError(problem)

    # -- sizes ---------------------------------------------------------------------------
    @property
    def num_frames(self) -> int:
        return self.rotations.shape[0]

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @property
    def duration(self) -> float:
        """Seconds from the first frame to the last."""
        return max(self.num_frames - 1, 0) / self.fps

    # -- kinematics ----------------------------------------------------------------------
    def local_translations(self) -> np.ndarray:
        """(T, J, 3) each joint's translation in its parent's frame: offsets, with the root's trajectory."""
        translations = np.broadcast_to(self.offsets, (self.num_frames, self.num_joints, 3)).copy()
        translations[:, self.root] = self.root_positions
        return translations

    def forward_kinematics(self, joints: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Global rotations (T, J, 4) and positions (T, J, 3) in centimetres; with ``joints``,
        of those only (T, K, ...), by forward kinematics over their ancestors alone (a few
        joints of a long clip cost a few joints' work)."""
        if joints is None:
            return forward_kinematics(self.rotations, self.local_translations(), self.parents)
        chain = set()
        for joint in joints:
            while joint >= 0 and joint not in chain:
                chain.add(int(joint))
                joint = int(self.parents[joint])
        chain = sorted(chain)  # parents come before their children
        index = {joint: i for i, joint in enumerate(chain)}
        translations = np.broadcast_to(self.offsets, (self.num_frames, self.num_joints, 3))[:, chain]
        if self.root in index:
            translations[:, index[self.root]] = self.root_positions
        rotations, positions = forward_kinematics(self.rotations[:, chain], translations,
                                                  [index.get(int(self.parents[joint]), -1) for joint in chain])
        take = [index[int(joint)] for joint in joints]
        return rotations[:, take], positions[:, take]

    def global_positions(self) -> np.ndarray:
        """(T, J, 3) joint positions in the world, in centimetres."""
        return self.forward_kinematics()[1]

    def rest_offsets(self) -> np.ndarray:
        """(J, 3) the bone offsets, averaged over the frames when position channels animate them."""
        return self.offsets if self.offsets.ndim == 2 else self.offsets.mean(axis=0)

    def descendants(self, joint: int | None = None) -> np.ndarray:
        """Indices of ``joint`` (default: the root) and every joint below it, in order."""
        joint = self.root if joint is None else joint
        inside = np.zeros(self.num_joints, dtype=bool)
        inside[joint] = True
        for j in range(joint + 1, self.num_joints):
            inside[j] = inside[self.parents[j]]
        return np.flatnonzero(inside)

    def skeleton_below_root(self) -> tuple[np.ndarray, list[str], np.ndarray]:
        """The root and the joints below it (what the features see): their indices, names,
        and parents as indices among them (-1 for the root)."""
        below = self.descendants()
        position = {int(j): i for i, j in enumerate(below)}
        parents = np.array([position.get(int(self.parents[j]), -1) for j in below])
        return below, [self.joint_names[j] for j in below], parents

    def index(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(f"no joint named {name!r}; joints are {', '.join(self.joint_names)}") from None

    # -- summaries -----------------------------------------------------------------------
    def skeleton_height(self) -> float:
        """Standing height in centimetres: bone lengths from the root up to the highest joint
        plus down to the lowest, as they sit on average in the clip.

        Rest poses are no guide (some rigs lie along X at rest), bone lengths are.
        """
        bone_lengths = np.linalg.norm(self.rest_offsets(), axis=-1)
        bone_lengths[self.root] = 0.0
        chain_length = np.zeros(self.num_joints)
        for joint in range(self.num_joints):
            parent = self.parents[joint]
            chain_length[joint] = bone_lengths[joint] + (chain_length[parent] if parent >= 0 else 0.0)
        below = self.descendants()
        heights = self.global_positions()[:, below, 1].mean(axis=0)
        top, bottom = below[np.argmax(heights)], below[np.argmin(heights)]
        return float(chain_length[top] + chain_length[bottom] - 2 * chain_length[self.root])

    def distance_travelled(self) -> float:
        """Length of the root's path on the ground plane, in centimetres."""
        steps = np.diff(self.global_positions()[:, self.root][:, [0, 2]], axis=0)
        return float(np.linalg.norm(steps, axis=-1).sum())

    # -- editing and I/O -------------------------------------------------------------------
    def frames(self, start: int, stop: int) -> "Motion":
        """The clip's frames ``[start, stop)``, as a clip of its own (views, not copies)."""
        offsets = self.offsets[start:stop] if self.offsets.ndim == 3 else self.offsets
        return self.replace(rotations=self.rotations[start:stop], root_positions=self.root_positions[start:stop], offsets=offsets)

    def replace(self, **changes) -> "Motion":
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def save(self, path: str | os.PathLike, **options) -> None:
        """Write to ``path``; the format follows the extension (see :func:`rootmotion.save`)."""
        _writer(self, path, **options)


def _no_writer(motion: Motion, path: str | os.PathLike, **options) -> None:
    raise RuntimeError("no motion writer: rootmotion.formats was not imported")


_writer: Callable[..., None] = _no_writer


def use_writer(writer: Callable[..., None]) -> None:
    """Make ``writer(motion, path, **options)`` the one :meth:`Motion.save` calls:
    :mod:`rootmotion.formats` hands in its ``save`` when it loads (the package loads it
    first), so that the core type knows no file format and the formats, which make Motions,
    import it without a cycle."""
    global _writer
    _writer = writer
