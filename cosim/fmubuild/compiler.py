"""The C compiler step of every FMU this package builds, with a cache of compiled objects.

A study builds one plant FMU per case, each in a process of its own, and most of a build's
time is gcc's. A native plant FMU has three translation units (:mod:`cosim.fmubuild.native`):
the FMI wrapper and the CasADi-generated ``model_ode.c`` are the same for every plant of one
order, whatever its axis and coefficients (those are FMU parameters, not literals, and every
FMU names its generated functions alike), and only the small ``model_data.c`` (GUID, start
values) is the plant's own. Each translation unit is therefore compiled on its own (``gcc
-c``, the flags of a one-step build) and its object kept in a content-addressed cache, like
``ccache``, so that after the first plant of an order only ``model_data.c`` compiles: the key
is the SHA-256 of the compiler (its path and ``--version``), the flags, the file name and
the *preprocessed* source (``gcc -E -P``, so every header, system ones too, and every macro
is part of it). The objects are then linked into the shared library. A hit gives the object
that the same compiler made from the same preprocessed text, so the binary behaves exactly
as one built from scratch.

The cache lives in ``$COSIM_OBJECT_CACHE`` if set (``off``: no cache), else
``$XDG_CACHE_HOME/cosim/objects`` (``~/.cache/cosim/objects``), as pymoca keeps its parse
cache in ``~/.cache/pymoca``. Entries are written atomically (several case processes may
build at once), and a process that misses an object another one is compiling waits for it
(a lock file per entry) rather than compiling it too; a folder that cannot be written just
means no cache.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

from cosim.errors import CosimError

try:
    import fcntl
except ImportError:  # Windows: no lock, each process compiles its own misses
    fcntl = None

#: Compile flags of every translation unit (and of the link).
CFLAGS = ("-fPIC", "-O2", "-std=c99", "-Wall")

_locking = True


def use_locks(on: bool) -> None:
    """Whether this process takes an object's lock while it compiles it (and so waits for one
    that another process is compiling); on by default. A process that only builds ahead at the
    lowest priority (:mod:`cosim.warmup`) turns it off: a case must never wait for an object
    that a process which gets no CPU is compiling (it compiles its own instead)."""
    global _locking
    _locking = bool(on)


def cache_dir() -> Path | None:
    """The object cache folder, or None when ``COSIM_OBJECT_CACHE=off``."""
    env = os.environ.get("COSIM_OBJECT_CACHE")
    if env is not None:
        return None if env.strip().lower() in ("", "off", "0", "no") else Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or "~/.cache"
    return Path(base).expanduser() / "cosim" / "objects"


@lru_cache(maxsize=8)
def _compiler_identity(path: str) -> bytes:
    proc = subprocess.run([path, "--version"], capture_output=True)
    return path.encode() + b"\0" + proc.stdout


def _run(cmd, cwd, what):
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        msg = (proc.stderr.strip().splitlines() or ["(no output)"])[0]
        raise CosimError(f"gcc failed building {what}: {msg}")
    return proc.stdout


def build_shared(sources: list[Path], include: Path, out: Path) -> None:
    """Compile ``sources`` (C files, headers in ``include``) and link them into the shared
    library ``out`` with ``-lm``; objects come from the cache when their key is there.

    The compiler is ``$CC`` (default gcc). Raises CosimError when it is missing or fails.
    """
    cc = os.environ.get("CC", "gcc")
    cc_path = shutil.which(cc)
    if cc_path is None:
        raise CosimError(f"C compiler {cc!r} not found on PATH (set CC)")
    out.parent.mkdir(parents=True, exist_ok=True)
    include = Path(include).resolve()
    cache = cache_dir()
    with tempfile.TemporaryDirectory(prefix="cosim_cc_") as tmp:
        objects, todo = [], []
        for i, src in enumerate(sources):
            src = Path(src).resolve()
            obj = Path(tmp) / f"{i}_{src.stem}.o"
            objects.append(obj)
            flags = [*CFLAGS, "-I", str(include)]
            # compiled from its own folder by bare name: the object names the file, not the path
            compile_cmd = [cc_path, "-c", *flags, src.name, "-o", str(obj)]
            key = None
            if cache is not None:
                key = cache / f"{_object_key(cc_path, flags, src, include, out.name)}.o"
                if key.is_file():
                    shutil.copyfile(key, obj)
                    continue
            todo.append((compile_cmd, src.parent, obj, key))
        with contextlib.ExitStack() as held:
            for key in sorted(k for *_, k in todo if k is not None and _locking):  # one order: no deadlock
                held.enter_context(_compiling(key))
            # another process may have compiled it while this one waited for the lock
            todo = [t for t in todo if not (t[3] is not None and _take(t[3], t[2]))]
            _compile(todo, out.name)
        _run([cc_path, "-shared", *CFLAGS, *map(str, objects), "-o", str(out), "-lm"], tmp, out.name)


#: ``raw digest -> object key`` of the sources preprocessed in this process (see _object_key).
_KEYS = {}


def _object_key(cc_path, flags, src: Path, include: Path, what) -> str:
    """The cache key of compiling ``src``: the SHA-256 of the compiler, the flags, the file name
    and the preprocessed text (``gcc -E -P``; the flags but not the include folder, a temporary
    one: its headers are in the text).

    Each case's FMU has the same wrapper and ODE sources as the plants of its order before it,
    and preprocessing one costs a gcc run (20-40 ms). In one process the text is taken again for
    a file whose bytes, headers (every ``.h`` beside it and in ``include``: the only files the
    sources include from there) and flags are those of one preprocessed before; the system
    headers do not change under a running process."""
    raw = hashlib.sha256(_compiler_identity(cc_path))
    for part in (repr(CFLAGS).encode(), src.name.encode(), src.read_bytes()):
        raw.update(b"\0" + part)
    for h in sorted({*src.parent.glob("*.h"), *include.glob("*.h")}):
        raw.update(b"\0" + h.name.encode() + b"\0" + h.read_bytes())
    known = _KEYS.get(raw.digest())
    if known is None:
        text = _run([cc_path, "-E", "-P", *flags, src.name], src.parent, what)
        digest = hashlib.sha256(_compiler_identity(cc_path))
        for part in (repr(CFLAGS), src.name, text):
            digest.update(b"\0" + part.encode())
        known = _KEYS[raw.digest()] = digest.hexdigest()
    return known


def _take(key: Path, obj: Path) -> bool:
    """Copy the cached object ``key`` to ``obj`` if it is there."""
    try:
        shutil.copyfile(key, obj)
    except FileNotFoundError:
        return False
    return True


def _compile(todo, what: str) -> None:
    """Run the compile commands at once (a build has two or three translation units) and
    store each object in the cache."""
    procs = [(subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True),
              obj, key) for cmd, cwd, obj, key in todo]
    failed = None
    for proc, obj, key in procs:
        _, err = proc.communicate()
        if proc.returncode != 0:
            failed = failed or (err.strip().splitlines() or ["(no output)"])[0]
        elif key is not None:
            _store(obj, key)
    if failed:
        raise CosimError(f"gcc failed building {what}: {failed}")


@contextlib.contextmanager
def _compiling(key: Path):
    """Hold ``<key>.lock`` while this process compiles the object of ``key``: the case
    processes of a study start together and often need the same objects first, and one of
    them compiling while the others wait is faster on few cores than each compiling its own.
    Advisory only (the entries are written atomically either way): without ``fcntl`` or a
    writable cache folder there is no lock. The lock file is removed once the object is
    stored, so a later holder of a stale lock file finds the object there."""
    if fcntl is None:
        yield
        return
    lock = key.with_suffix(".lock")
    try:
        key.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        try:
            os.unlink(lock)
        except OSError:
            pass
        os.close(fd)


def _store(obj: Path, key: Path) -> None:
    """Put an object into the cache atomically; a cache that cannot be written is skipped."""
    part = None
    try:
        key.parent.mkdir(parents=True, exist_ok=True)
        fd, part = tempfile.mkstemp(dir=key.parent, suffix=".part")
        with os.fdopen(fd, "wb") as f:
            f.write(obj.read_bytes())
        os.replace(part, key)
    except OSError:
        if part is not None and os.path.exists(part):
            os.unlink(part)
