"""Compile generated C code into a shared library, cached on disk, and load it with ctypes.

The library is keyed by a SHA-256 hash of the source, the compiler and its
flags, and kept in ``$FBLIN_CACHE_DIR``, else ``$XDG_CACHE_HOME/fblin/ad``,
else ``~/.cache/fblin/ad`` (a temporary directory if none is writable).  A
second process building the same code finds the cached library; concurrent
builds are safe because the file is compiled under a unique temporary name and
moved into place atomically.

The compiler is ``$CC`` if set, else ``cc`` or ``gcc`` on the ``PATH``.  The
flags are ``-O2 -fno-math-errno``: no ``-ffast-math`` (it would change the
results and the handling of NaN) and no ``-march=native`` (a cache directory
shared between machines must not hold code for another CPU).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

from .errors import CompilerError

__all__ = ["find_compiler", "cache_dir", "build_library", "FLAGS"]

FLAGS = ("-O2", "-fno-math-errno", "-fPIC", "-shared", "-std=c99")


@lru_cache(maxsize=1)
def find_compiler() -> str | None:
    """Path of the C compiler (``$CC``, ``cc`` or ``gcc``), or None if there is none."""
    for candidate in (os.environ.get("CC"), "cc", "gcc"):
        if candidate:
            path = shutil.which(candidate)
            if path:
                return path
    return None


def cache_dir() -> Path:
    """The directory holding compiled libraries (created if needed)."""
    env = os.environ.get("FBLIN_CACHE_DIR")
    if env:
        base = Path(env)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".cache") / "fblin" / "ad"
    try:
        base.mkdir(parents=True, exist_ok=True)
        if os.access(base, os.W_OK):
            return base
    except OSError:
        pass
    fallback = Path(tempfile.gettempdir()) / f"fblin-ad-{os.getuid() if hasattr(os, 'getuid') else 'user'}"
    fallback.mkdir(parents=True, exist_ok=True)
    return fallback


def build_library(source: str, *, use_cache: bool = True) -> ctypes.CDLL:
    """Compile ``source`` into a shared library (or reuse the cached one) and load it.

    Parameters
    ----------
    source : str
        C99 source code.
    use_cache : bool, default True
        False always recompiles (used by benchmarks to time a cold set-up).

    Returns
    -------
    ctypes.CDLL

    Raises
    ------
    CompilerError
        If no compiler is found or compilation fails (the message holds the
        compiler's output).
    """
    cc = find_compiler()
    if cc is None:
        raise CompilerError(
            "no C compiler found (looked for $CC, cc, gcc); install one, or use backend='numpy'"
        )
    key = hashlib.sha256("\0".join((source, cc, *FLAGS)).encode()).hexdigest()[:32]
    directory = cache_dir()
    target = directory / f"fblin_{key}.so"
    if use_cache and target.exists():
        return ctypes.CDLL(str(target))
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        src = Path(tmp) / "kernel.c"
        src.write_text(source)
        out = Path(tmp) / "kernel.so"
        proc = subprocess.run([cc, *FLAGS, "-o", str(out), str(src), "-lm"], capture_output=True, text=True)
        if proc.returncode != 0:
            raise CompilerError(
                f"compiling generated C code with {cc} failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}"
            )
        if not use_cache:
            # loaded from the temporary directory, removed afterwards (a loaded library stays mapped)
            return ctypes.CDLL(str(out))
        os.replace(out, target)
    return ctypes.CDLL(str(target))
