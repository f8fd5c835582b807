"""Every file sdfc reads as input or writes (images, scripts, outputs, cache entries) goes through here.

Reading (``read_bytes``, ``read_text``): a scene or an included file may name anything,
``/dev/zero`` (endless), a FIFO (blocks an ``open`` forever), a directory, a huge file;
a read opens without blocking, refuses what is not a regular file and reads at most a
limit, so every such case is a ``FileProblem`` at once.

Writing:

One rule set, the one ordinary tools follow (``cp``, a shell's ``>``):

- a new file gets ``0666 & ~umask`` (``0777 & ~umask`` for an executable);
- overwriting keeps the existing file's permission bits;
- a path that is a symlink is written through to its target (the link stays a link);
- a read-only existing file is an error (like ``cp`` without ``-f``) unless ``force``;
- a path that is not a regular file but exists (``/dev/null``, a pipe, a terminal) is
  written straight into, since there is nothing to replace;
- everything else is written to a temporary file beside the target and renamed over it
  only once complete and verified, so a failed, full-disk or interrupted write never
  leaves a half-written file and never loses the old one.

Temporary files are named ``.NAME.sdfc-tmp-PID-XXXXXXXX[.ext]`` (the extension kept so
an image library picks the same format). A write removes the temporaries of processes
that no longer run from the folder it writes into, so one killed by SIGKILL leaves
nothing behind for long.

This module is a leaf (it imports only ``errors``), so the compiler, the cache and the
application all use it.
"""
from __future__ import annotations

import contextlib
import contextvars
import os
import re
import stat
from dataclasses import dataclass
from typing import Callable, Iterator, Optional

from .errors import SdfcError

TMP_MARK = ".sdfc-tmp-"
_TMP_RE = re.compile(r"^\..*\.sdfc-tmp-(\d+)-[0-9a-f]{8}(\.[^.]*)?$")

#: Set by a CLI's ``--force`` (see ``replacing_read_only``): read-only targets are replaced.
_FORCE: contextvars.ContextVar[bool] = contextvars.ContextVar("sdfc_files_force", default=False)


@contextlib.contextmanager
def replacing_read_only(force: bool) -> Iterator[None]:
    """Within the block, writers replace read-only targets when ``force`` (``--force``)."""
    token = _FORCE.set(bool(force))
    try:
        yield
    finally:
        _FORCE.reset(token)


def current_umask() -> int:
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # no /proc: read it the only other way there is
    os.umask(mask)
    return mask


@dataclass(frozen=True)
class Target:
    """Where a write really goes. ``special``: an existing non-regular file, written into."""

    path: str  # as the user gave it, for messages
    real: str  # symlinks resolved
    exists: bool
    special: bool
    mode: Optional[int]  # permission bits to keep, None for a new file

    @property
    def ext(self) -> str:
        return os.path.splitext(self.path)[1].lower() or os.path.splitext(self.real)[1].lower()


def _error(path: str, why: str) -> SdfcError:
    return SdfcError(f"cannot write '{path}': {why}")


def check_target(path: str, force: Optional[bool] = None, follow_symlinks: bool = True) -> Target:
    """What writing ``path`` means, or an ``SdfcError`` now, before any work is done:
    a missing or read-only folder, a directory, a read-only file (without force).
    ``follow_symlinks=False`` (the caches' own files) replaces whatever is at ``path``,
    a link or a device included, by a new regular file."""
    if force is None:
        force = _FORCE.get()
    if not path:
        raise SdfcError("the output path is empty")
    if "\0" in path:
        raise _error(path.replace("\0", "\\0"), "the path contains a NUL character")
    if not follow_symlinks:
        real = os.path.join(os.path.realpath(os.path.dirname(os.path.abspath(path))), os.path.basename(path))
        try:
            st = os.lstat(real)
        except OSError:
            st = None
        if st is not None and not stat.S_ISREG(st.st_mode):
            if stat.S_ISDIR(st.st_mode):
                raise _error(path, "it is a directory")
            st = None  # a link, a pipe, a device: replaced, not written into
        if not os.access(os.path.dirname(real), os.W_OK | os.X_OK):
            raise _error(path, f"directory '{os.path.dirname(real)}' is not writable")
        mode = stat.S_IMODE(st.st_mode) if st is not None else None
        return Target(path, real, st is not None, False, mode)
    real = os.path.realpath(path)
    try:
        st = os.stat(real)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise _error(path, exc.strerror or str(exc)) from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise _error(path, "it is a directory")
    if st is not None and not stat.S_ISREG(st.st_mode):
        if not os.access(real, os.W_OK):
            raise _error(path, "permission denied")
        return Target(path, real, True, True, None)
    directory = os.path.dirname(real)
    if not os.path.isdir(directory):
        raise _error(path, f"directory '{os.path.dirname(os.path.abspath(path))}' does not exist")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise _error(path, f"directory '{directory}' is not writable")
    if st is not None:
        read_only = not (st.st_mode & stat.S_IWUSR) or not os.access(real, os.W_OK)
        if read_only and not force:
            raise _error(path, "the file is read-only (use --force to replace it)")
        return Target(path, real, True, False, stat.S_IMODE(st.st_mode))
    return Target(path, real, False, False, None)


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's process
    return True


