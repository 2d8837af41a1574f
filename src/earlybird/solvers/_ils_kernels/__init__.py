"""Compiled kernels of the ``ils`` solver (numba).

Three bundles (named tuples, which numba compiles field by field):

:class:`Routes`, the search state: one route per (drone u, round n),
r = u * N + n, stored as ``nodes[r, :length[r]]`` (target indices in
visiting order, depot implicit at both ends), with its metres ``rdist[r]``
and hover seconds ``rhover[r]``; ``where[i]`` is the route of target i or -1;
``edge[r, k]`` is the leg into position k (k = length: back to the depot).

:class:`Problem`, the fixed data: node coordinates ``x``, ``y`` (targets,
then depots from node ``depot0`` on), the leg-length ``matrix`` over those
nodes per route class ``route_key[r]`` when the scenario has restricted
airspace or wind on a small map (None: straight lines; in wind on a large
map one parameter vector per class, from which the kernels compute each
leg: :meth:`earlybird.model.wind_costs.WindCosts.kernel_params`), hovers,
values, the energy model's linear form (energy of route
r = ``hover_cost[u] * rhover[r] + distance_cost[u] * rdist[r]``), each route's
battery ``route_cap`` (-1: the drone is not available in that round), each
target's first round ``release`` (0-based; a mission in progress),
weights, neighbour lists and ``eps``, the smallest gain that counts
(relative to the extent of the points).

:class:`SearchParams`, what one call of :func:`search` runs.

The kernels are split as PyVRP splits its search: :mod:`.routes` (leg
lengths, insertion, removal, snapshots), :mod:`.operators` (2-opt, Or-opt),
:mod:`.scoring` (the objective), :mod:`.repair` (recreate),
:mod:`.construction` (a start) and :mod:`.sisr` (ruin and recreate with
annealing: :func:`search`).

numba's cache (``cache=True``) does not see a change in a function that a
cached one calls from another file (numba issue 1833): a kernel would run
with its callee's old code. :func:`_guard_cache` therefore stamps the cache
folders with a digest of every source of this package, and forgets the
package's cached kernels where the stamp differs, before any is loaded.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from types import ModuleType

from earlybird.engines.numba_cache import seed_user_cache, user_cache_folder, uses_user_cache

HERE = Path(__file__).resolve().parent
KERNEL_MODULES = ("routes", "operators", "scoring", "repair", "construction", "sisr")
"""The modules holding compiled kernels, in the order they import each other."""
STAMP = "earlybird-kernels.sha256"
"""The file in each cache folder naming the sources its kernels were compiled from."""


def sources_digest() -> str:
    """A digest of every source file of this package."""
    digest = hashlib.sha256()
    for path in sorted(HERE.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _guard_folder(folder: Path, digest: str) -> None:
    """Forget the package's cached kernels in ``folder`` unless its stamp is
    ``digest``; then stamp it (a new folder too, so that what numba writes
    there next is known to be of these sources). A folder that cannot be
    written is left as it is (numba does not write there either)."""
    stamp = folder / STAMP
    try:
        if stamp.read_text().strip() == digest:
            return
    except OSError:
        pass
    try:
        folder.mkdir(parents=True, exist_ok=True)  # stamped before numba writes there
        if not os.access(folder, os.W_OK):
            return
        for name in KERNEL_MODULES:
            for path in [*folder.glob(f"{name}.*.nbi"), *folder.glob(f"{name}.*.nbc")]:
                path.unlink(missing_ok=True)
        tmp = folder / f".{STAMP}.{os.getpid()}"
        tmp.write_text(digest + "\n")
        os.replace(tmp, stamp)
    except OSError:  # another process at it, or a read-only file: numba copes
        pass


def _guard_cache() -> None:
    digest = sources_digest()
    folders = {HERE / "__pycache__"}
    for name in KERNEL_MODULES:  # numba's user folder, where numba uses it
        module = str(HERE / f"{name}.py")
        user = user_cache_folder(module) if uses_user_cache(module) else None
        if user is not None:
            folders.add(user)
    for folder in sorted(folders):
        _guard_folder(folder, digest)


_guard_cache()  # before any kernel module is imported (numba loads at the first call)

from earlybird.solvers._ils_kernels import (  # noqa: E402 - after the cache guard
    construction,
    operators,
    repair,
    routes,
    scoring,
    sisr,
)
from earlybird.solvers._ils_kernels.bundles import (  # noqa: E402
    OR_OPT_MAX,
    Problem,
    Routes,
    SearchParams,
)
from earlybird.solvers._ils_kernels.construction import build_start  # noqa: E402
from earlybird.solvers._ils_kernels.operators import or_opt, two_opt  # noqa: E402
from earlybird.solvers._ils_kernels.repair import recreate  # noqa: E402
from earlybird.solvers._ils_kernels.routes import (  # noqa: E402
    best_position,
    insert_at,
    remove_span,
    route_edges,
)
from earlybird.solvers._ils_kernels.scoring import objective  # noqa: E402
from earlybird.solvers._ils_kernels.sisr import search  # noqa: E402

__all__ = ["OR_OPT_MAX", "Problem", "Routes", "SearchParams", "best_position", "build_start",
           "insert_at", "objective", "or_opt", "recreate", "remove_span", "route_edges",
           "search", "two_opt"]

MODULES: tuple[ModuleType, ...] = (routes, operators, scoring, repair, construction, sisr)
"""The kernel modules (:func:`earlybird.solvers.ils.compile_misses` counts over them)."""

# Last, once every type its index names exists (numba loads the cache at the
# first call): a read-only installation gets its kernels from the wheel.
for _module in MODULES:
    seed_user_cache(_module.__file__ or "")
