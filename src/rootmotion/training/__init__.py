"""Training: settings (config) and the resumable, distributable loop."""

from .config import TrainConfig
from .loop import masked_mse, train

__all__ = ["TrainConfig", "masked_mse", "train"]
