"""Safe outputs: file names from ids, checked output paths, atomic writes.

Nothing from an input file (a drone id, a scenario name) becomes a path as
it is. :func:`safe_names` turns ids into readable, unique file-name stems
made of ``[A-Za-z0-9._-]`` only, and :func:`inside` refuses any file that
would land outside its output folder. Every file is written to a unique
temporary name beside its destination and renamed over it
(:func:`atomic_write`), so two processes writing the same path never mix
their bytes, and an interrupted write leaves the old file or nothing.
"""

from __future__ import annotations

import hashlib
import os
import re
import secrets
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

from earlybird.errors import InputError, short

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
_RESERVED = {"con", "prn", "aux", "nul", *(f"com{k}" for k in range(10)),
             *(f"lpt{k}" for k in range(10))}
"""Names Windows refuses as files, whatever the extension."""
MAX_STEM = 60


def safe_names(ids: Iterable[str]) -> dict[str, str]:
    """A file-name stem for every id: readable, unique, and safe on any system.

    Runs of characters outside ``[A-Za-z0-9._-]`` become ``_``; leading dots
    and dashes are dropped (no hidden files, no option-like names); long ids
    are cut. An id that had to change, or whose stem another id already has
    (case-insensitively), gets the first 8 hex digits of its SHA-256, so
    ``"Hangar 2/North"`` becomes ``Hangar_2_North-1b6f0c3e`` and ``../../evil``
    ``evil-…``, never a path.
    """
    out: dict[str, str] = {}
    taken: set[str] = set()
    for text in ids:
        if text in out:
            continue
        stem = _UNSAFE.sub("_", text).lstrip(".-_")[:MAX_STEM].rstrip("._") or "item"
        if stem.lower().split(".")[0] in _RESERVED:  # "nul.txt" is reserved too
            stem = stem.replace(".", "_")
        if stem != text or stem.lower() in taken or stem.lower() in _RESERVED:
            stem = f"{stem}-{hashlib.sha256(text.encode('utf-8', 'surrogatepass')).hexdigest()[:8]}"
        while stem.lower() in taken:  # a hash collision among stems: extend it
            stem += "x"
        taken.add(stem.lower())
        out[text] = stem
    return out


def inside(folder: Path, name: str) -> Path:
    """``folder / name``, refusing anything that would not be directly in ``folder``."""
    path = folder / name
    if path.resolve().parent != folder.resolve() or Path(name).name != name:
        raise InputError(f"{folder}: refusing to write {short(name)} outside the output folder")
    return path


IMAGE_SUFFIXES = (".png", ".pdf", ".svg", ".svgz", ".jpg", ".jpeg", ".tif", ".tiff", ".webp",
                  ".eps", ".ps")
"""The image formats that the figures are written in (by matplotlib), by suffix."""


def check_output(path: str | os.PathLike[str], inputs: Iterable[str | os.PathLike[str]] = (),
                 option: str = "-o", image: bool = False,
                 outputs: Mapping[str, str | os.PathLike[str] | None] | None = None) -> Path:
    """Check, before any work, that ``path`` can be written as a file.

    Refuses a folder, a path equal to one of ``inputs`` (it would overwrite
    an input) or to another output (``outputs``: option -> path), and a
    folder that cannot be created or written; with
    ``image``, a suffix that is no image format (:data:`IMAGE_SUFFIXES`).
    Creates the missing parent folders. An existing device, FIFO or socket
    (``/dev/null``) is written into, never replaced (:func:`atomic_path`).
    """
    target = Path(path)
    if str(path) == "-":  # standard output
        if image:
            raise InputError(f"{option}: -: an image is written to a file (name one)")
        return target
    if target.is_dir():
        raise InputError(f"{option}: {short(str(path))} is a folder; give a file name")
    for other, where in (outputs or {}).items():
        if where is not None and _same_file(target, Path(where)):
            raise InputError(f"{option}: {short(str(path))} is also the {other} output; give "
                             "each output its own file")
    for source in inputs:
        if _same_file(target, Path(source)):
            raise InputError(f"{option}: {short(str(path))} is also an input file; refusing to "
                             "overwrite it (write to another file)")
    if image and target.suffix.lower() not in IMAGE_SUFFIXES and not _special(target):
        raise InputError(f"{option}: {short(str(path))}: the image format is named by the "
                         f"suffix, one of {', '.join(IMAGE_SUFFIXES)}")
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{option}: cannot create the folder {short(str(parent))} "
                         f"({exc.strerror or exc})") from None
    if not parent.is_dir():
        raise InputError(f"{option}: {short(str(parent))} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK) or (target.exists()
                                                    and not os.access(target, os.W_OK)):
        raise InputError(f"{option}: cannot write {short(str(path))} (permission denied)")
    return target


def check_output_folder(path: str | os.PathLike[str], option: str = "-o") -> Path:
    """Check (and create) an output folder before any work."""
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise InputError(f"{option}: {short(str(path))} is a file; give a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{option}: cannot create the folder {short(str(path))} "
                         f"({exc.strerror or exc})") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{option}: cannot write into {short(str(path))} (permission denied)")
    return folder


def _same_file(a: Path, b: Path) -> bool:
    """Whether two paths name one file (also one that does not exist yet)."""
    try:
        if a.resolve() == b.resolve():
            return True
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _special(path: Path) -> bool:
    """An existing file that is not a regular one: a device, a FIFO, a socket."""
    try:
        return path.exists() and not path.is_file()
    except OSError:
        return False


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A new, uniquely named temporary path beside ``path`` (same suffix, so
    that writers which go by the extension work) that replaces ``path`` when
    the block ends without an error, and is removed otherwise.

    An existing target that is not a regular file (``/dev/null``, a FIFO) is
    never renamed over: the temporary file is made in the temporary folder and
    its bytes are then written into the target; ``-`` is standard output.
    """
    target = Path(path)
    if str(path) == "-":  # standard output: the bytes go there once written
        import shutil
        import sys
        import tempfile

        fd, name = tempfile.mkstemp(suffix=".tmp", prefix=".earlybird.")
        os.close(fd)
        tmp = Path(name)
        try:
            yield tmp
            sys.stdout.flush()
            with tmp.open("rb") as src:
                shutil.copyfileobj(src, sys.stdout.buffer)
            sys.stdout.flush()
        finally:
            tmp.unlink(missing_ok=True)
        return
    if _special(target):
        import shutil
        import tempfile

        fd, name = tempfile.mkstemp(suffix=target.suffix or ".tmp", prefix=".earlybird.")
        os.close(fd)
        tmp = Path(name)
        try:
            yield tmp
            with tmp.open("rb") as src, target.open("wb") as out:
                shutil.copyfileobj(src, out)
        finally:
            tmp.unlink(missing_ok=True)
        return
    while True:
        tmp = target.with_name(f".{target.stem[:40]}.{secrets.token_hex(6)}{target.suffix}")
        try:  # created here, exclusively, with the user's umask
            os.close(os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
            break
        except FileExistsError:
            continue
        except OSError as exc:  # named by the output asked for, not the temporary name
            raise InputError(f"{target}: cannot write ({exc.strerror or exc})") from None
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write(path: str | os.PathLike[str], data: str | bytes) -> None:
    """Write ``data`` to ``path`` atomically (see the module docstring)."""
    with atomic_path(path) as tmp:
        if isinstance(data, str):
            tmp.write_text(data, encoding="utf-8")
        else:
            tmp.write_bytes(data)

