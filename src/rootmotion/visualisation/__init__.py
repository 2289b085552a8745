"""Pictures a person can check: learning curves, root trajectories, skeleton videos."""

from __future__ import annotations

import io
import os
import pathlib


def save_figure(figure, out: str | os.PathLike, format: str | None = None) -> pathlib.Path:
    """Write a matplotlib figure atomically (temporary file, then rename), like every output."""
    from ..formats import atomic_write

    out = pathlib.Path(out)
    buffer = io.BytesIO()
    figure.savefig(buffer, format=format or (out.suffix.lstrip(".").lower() or "png"))
    atomic_write(out, buffer.getvalue())
    return out