def clean_stale(directory: str) -> int:
    """Removes temporaries of processes that no longer run from ``directory``; how many."""
    removed = 0
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return 0
    for entry in entries:
        m = _TMP_RE.match(entry.name)
        if m is None or _pid_alive(int(m.group(1))) or int(m.group(1)) == os.getpid():
            continue
        try:
            if entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
                removed += 1
        except OSError:
            pass
    return removed


def temp_name(real: str, ext: Optional[str] = None) -> str:
    """A fresh temporary path beside ``real`` (same extension unless ``ext`` is given)."""
    directory, base = os.path.split(real)
    if ext is None:
        ext = os.path.splitext(base)[1]
    stem = base[:-len(ext)] if ext and base.endswith(ext) else base
    return os.path.join(directory, f".{stem[:80]}{TMP_MARK}{os.getpid()}-{os.urandom(4).hex()}{ext}")


def _final_mode(target: Target, executable: bool) -> int:
    if target.mode is not None:
        return target.mode
    return (0o777 if executable else 0o666) & ~current_umask()


def _unlink_quietly(path: Optional[str]) -> None:
    if path is not None:
        try:
            os.unlink(path)
        except OSError:
            pass


def _os_error(path: str, exc: OSError) -> SdfcError:
    import errno

    why = exc.strerror or str(exc)
    if exc.errno in (errno.EFBIG, errno.ENOSPC, errno.EDQUOT):
        why += " (the old file, if any, is unchanged)"
    return _error(path, why)


def atomic_write(path: str, fill: Callable[[str], None], *, ext: Optional[str] = None,
                 executable: bool = False, verify: Optional[Callable[[str], None]] = None,
                 force: Optional[bool] = None, follow_symlinks: bool = True) -> Target:
    """Writes ``path`` by calling ``fill(tmp)``, which must create the complete file at
    the path it is given (a temporary beside the target, with ``ext``, default the
    target's extension). ``verify(tmp)``, if given, raises ``SdfcError`` when the result
    is not what was meant. Only then is the temporary renamed over the target, with the
    mode rules of the module doc. Any failure removes the temporary and leaves the
    target as it was; ``OSError`` becomes ``SdfcError``."""
    target = check_target(path, force, follow_symlinks)
    if target.special:
        import shutil  # here: shutil and tempfile cost a render's start-up ~10 ms of imports
        import tempfile

        with tempfile.TemporaryDirectory(prefix="sdfc-") as private:
            tmp = os.path.join(private, "out" + (ext if ext is not None else target.ext))
            fill(tmp)
            if verify is not None:
                verify(tmp)
            try:
                with open(tmp, "rb") as src, open(target.real, "wb") as dst:
                    shutil.copyfileobj(src, dst)
            except OSError as exc:
                raise _os_error(path, exc) from None
        return target
    directory = os.path.dirname(target.real)
    clean_stale(directory)
    tmp = None
    try:
        for _ in range(8):
            candidate = temp_name(target.real, ext)
            try:
                fd = os.open(candidate, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            except FileExistsError:
                continue
            os.close(fd)
            tmp = candidate
            break
        else:
            raise _error(path, "cannot create a temporary file beside it")
        fill(tmp)
        if verify is not None:
            verify(tmp)
        os.chmod(tmp, _final_mode(target, executable))
        os.replace(tmp, target.real)
        tmp = None
    except OSError as exc:
        raise _os_error(path, exc) from None
    finally:
        _unlink_quietly(tmp)
    return target


def write_bytes(path: str, data: bytes, *, executable: bool = False, force: Optional[bool] = None,
                follow_symlinks: bool = True) -> Target:
    """``data`` to ``path`` atomically; the size on disk is checked before the rename."""

    def fill(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())

    def verify(tmp: str) -> None:
        size = os.path.getsize(tmp)
        if size != len(data):
            raise _error(path, f"only {size} of {len(data)} bytes were written")

    return atomic_write(path, fill, verify=verify, executable=executable, force=force,
                        follow_symlinks=follow_symlinks)


def write_text(path: str, text: str, *, force: Optional[bool] = None, follow_symlinks: bool = True) -> Target:
    return write_bytes(path, text.encode("utf-8"), force=force, follow_symlinks=follow_symlinks)


def copy_into(src: str, dst: str, *, executable: Optional[bool] = None, force: Optional[bool] = None) -> Target:
    """A finished file (``src``, e.g. in a temporary build folder) to ``dst`` atomically;
    ``executable`` defaults to whether ``src`` is."""
    if executable is None:
        executable = bool(os.stat(src).st_mode & stat.S_IXUSR)
    size = os.path.getsize(src)

    def verify(tmp: str) -> None:
        if os.path.getsize(tmp) != size:
            raise _error(dst, f"only {os.path.getsize(tmp)} of {size} bytes were written")

    import shutil

    return atomic_write(dst, lambda tmp: shutil.copyfile(src, tmp), ext="", verify=verify,
                        executable=executable, force=force)


# -- reading input files ------------------------------------------------------------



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
