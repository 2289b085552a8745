"""rootmotion: estimate the root (hips) trajectory of human motion from its joint rotations.

Data flows one way: file -> :class:`Motion` -> features -> model -> root trajectory ->
:class:`Motion` -> file. Conventions (centimetres, Y up, quaternions w, x, y, z) are set in
:mod:`rootmotion.motion`.
"""

from .errors import InputError, InputWarning, RootmotionError
from .formats import load, save
from .motion import Motion

__version__ = "0.1.0"
__all__ = ["Motion", "load", "save", "estimate", "InputError", "InputWarning", "RootmotionError", "__version__"]


def estimate(motion: Motion, model=None, **options) -> Motion:
    """``motion`` with an estimated root trajectory (see :func:`rootmotion.estimation.estimate`).

    Imported on first use: reading and writing files needs no torch.
    """
    from .estimation import estimate as _estimate

    return _estimate(motion, model, **options)
