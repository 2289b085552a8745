"""Reading and writing files safely, whatever the format: the decoded size and line-length
limits, gzip detected by content on reading and chosen by the name on writing, and atomic
writes.

Every text reader is bounded by what it reads: only regular files are opened (a FIFO or
``/dev/zero`` would block or never end), no file decodes to more than :func:`max_file_bytes`
(256 MiB unless ``ROOTMOTION_MAX_FILE_MB`` says otherwise: a gzip bomb stops there, not in
the kernel's OOM killer), and no line is longer than :data:`MAX_LINE_BYTES`; each refusal
is one line naming the limit. Writes go to a temporary file in the target folder, renamed
over the target only when complete, so an interrupted or failed write never leaves a
partial file.
"""

from __future__ import annotations

import contextlib
import gzip
import os
import shutil
import stat
import tempfile
import zlib
from typing import BinaryIO, Iterator

from .errors import InputError, OutputError

MAX_LINE_BYTES = 1 << 20  # 1 MiB: a frame line of a 1,000-joint rig is 100 kB
DEFAULT_MAX_FILE_MB = 256  # about 40 minutes of a 60-joint rig at 120 fps
_CHUNK = 1 << 24  # bytes read and checked at a time
BOM = b"\xef\xbb\xbf"  # UTF-8 byte-order mark, written by some Windows tools


def max_file_bytes() -> int:
    """The most bytes a motion file may decode to: ``ROOTMOTION_MAX_FILE_MB`` (mebibytes), else
    :data:`DEFAULT_MAX_FILE_MB`."""
    text = os.environ.get("ROOTMOTION_MAX_FILE_MB")
    if text is None:
        return DEFAULT_MAX_FILE_MB << 20
    try:
        megabytes = float(text)
    except ValueError:
        megabytes = -1.0
    if not 0 < megabytes <= 1 << 20:
        raise InputError(f"ROOTMOTION_MAX_FILE_MB must be a number of mebibytes from 0 to 1048576, got {text!r}")
    return int(megabytes * (1 << 20))


def _mebibytes(size: int) -> str:
    return f"{size / (1 << 20):g} MiB"


def too_large(size_word: str = "decodes to") -> str:
    limit = max_file_bytes()
    return f"{size_word} more than {_mebibytes(limit)}, the limit for a motion file (ROOTMOTION_MAX_FILE_MB raises it)"


def too_long_line(line: int) -> InputError:
    return InputError(f"a line longer than {_mebibytes(MAX_LINE_BYTES)}, the limit for a line of a motion file "
                      "(no motion file has one: binary data or lines run together)", line=line)


def check_regular_file(path: str) -> None:
    """Refuse anything that is not a regular file (following links) before it is opened: a
    FIFO would block the reader, a device like ``/dev/zero`` never ends."""
    try:
        mode = os.stat(path).st_mode
    except OSError as error:
        raise InputError(f"cannot read file ({error.strerror or error})", path) from None
    if stat.S_ISDIR(mode):
        raise InputError("a folder, not a motion file", path)
    if not stat.S_ISREG(mode):
        kind = "a FIFO" if stat.S_ISFIFO(mode) else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket"
        raise InputError(f"{kind}, not a regular file: only regular files are read", path)


def open_regular(path: str) -> BinaryIO:
    """``path`` opened for binary reading, if it is a regular file (:func:`check_regular_file`)."""
    check_regular_file(path)
    try:
        return open(path, "rb")
    except OSError as error:
        raise InputError(f"cannot read file ({error.strerror or error})", path) from None


class DecodedReader:
    """A regular file read as it decodes (gzip detected by content), refused in one line
    once it has given more than :func:`max_file_bytes`; ``read(n)`` as a file's."""

    def __init__(self, path: str):
        self.path, self.limit, self.given = path, max_file_bytes(), 0
        self.raw = open_regular(path)
        try:
            self.compressed = self.raw.read(2) == b"\x1f\x8b"
            self.raw.seek(0)
            if not self.compressed and os.fstat(self.raw.fileno()).st_size > self.limit:
                raise InputError(too_large("is"), path)
        except BaseException:
            self.raw.close()
            raise
        self.file = gzip.GzipFile(fileobj=self.raw) if self.compressed else self.raw

    def read(self, size: int) -> bytes:
        try:
            data = self.file.read(size)
        except (EOFError, gzip.BadGzipFile, zlib.error) as error:
            raise InputError(f"broken gzip data ({error})", self.path) from None
        except OSError as error:
            raise InputError(f"cannot read file ({error.strerror or error})", self.path) from None
        self.given += len(data)
        if self.given > self.limit:
            raise InputError(too_large(), self.path)
        return data

    def close(self) -> None:
        if self.file is not self.raw:
            self.file.close()
        self.raw.close()

    def __enter__(self) -> "DecodedReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def longest_line(chunk: bytes, carried: int) -> tuple[int, int, int]:
    """The longest line in ``chunk`` (a line ends at LF or CR), counting ``carried`` bytes of
    the line the previous chunk ended in; where in ``chunk`` it starts (0 for the carried
    line); and the length of the line the chunk ends in."""
    import numpy as np

    raw = np.frombuffer(chunk, dtype=np.uint8)
    breaks = np.flatnonzero((raw == 10) | (raw == 13))
    if not len(breaks):
        return carried + len(chunk), 0, carried + len(chunk)
    first, ending = carried + int(breaks[0]), len(chunk) - int(breaks[-1]) - 1
    longest, start = first, 0
    if len(breaks) > 1:
        gaps = np.diff(breaks) - 1
        widest = int(gaps.argmax())
        if gaps[widest] > longest:
            longest, start = int(gaps[widest]), int(breaks[widest]) + 1
    if ending > longest:
        longest, start = ending, int(breaks[-1]) + 1
    return longest, start, ending


