"""The on-disk kernel cache: a scene's object file, so a second render skips LLVM.

Where: ``$SDFC_CACHE_DIR/kernels`` when that is set (tests point it at a temporary
folder), else ``$XDG_CACHE_HOME/sdfc/kernels``, else ``~/.cache/sdfc/kernels``.

Key: a hash of everything the machine code depends on and nothing else: the build's
``KernelInputs`` (compiler/codegen.py: the objects, camera, thresholds, normal scheme,
precision and the plan's code-shaping fields; ``KernelInputs.key_text``, a deterministic
``repr`` of the frozen dataclasses without source positions or names, which only name
IR values), the target's CPU and features, the sdfc, ABI (runtime/abi.py: the layout the
kernels read) and llvmlite versions, and the
text of the compiler's own modules (an edited code generator never reuses old code).
Frame inputs (image size, samples, background, reflection depth, lights, materials)
are not in it, so changing them never recompiles.

Guarantees: an entry is written to a temporary file beside its final name and renamed
over it, so concurrent renders of one scene each see a whole entry or none; every entry
carries its length, a SHA-256 of its contents and its full key, and one that is truncated,
corrupted, of another format, another scene's (copied under this name) or not a regular
file (a FIFO, a link to /dev/zero: never opened blocking) is deleted and rebuilt, never
handed to the loader. A cache that
cannot be written (read-only home, full disk) costs the next render a compile, nothing
else.

The C runtime's objects that ``sdfc compile`` links are kept beside, in ``runtime/``, and
the hash of the compiler's sources (part of every key) in ``fingerprints/``, named by the
sources' names, sizes and times, so a start-up reads one small file instead of hashing
them all (``_compiler_fingerprint``).

Entry layout: magic ``SDFCOBJ1`` | u32 meta length | u64 object length | 32-byte
SHA-256 of meta + object | meta (JSON: key, scene, target, created) | object file.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import struct
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, List, Optional

from sdfc.language import files
from sdfc.language.errors import SdfcError
from sdfc.language.version import __version__
from sdfc.runtime.abi import ABI_VERSION

MAGIC = b"SDFCOBJ1"
MAX_BYTES = 256 << 20  # past this, a store drops the least recently used entries
_HEADER = struct.Struct("<8sIQ32s")
SUFFIX = ".sdfck"

if TYPE_CHECKING:
    from pathlib import Path

_enabled = os.environ.get("SDFC_NO_CACHE", "") in ("", "0")
_fingerprint: Optional[str] = None


def set_enabled(on: bool) -> None:
    """Process-wide default for ``compile_scene`` (the CLI's ``--no-cache``)."""
    global _enabled
    _enabled = bool(on)


def enabled() -> bool:
    return _enabled


def _root() -> str:
    if os.environ.get("SDFC_CACHE_DIR"):
        return os.environ["SDFC_CACHE_DIR"]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "sdfc")


# pathlib only where a Path is handed out: a cache hit's start-up reads its entry through
# os.path strings and does not import it (~13 ms of imports here).
def cache_root() -> "Path":
    from pathlib import Path

    return Path(_root())


def kernel_dir() -> "Path":
    return cache_root() / "kernels"


def runtime_dir() -> "Path":
    """The C runtime compiled to objects, per compiler and flags (compiler/aot.py)."""
    return cache_root() / "runtime"


def clear_fingerprints() -> None:
    """Removes the kept hashes of the compiler's sources (``_compiler_fingerprint``)."""
    d = os.path.join(_root(), "fingerprints")
    try:
        names = os.listdir(d)
    except OSError:
        return
    for name in names:
        if re.fullmatch(r"[0-9a-f]{40}", name) or name.startswith("."):
            try:
                os.unlink(os.path.join(d, name))
            except OSError:
                pass


def clear_runtime_objects() -> int:
    import shutil  # only when clearing: a cache hit's start-up does not import it

    d = runtime_dir()
    if not d.is_dir():
        return 0
    n = 0
    for p in d.iterdir():
        if p.is_dir() and (re.fullmatch(r"[0-9a-f]{32}", p.name) or p.name.startswith(".tmp-")):
            shutil.rmtree(p, ignore_errors=True)
            n += 1
    return n


def _compiler_fingerprint() -> str:
    """Hash of the compiler's sources, once per process. Reading and hashing them all
    takes a cache hit ~6 ms, so the hash is kept in the cache folder under a name made
    from every source's name, size and modification time (an edited module changes its
    name, so it is rehashed; a kept hash is only ever a hash of the current text)."""
    global _fingerprint
    if _fingerprint is None:
        here = os.path.dirname(os.path.realpath(__file__))
        names = sorted(n for n in os.listdir(here) if n.endswith(".py"))
        stamp = hashlib.sha256()
        for name in names:
            st = os.stat(os.path.join(here, name))
            stamp.update(f"{here}/{name}\0{st.st_size}\0{st.st_mtime_ns}\0".encode())
        memo = os.path.join(_root(), "fingerprints", stamp.hexdigest()[:40])
        try:
            with open(memo, encoding="ascii") as fh:
                kept = fh.read(65)
            if re.fullmatch(r"[0-9a-f]{64}", kept):
                _fingerprint = kept
                return kept
        except OSError:
            pass
        h = hashlib.sha256()
        for name in names:
            h.update(name.encode())
            with open(os.path.join(here, name), "rb") as fh:
                h.update(fh.read())
        _fingerprint = h.hexdigest()
        try:
            os.makedirs(os.path.dirname(memo), exist_ok=True)
            files.write_text(memo, _fingerprint, force=True, follow_symlinks=False)
        except (OSError, SdfcError):
            pass  # a read-only cache: hashed again next time
    return _fingerprint


