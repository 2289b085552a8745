"""The registry of root-trajectory models by name (see :mod:`rootmotion.models`); the models
import it to register themselves, so it imports none of them."""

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

