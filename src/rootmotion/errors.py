"""Errors that reach the user as one line: which file, where in it, what is wrong."""

from __future__ import annotations

import os

from .suffixes import strip_motion_suffix


class RootmotionError(Exception):
    """Base class for every error rootmotion raises on purpose."""


def _where(problem: str, path: str | None, line: int | None) -> str:
    where = [] if path is None else [path]
    if line is not None:
        where.append(f"line {line}")
    return ": ".join([*where, problem]) if where else problem


class InputError(RootmotionError, ValueError):
    """Bad input data. ``str(error)`` is ``path:line: problem`` (line omitted when unknown)."""

    def __init__(self, problem: str, path: str | os.PathLike | None = None, line: int | None = None):
        self.problem = problem
        self.path = None if path is None else os.fspath(path)
        self.line = line
        super().__init__(_where(problem, self.path, line))

    def at(self, path: str | os.PathLike) -> "InputError":
        """The same error, naming the file (for errors raised before the path was known)."""
        return InputError(self.problem, path, self.line)

    def about_file(self, path: str | os.PathLike) -> "InputError":
        """The same error naming the file ``path`` where it named the clip read from it (by
        its name, the file's without folder and suffix) or nothing: the library speaks of
        clips, the command line of files."""
        return self.at(path) if self.path in (None, strip_motion_suffix(os.path.basename(path))) else self


class OutputError(RootmotionError):
    """An output that could not be written (no permission, a read-only or full disk):
    ``path: cannot write (problem)``; nothing of it is left behind."""

    def __init__(self, problem: str, path: str | os.PathLike | None = None):
        self.problem, self.path = problem, None if path is None else os.fspath(path)
        super().__init__(_where(problem, self.path, None))

    @classmethod
    def of(cls, error: OSError, path: str | os.PathLike) -> "OutputError":
        return cls(f"cannot write ({error.strerror or error})", path)


def os_problem(error: OSError, path: str | os.PathLike | None = None) -> str:
    """An OS error as one line, ``path: problem``: the file it names, else ``path``."""
    where = error.filename if error.filename is not None else path
    return _where(error.strerror or str(error) or type(error).__name__, None if where is None else os.fspath(where), None)


class InputWarning(UserWarning):
    """Input read with a repair the user should know of (a Frames count that disagrees with
    the frame lines): one line, ``path: line N: problem``, like an error."""

    def __init__(self, problem: str, path: str | os.PathLike | None = None, line: int | None = None):
        super().__init__(_where(problem, None if path is None else os.fspath(path), line))
