"""Root-trajectory models by name, so configs and checkpoints can say which one to build.

Every model takes ``(in_features, window=256, **options)``, maps features ``(B, N, C)`` and
a validity mask ``(B, N)`` (True = real frame, padding at the end) to root positions
``(B, N, 3)``, and returns its constructor arguments from ``config()``.
"""

from __future__ import annotations

from . import attention, cnn, gru  # noqa: F401  (each registers its model)
from .registry import MODELS, available, build, count_parameters, register  # noqa: F401
