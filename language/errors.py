"""Positioned diagnostics: ``file:line:col: error: message`` plus the source line and a caret.

Every user-facing failure in sdfc is an ``SdfcError``; the CLI prints ``str(err)`` and
exits 1, so no traceback ever reaches a user. Errors without a span (a bad CLI value, a
missing file) print as ``sdfc: error: message``.
"""
from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Iterable, Optional

if TYPE_CHECKING:  # annotations only: every layer imports this module, and `sdfc --version` loads no model
    from .model import Span


MAX_SHOWN = 120  # characters of a source line shown under a message (a window around the caret)


def _source_line(span: Span, source: Optional[str]) -> Optional[str]:
    """The span's line of its own file's text. Lines are split at '\n' only, as the lexer
    counts them (``splitlines`` would also split at U+2028 and friends and shift lines).
    With no source text, the span's file is read if it is a small regular file."""
    if source is None:
        source = _read_small(span.file)
        if source is None:
            return None
    starts = _line_starts(source)
    if not 0 < span.line <= len(starts):
        return None
    start = starts[span.line - 1]
    end = source.find("\n", start)
    line = source[start:] if end < 0 else source[start:end]
    return line[:-1] if line.endswith("\r") else line


@functools.lru_cache(maxsize=8)
def _line_starts(source: str) -> tuple:
    """Offsets of the first character of every line of ``source`` (split at '\n'), once
    per text: a scene of 10^5 objects can warn about each, and finding every warning's
    line from the top would take time quadratic in the file."""
    starts = [0]
    at = source.find("\n")
    while at >= 0:
        starts.append(at + 1)
        at = source.find("\n", at + 1)
    return tuple(starts)


def _read_small(path: str) -> Optional[str]:
    from .files import FileProblem, read_bytes

    try:
        return read_bytes(path, 16 << 20).decode("utf-8", errors="replace")
    except FileProblem:
        return None


def _shown(text: str, col: int, width: int):
    """Printable text of one line and the caret column in it, clipped around ``col``."""
    text = "".join(c if c.isprintable() or c == "\t" else "?" for c in text.expandtabs(1))
    if len(text) <= MAX_SHOWN:
        return text, col
    first = max(0, min(col - 1 - MAX_SHOWN // 2, len(text) - MAX_SHOWN))
    clipped = text[first:first + MAX_SHOWN]
    if first > 0:
        clipped = "..." + clipped
        col = col - first + 3
    if first + MAX_SHOWN < len(text):
        clipped += "..."
    return clipped, col


def format_diagnostic(level: str, message: str, span: Optional[Span], source: Optional[str] = None) -> str:
    if span is None or span.line <= 0:
        return f"sdfc: {level}: {message}"
    head = f"{span.file}:{span.line}:{span.col}: {level}: {message}"
    text = _source_line(span, source)
    if text is None:
        return head
    width = max(1, (span.end_col - span.col) if span.end_col > span.col else 1)
    text, col = _shown(text, span.col, width)
    width = max(1, min(width, len(text) - col + 1))
    caret = " " * (col - 1) + "^" * width
    gutter = f"{span.line:>4} | "
    return f"{head}\n{gutter}{text}\n{' ' * (len(gutter) - 2)}| {caret}"


def did_you_mean(name: str, candidates: Iterable[str], cutoff: float = 0.6) -> str:
    """``"; did you mean 'x'?"`` for the closest candidate, or ``""`` when none is close."""
    candidates = list(candidates)
    import difflib  # only when a name is unknown: not a start-up import

    match = difflib.get_close_matches(name, candidates, n=1, cutoff=cutoff)
    if not match and len(name) >= 3:  # an abbreviation: 'pos' for 'position'
        match = [c for c in candidates if c.startswith(name)][:1]
    return f"; did you mean '{match[0]}'?" if match else ""


class SdfcError(Exception):
    """A user-facing error. ``str()`` is the full positioned message."""

    def __init__(self, message: str, span: Optional[Span] = None, source: Optional[str] = None):
        super().__init__(message)
        self.message = message
        self.span = span
        self.source = source
        self.notes: list = []  # one-line notes after the message: "FILE:LINE:COL: note: included from here"

    def __str__(self) -> str:
        return "\n".join([format_diagnostic("error", self.message, self.span, self.source), *self.notes])

    def __reduce__(self):
        # Pickled whole (a Dask worker's error reaches the client with its place and notes).
        return _rebuilt, (type(self), self.message, self.span, self.source, tuple(self.notes))


def _rebuilt(cls, message, span, source, notes) -> SdfcError:
    err = cls.__new__(cls)
    SdfcError.__init__(err, message, span, source)
    err.notes.extend(notes)
    return err


def check_output_path(path: str) -> None:
    """An error, before any work, when ``path`` cannot be written: its directory is
    missing or read-only, or the path is a directory (image and compiled outputs alike)."""
    import os

    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise SdfcError(f"cannot write '{path}': directory '{directory}' does not exist")
    if not os.access(directory, os.W_OK):
        raise SdfcError(f"cannot write '{path}': directory '{directory}' is not writable")
    if os.path.isdir(path):
        raise SdfcError(f"cannot write '{path}': it is a directory")
    # os.access says yes for root on /proc and /sys; a real file in the folder tells.
    import tempfile

    try:
        fd, probe = tempfile.mkstemp(prefix=".sdfc-probe-", dir=directory)
    except OSError as exc:
        raise SdfcError(f"cannot write '{path}': {exc.strerror or 'the folder takes no files'}") from None
    os.close(fd)
    try:
        os.unlink(probe)
    except OSError:
        pass
    if os.path.exists(path) and not os.path.isfile(path):
        raise SdfcError(f"cannot write '{path}': it is not a regular file")
