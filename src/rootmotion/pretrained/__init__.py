"""The models that ship with the package, by name: ``default`` (used when no other is named)
and ``open`` (trained only on data whose terms allow commercial use). Each has its card
beside it; what each may be used for is in :data:`SHIPPED`."""

from __future__ import annotations

import dataclasses
import pathlib

from ..errors import InputError

HERE = pathlib.Path(__file__).parent
DEFAULT_CHECKPOINT = HERE / "default.pt"
OPEN_CHECKPOINT = HERE / "open.pt"


@dataclasses.dataclass(frozen=True)
class Shipped:
    """A model in the package: its file, its card, and the terms its weights carry."""

    checkpoint: str  # the attribute of this module that holds its path (tests point it elsewhere)
    card: str
    terms: str  # one line, for a status line or --help
    commercial: bool  # whether a studio may use it in a product

    def path(self) -> pathlib.Path:
        return globals()[self.checkpoint]


SHIPPED = {
    "default": Shipped("DEFAULT_CHECKPOINT", "MODEL_CARD.md", "non-commercial use only: CC BY-NC 4.0", False),
    "open": Shipped("OPEN_CHECKPOINT", "OPEN_MODEL_CARD.md", "commercial use allowed: CC BY-SA 3.0, with attribution", True),
}


def terms(model: str, licence: str | None) -> str:
    """A model's terms in a few words, for the line every estimate prints: a shipped model's
    (:data:`SHIPPED`) with its card, else the one line its checkpoint keeps."""
    if model in SHIPPED:
        return f"{SHIPPED[model].terms}, see rootmotion/pretrained/{SHIPPED[model].card}"
    return licence or "its terms are those of the data it was trained on"


def model_path(name: str = "default") -> pathlib.Path:
    """The checkpoint of a shipped model by name (:data:`SHIPPED`)."""
    if name not in SHIPPED:
        raise InputError(f"no shipped model named {name!r}; shipped: {', '.join(SHIPPED)}", name)
    path = SHIPPED[name].path()
    if not path.is_file():
        raise InputError(f"no {name} model is shipped in this build: pass --model CHECKPOINT (from rootmotion train)", name)
    return path


def default_model_path() -> pathlib.Path:
    return model_path("default")
