"""Output files that are never half-written.

Every file agr-plan writes (plan trees, POMDP exports, tables, figures,
generated domains) goes through :func:`atomic_output`: the data is written
to a temporary file in the target's directory and renamed over the target
only when complete, so an error, Ctrl-C or SIGTERM mid-write leaves the old
file untouched and no fragment behind (``os.replace`` is atomic on POSIX
within one file system).

:func:`check_output_path` validates a path before any work is done: its
suffix is one of the known formats, its directory exists and is writable,
and it is not one of the run's input files.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import IO, Iterable, Iterator

from agr_plan.errors import ExportError, OptionError


@contextlib.contextmanager
def atomic_output(path: str | Path, mode: str = "w", *, encoding: str | None = "utf-8",
                  newline: str | None = None) -> Iterator[IO]:
    """Open a temporary file beside ``path`` for writing; on a clean exit
    of the ``with`` block it replaces ``path``, on any exception (including
    KeyboardInterrupt) it is removed and ``path`` is left as it was."""
    path = Path(path)
    binary = "b" in mode
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent or Path("."))
    except OSError as e:
        raise ExportError(f"cannot write {path}: {e.strerror}") from None
    try:
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else
                                                       {"encoding": encoding, "newline": newline})) as f:
            yield f
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(e, OSError) and not isinstance(e, (BrokenPipeError,)):
            raise ExportError(f"cannot write {path}: {e.strerror or e}") from None
        raise


def write_text(path: str | Path, text: str, *, newline: str | None = None) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_output(path, "w", newline=newline) as f:
        f.write(text)


def write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_output(path, "wb", encoding=None) as f:
        f.write(data)


def make_dir(path: str | Path, option: str) -> Path:
    """Create the output folder ``path`` (and its parents) if needed;
    :class:`OptionError` naming ``option`` when that is impossible (a file
    in the way, no permission, ``/dev/null/x``)."""
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OptionError(f"{option} {path}: cannot create the folder: {e.strerror or e}") from None
    return p


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_output_path(path: str | Path, *, option: str, formats: Iterable[str] | None = None,
                      inputs: Iterable[str | Path] = ()) -> Path:
    """Check before any work that ``path`` can be written: a known suffix
    (when ``formats`` is given), an existing writable directory, not a
    directory itself, and not one of ``inputs``.  Raises
    :class:`OptionError` naming ``option``."""
    p = Path(path)
    if formats is not None:
        formats = tuple(formats)
        if p.suffix.lower() not in formats:
            raise OptionError(f"{option} {path}: unknown format {p.suffix!r}; use one of {', '.join(formats)}")
    if p.is_dir():
        raise OptionError(f"{option} {path}: is a directory")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise OptionError(f"{option} {path}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OptionError(f"{option} {path}: directory {parent} is not writable")
    if p.exists() and not os.access(p, os.W_OK):
        raise OptionError(f"{option} {path}: file is not writable")
    resolved = p.resolve()
    for inp in inputs:
        if inp is not None and Path(inp).resolve() == resolved:
            raise OptionError(f"{option} {path}: would overwrite the input file {inp}")
    return p


def check_output_dir(path: str | Path, *, option: str, files: Iterable[str] = (),
                     inputs: Iterable[str | Path] = ()) -> Path:
    """Check before any work that the folder ``path`` can receive ``files``:
    it is a writable directory, or it can be created (its nearest existing
    ancestor is a writable directory); and each of ``files`` in it passes
    :func:`check_output_path` (so none is an input).  Raises
    :class:`OptionError` naming ``option``."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OptionError(f"{option} {path}: is a file, not a directory")
    ancestor = p
    while not ancestor.exists():
        if ancestor.parent == ancestor:
            break
        ancestor = ancestor.parent
    if ancestor.exists() and not ancestor.is_dir():
        raise OptionError(f"{option} {path}: {ancestor} is not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OptionError(f"{option} {path}: directory {ancestor} is not writable")
    if p.is_dir():
        for name in files:
            check_output_path(p / name, option=option, inputs=inputs)
    return p
