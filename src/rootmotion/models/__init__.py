"""Root-trajectory models by name, so configs and checkpoints can say which one to build.

Every model takes ``(in_features, window=256, **options)``, maps features ``(B, N, C)`` and
a validity mask ``(B, N)`` (True = real frame, padding at the end) to root positions
``(B, N, 3)``, and returns its constructor arguments from ``config()``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from torch import nn

MODELS: dict[str, type[nn.Module]] = {}


def register(name: str) -> Callable[[type[nn.Module]], type[nn.Module]]:
    """Class decorator adding a model to ``MODELS`` under ``name``."""

    def add(cls: type[nn.Module]) -> type[nn.Module]:
        if name in MODELS:
            raise ValueError(f"model name {name!r} is already registered to {MODELS[name].__name__}")
        MODELS[name] = cls
        return cls

    return add


def available() -> list[str]:
    """The registered model names, sorted."""
    return sorted(MODELS)


def build(name: str, in_features: int, window: int = 256, **options: Any) -> nn.Module:
    """Instantiate the model registered as ``name``; ``build(name, **model.config())`` rebuilds one."""
    try:
        cls = MODELS[name]
    except KeyError:
        raise KeyError(f"unknown model {name!r}; known models: {', '.join(available())}") from None
    return cls(in_features, window=window, **options)


def count_parameters(module: nn.Module) -> int:
    """Number of parameter values in ``module`` (the figure Table 1 of the paper reports)."""
    return sum(p.numel() for p in module.parameters())


from rootmotion.models import attention, cnn, gru  # noqa: E402,F401  (registers the models)
