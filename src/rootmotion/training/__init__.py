"""Training: settings (config) and the resumable, distributable loop.

The loop, which needs torch, loads on first use: the command line reads the settings to
build ``rootmotion train``'s flags without it."""

from .config import TrainConfig

__all__ = ["TrainConfig", "masked_mse", "train"]


def __getattr__(name: str):
    if name in ("masked_mse", "train"):
        from . import loop

        return getattr(loop, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
