"""Reading input files safely: regular files only, never blocking, with a size limit.

A scene or an included file may name anything: ``/dev/zero`` (endless), a FIFO (blocks
an ``open`` forever), a directory, a huge file. ``read_bytes`` opens without blocking,
refuses what is not a regular file and reads at most ``limit`` bytes, so every such
case is an ``SdfcError`` at once.
"""
from __future__ import annotations

import os
import stat

MAX_SCRIPT_BYTES = 16 << 20  # a 1,000-object script is ~100 KB; 100,000 objects (the limit) ~10 MB


class FileProblem(Exception):
    """Why a file cannot be read, as a short phrase (``not a regular file``)."""


def read_bytes(path: str, limit: int) -> bytes:
    if "\0" in path:
        raise FileProblem("the file name contains a NUL character")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise FileProblem(exc.strerror or "cannot open it") from None
    except ValueError as exc:  # e.g. a name the OS cannot take
        raise FileProblem(str(exc)) from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise FileProblem("it is a directory")
        if not stat.S_ISREG(st.st_mode):
            raise FileProblem("not a regular file")
        if st.st_size > limit:
            raise FileProblem(f"larger than {_size(limit)}")
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:
            raise FileProblem(f"larger than {_size(limit)}")
        return b"".join(chunks)
    except OSError as exc:
        raise FileProblem(exc.strerror or "read failed") from None
    finally:
        os.close(fd)


def read_text(path: str, limit: int = MAX_SCRIPT_BYTES) -> str:
    data = read_bytes(path, limit)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise FileProblem("not UTF-8 text") from None


def _size(n: int) -> str:
    return f"{n >> 20} MiB" if n >= 1 << 20 else f"{n} bytes"
