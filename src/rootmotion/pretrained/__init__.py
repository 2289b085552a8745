"""The model that ships with the package, used when no other is named."""

from __future__ import annotations

import pathlib

from ..errors import InputError

DEFAULT_CHECKPOINT = pathlib.Path(__file__).with_name("default.pt")


def default_model_path() -> pathlib.Path:
    if not DEFAULT_CHECKPOINT.is_file():
        raise InputError("no default model is shipped in this build: pass --model CHECKPOINT (from rootmotion train)", "default")
    return DEFAULT_CHECKPOINT