def kernel_key(inputs, target_spec) -> str:
    """Hex digest naming the machine code of one build (codegen.KernelInputs) for a
    target (the (cpu, features) pair the target machine is made from)."""
    import llvmlite

    parts = ("sdfc-kernels-2", __version__, f"abi{ABI_VERSION}", llvmlite.__version__, _compiler_fingerprint(),
             repr(target_spec), inputs.key_text())
    return hashlib.sha256("\x1f".join(parts).encode()).hexdigest()


def encode(meta: dict, obj: bytes) -> bytes:
    meta_b = json.dumps(meta, sort_keys=True).encode()
    digest = hashlib.sha256(meta_b + obj).digest()
    return _HEADER.pack(MAGIC, len(meta_b), len(obj), digest) + meta_b + obj


def decode(data: bytes):
    """(meta, object) of a whole, uncorrupted entry, else None."""
    if len(data) < _HEADER.size:
        return None
    magic, n_meta, n_obj, digest = _HEADER.unpack_from(data)
    if magic != MAGIC or len(data) != _HEADER.size + n_meta + n_obj:
        return None
    body = data[_HEADER.size:]
    if hashlib.sha256(body).digest() != digest:
        return None
    try:
        meta = json.loads(body[:n_meta])
    except ValueError:
        return None
    return meta, body[n_meta:]


def _read_entry(path) -> bytes:
    """An entry's bytes: a regular file (no symbolic link, FIFO or device; opened without
    blocking) of at most MAX_BYTES; OSError otherwise."""
    import errno
    import stat

    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_BYTES:
            raise OSError(errno.EINVAL, "not a cache entry")
        with os.fdopen(os.dup(fd), "rb") as fh:
            return fh.read(MAX_BYTES + 1)
    finally:
        os.close(fd)


@dataclass
class Lookup:
    object_code: Optional[bytes]  # None: a miss
    rejected: bool = False  # an entry was there but damaged; it has been removed


class KernelCache:
    def __init__(self, directory=None):
        self._dir = os.fspath(directory) if directory is not None else os.path.join(_root(), "kernels")

    @property
    def dir(self) -> "Path":
        from pathlib import Path

        return Path(self._dir)

    def path(self, key: str) -> str:
        return os.path.join(self._dir, f"{key[:40]}{SUFFIX}")

    def load(self, key: str) -> Lookup:
        path = self.path(key)
        try:
            data = _read_entry(path)
        except FileNotFoundError:
            return Lookup(None)
        except OSError:
            data = None  # not a regular file (a FIFO, a link to /dev/zero), too big, unreadable
        entry = decode(data) if data is not None else None
        if entry is not None and entry[0].get("key") != key:
            entry = None  # another scene's entry under this name: rebuild, never load it
        if entry is None:
            try:
                os.unlink(path)
            except OSError:
                pass
            return Lookup(None, rejected=True)
        try:
            os.utime(path)  # recency for prune()
        except OSError:
            pass
        return Lookup(entry[1])

    def store(self, key: str, obj: bytes, meta: dict) -> bool:
        """Atomically write an entry; False (and nothing left behind) when it cannot."""
        data = encode({**meta, "key": key, "created": time.strftime("%Y-%m-%dT%H:%M:%S")}, obj)
        try:
            os.makedirs(self._dir, exist_ok=True)
            files.write_bytes(self.path(key), data, force=True, follow_symlinks=False)
        except (OSError, SdfcError):
            return False
        self.prune()
        return True

    def prune(self, max_bytes: int = MAX_BYTES) -> None:
        """Least recently used entries go until the rest fit in three quarters of max_bytes."""
        try:
            stats = [(p.stat(), p) for p in self.entries()]
        except OSError:
            return
        total = sum(st.st_size for st, _ in stats)
        if total <= max_bytes:
            return
        for st, p in sorted(stats, key=lambda sp: sp[0].st_mtime):
            if total <= max_bytes * 3 // 4:
                break
            try:
                p.unlink()
                total -= st.st_size
            except OSError:
                pass

    def entries(self) -> List["Path"]:
        if not self.dir.is_dir():
            return []
        return sorted(p for p in self.dir.iterdir() if p.suffix == SUFFIX and not p.name.startswith("."))

    def describe(self, path) -> Optional[dict]:
        try:
            entry = decode(_read_entry(path))
        except OSError:
            return None
        return None if entry is None else entry[0]

    def clear(self) -> int:
        """Removes every entry (and stray temporary files); returns how many entries."""
        n = 0
        if not self.dir.is_dir():
            return 0
        for p in self.dir.iterdir():
            if p.suffix == SUFFIX:
                try:
                    p.unlink()
                    n += not p.name.startswith(".")
                except OSError:
                    pass
        return n
