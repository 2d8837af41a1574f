"""Kernels compiled into the wheel, also for a read-only installation.

The wheel build (``setup.py``) leaves numba's cache of the kernels in the
package's ``__pycache__``. numba loads it from there only when that folder
is writable; otherwise it looks in the user's cache folder (or in
``NUMBA_CACHE_DIR``) and would compile for 20 s. :func:`seed_user_cache`
copies the shipped cache there first, so a system-wide, read-only
installation starts as fast as a writable one.

numba's index files hold the numba version and a hash of the module's
source, and its entries are keyed by the CPU: a copy that does not match
is ignored by numba (and the kernels are compiled as without it), so the
copy can never make a run use code of another source or machine.
"""

from __future__ import annotations

import os
import pickle
import tempfile
from pathlib import Path
from typing import Any


def _writable(folder: Path) -> bool:
    """numba's own test: can a temporary file be made there."""
    try:
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def _index_head(path: Path) -> tuple[object, object, dict] | None:
    """(numba version, source stamp, overloads) of an index file, None if unreadable."""
    try:
        with path.open("rb") as f:
            version = pickle.load(f)
            stamp, overloads = pickle.loads(f.read())
    except Exception:  # noqa: BLE001 - a missing or foreign file is simply not ours
        return None
    return version, stamp, overloads


def _copy(source: Path, target: Path) -> None:
    """Copy under a unique temporary name, then rename: never half a file."""
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as out:
            out.write(source.read_bytes())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def user_cache_folder(module_file: str) -> Path | None:
    """Where numba caches a module's functions instead of beside it:
    ``NUMBA_CACHE_DIR`` when set (numba then always uses it), else the
    user's cache folder (used when the module's folder is read-only)."""
    try:
        from numba.core import caching, config
    except ImportError:  # pragma: no cover - numba is what needs this
        return None

    def probe() -> None: ...

    locator = (caching.UserProvidedCacheLocator if getattr(config, "CACHE_DIR", "")
               else caching.UserWideCacheLocator)(probe, module_file)
    return Path(locator.get_cache_path())


def _numba_cache_dir() -> str:
    try:
        from numba.core import config
    except ImportError:  # pragma: no cover
        return ""
    return str(getattr(config, "CACHE_DIR", "") or "")


def uses_user_cache(module_file: str) -> bool:
    """Whether numba caches ``module_file``'s kernels in its user folder
    (:func:`user_cache_folder`) rather than beside the package: with
    ``NUMBA_CACHE_DIR`` set, or when the package's ``__pycache__`` cannot be
    written."""
    shipped = Path(module_file).parent / "__pycache__"
    if _numba_cache_dir():
        return True
    return shipped.is_dir() and not _writable(shipped) or not shipped.is_dir() and not (
        os.access(shipped.parent, os.W_OK))


def seed_user_cache(module_file: str) -> int:
    """Copy the kernels compiled into the package to numba's user cache folder.

    Does nothing when the package's ``__pycache__`` holds no compiled
    kernels, or is writable and ``NUMBA_CACHE_DIR`` is unset (numba uses
    it). An index already in the user folder is kept when it is of the same
    numba version and source (numba may have added entries to it); a stale
    or missing one is replaced by the shipped index and its data files. Never raises: at worst numba
    compiles, as it would without this. Returns the number of files copied.
    """
    shipped = Path(module_file).parent / "__pycache__"
    stem = Path(module_file).stem
    try:
        indexes = sorted(shipped.glob(f"{stem}.*.nbi"))
        if not indexes or (not _numba_cache_dir() and _writable(shipped)):
            return 0
        target = user_cache_folder(module_file)
        if target is None:
            return 0
        target.mkdir(parents=True, exist_ok=True)
        copied = 0
        for index in indexes:
            head = _index_head(index)
            if head is None:
                continue
            present = _index_head(target / index.name)
            if present is not None and present[:2] == head[:2]:
                continue  # fresh already (perhaps with more entries than ours)
            data = [shipped / name for name in head[2].values()]
            if not all(path.is_file() for path in data):
                continue
            for path in data:  # data first, the index that names them last
                _copy(path, target / path.name)
            _copy(index, target / index.name)
            copied += len(data) + 1
        return copied
    except OSError:
        return 0


def compiled(dispatcher: Any) -> bool:
    """Whether numba's cache holds compiled code of this function's current source
    (numba keeps its cache beside the package, or in the user's cache folder
    when the package folder is read-only)."""
    try:
        return bool(dispatcher._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - numba internals moved: say nothing rather than wrong
        return True
