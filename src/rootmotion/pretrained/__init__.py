"""The model that ships with the package, used when no other is named."""

from __future__ import annotations

import pathlib
import re

from ..errors import InputError

DEFAULT_CHECKPOINT = pathlib.Path(__file__).with_name("default.pt")
MODEL_CARD = "rootmotion/pretrained/MODEL_CARD.md"


def short_licence(licence: str | None, default: bool = False) -> str:
    """A model's terms in a few words, for the line every estimate prints: its condition and
    the licences that set it (the whole line a checkpoint keeps names every training set;
    the model card says all of it)."""
    if not licence:
        return "its terms are those of the data it was trained on"
    condition, _, trained = licence.partition(": trained on ")
    non_commercial = list(dict.fromkeys(re.findall(r"CC BY-NC[-A-Z]* \d\.\d", trained)))
    terms = f"{condition}: {', '.join(non_commercial)}" if non_commercial else condition
    return f"{terms}, see {MODEL_CARD}" if default else terms


def default_model_path() -> pathlib.Path:
    if not DEFAULT_CHECKPOINT.is_file():
        raise InputError("no default model is shipped in this build: pass --model CHECKPOINT (from rootmotion train)", "default")
    return DEFAULT_CHECKPOINT
