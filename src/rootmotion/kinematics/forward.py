"""Forward kinematics: local joint rotations and offsets to global rotations and positions.

Joints are ordered so that every parent comes before its children (``parents[j] < j``, and
``-1`` for the root of the hierarchy), as a depth-first BVH hierarchy is. The loop runs over
joints, never over frames: every step is vectorised over all leading (batch, time) axes.
"""

from __future__ import annotations

from typing import Sequence

from . import quaternions as quat
from .quaternions import Array, _xp


def forward_kinematics(
    rotations: Array, translations: Array, parents: Sequence[int]
) -> tuple[Array, Array]:
    """Global rotations (..., J, 4) and positions (..., J, 3).

    ``rotations`` (..., J, 4) are local quaternions; ``translations`` (..., J, 3) are each
    joint's position in its parent's frame (the bone offset, or the root's trajectory),
    broadcastable against ``rotations[..., :3]``.
    """
    xp = _xp(rotations)
    translations = translations + xp.zeros_like(rotations[..., :3])  # broadcast to (..., J, 3)
    global_rotations = [None] * len(parents)
    global_positions = [None] * len(parents)
    for joint, parent in enumerate(parents):
        if parent < 0:
            global_rotations[joint] = rotations[..., joint, :]
            global_positions[joint] = translations[..., joint, :]
        else:
            parent_rotation = global_rotations[parent]
            global_rotations[joint] = quat.multiply(parent_rotation, rotations[..., joint, :])
            global_positions[joint] = global_positions[parent] + quat.rotate(
                parent_rotation, translations[..., joint, :]
            )
    return xp.stack(global_rotations, axis=-2), xp.stack(global_positions, axis=-2)