def read_text_file(path: str | os.PathLike, kind: str) -> bytes:
    """The decoded bytes of the ``kind`` text file ``path``, read a chunk at a time and
    refused in one line as soon as one is binary data, too long a line or past the limit on
    size (:class:`DecodedReader`): a bomb costs its limit, never the machine."""
    path = os.fspath(path)
    chunks, carried, lines = [], 0, 1
    with DecodedReader(path) as reader:
        while True:
            chunk = reader.read(_CHUNK)
            if not chunk:
                break
            if b"\x00" in chunk:
                raise InputError(f"binary data, not {kind} text file", path)
            longest, start, carried = longest_line(chunk, carried)
            if longest > MAX_LINE_BYTES:
                raise too_long_line(lines + chunk.count(b"\n", 0, start)).at(path)
            lines += chunk.count(b"\n")
            chunks.append(chunk)
    return b"".join(chunks)


def read_small_file(path: str | os.PathLike, what: str, limit: int = 1 << 20) -> bytes:
    """The bytes of a small side file (a joint map, a list of clips), refused in one line
    past ``limit`` bytes or when it is not a regular file."""
    path = os.fspath(path)
    with open_regular(path) as file:
        try:
            data = file.read(limit + 1)
        except OSError as error:
            raise InputError(f"cannot read {what} ({error.strerror or error})", path) from None
    if len(data) > limit:
        raise InputError(f"{what} is larger than {_mebibytes(limit)}, more than any {what} holds", path)
    return data


def text_bytes(data: bytes | str, kind: str) -> bytes:
    """``data`` as bytes, refused in one line when it cannot be a ``kind`` text file (empty,
    or binary); a UTF-8 byte-order mark dropped and old Mac line ends (CR alone) read as
    line ends."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    if data.startswith(BOM):
        data = data[len(BOM):]
    if not data.strip():
        raise InputError("empty file")
    if b"\x00" in data:
        raise InputError(f"binary data, not {kind} text file")
    if b"\r" in data and b"\n" not in data:
        data = data.replace(b"\r", b"\n")
    return data


def check_finite(values, what: str, path: str | os.PathLike) -> None:
    """Refuse to write a non-finite number: a file with NaN in it is garbage that looks done."""
    import numpy as np

    if not np.isfinite(values).all():
        raise InputError(f"{what} has non-finite values (NaN or infinity); nothing written", path)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write(path, text.encode("utf-8"))


def atomic_write(path: str | os.PathLike, data: bytes, compress: bool = False, compresslevel: int = 6) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename; ``compress``: gzip it
    (a motion writer passes :func:`~rootmotion.suffixes.names_gzip` of the path)."""
    with atomic_file(path, compress, compresslevel) as file:
        file.write(data)


@contextlib.contextmanager
def atomic_files(path: str | os.PathLike) -> Iterator[str]:
    """A path to hand a tool that writes ``path`` by name, and maybe files beside it that the
    first names (glTF's ``.bin``): in a temporary folder beside ``path``. When the block ends
    without an error everything written there moves beside ``path``, ``path`` itself last;
    the folder goes either way (Ctrl-C too). An OS error (no permission, a full or read-only
    disk) becomes an :class:`~rootmotion.errors.OutputError` naming ``path``."""
    path = os.fspath(path)
    folder, name = os.path.dirname(os.path.abspath(path)), os.path.basename(path)
    try:
        staging = tempfile.mkdtemp(prefix=".rootmotion-", dir=folder)
    except OSError as error:
        raise OutputError.of(error, path) from None
    try:
        yield os.path.join(staging, name)
        for written in sorted(os.listdir(staging), key=lambda other: other == name):
            os.replace(os.path.join(staging, written), os.path.join(folder, written))
    except OSError as error:
        raise OutputError.of(error, path) from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike, compress: bool = False, compresslevel: int = 6) -> Iterator[BinaryIO]:
    """A binary file to write ``path`` through: a temporary file in the same folder, renamed
    over ``path`` when the block ends without an error, removed otherwise (Ctrl-C too).
    ``compress``: gzip what is written (at ``compresslevel``). An OS error (no permission, a full or read-only
    disk) becomes an :class:`~rootmotion.errors.OutputError` naming ``path``."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    try:
        descriptor, temporary = tempfile.mkstemp(prefix=".rootmotion-", suffix=".part", dir=folder)
    except OSError as error:
        raise OutputError.of(error, path) from None
    try:
        os.chmod(temporary, 0o666 & ~_umask())  # mkstemp's 0600 would hide the output from everyone else
        with os.fdopen(descriptor, "wb") as file:
            if compress:
                with gzip.GzipFile(fileobj=file, mode="wb", compresslevel=compresslevel, mtime=0) as packed:
                    yield packed  # type: ignore[misc]
            else:
                yield file
        os.replace(temporary, path)
    except BaseException as error:  # KeyboardInterrupt included: never leave the part file behind
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        if isinstance(error, OSError):
            raise OutputError.of(error, path) from None
        raise
