"""Errors that reach the user as one line: which file, where in it, what is wrong."""

from __future__ import annotations

import os


class RootmotionError(Exception):
    """Base class for every error rootmotion raises on purpose."""


class InputError(RootmotionError, ValueError):
    """Bad input data. ``str(error)`` is ``path:line: problem`` (line omitted when unknown)."""

    def __init__(self, problem: str, path: str | os.PathLike | None = None, line: int | None = None):
        self.problem = problem
        self.path = None if path is None else os.fspath(path)
        self.line = line
        super().__init__(self._format())

    def _format(self) -> str:
        where = [] if self.path is None else [self.path]
        if self.line is not None:
            where.append(f"line {self.line}")
        return ": ".join([*where, self.problem]) if where else self.problem

    def at(self, path: str | os.PathLike) -> "InputError":
        """The same error, naming the file (for errors raised before the path was known)."""
        return InputError(self.problem, path, self.line)
