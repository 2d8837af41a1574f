"""The kernels compiled into the package reach numba's user cache folder
(issue #14, item 15: a read-only installation starts without compiling)."""

from __future__ import annotations

import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("numba")

from earlybird.engines import numba_cache as _numba_cache  # noqa: E402


def _fake_module(tmp_path: Path, stamp: bytes = b"source-hash") -> Path:
    """A module with a 'compiled' cache of one function in its __pycache__."""
    package = tmp_path / "pkg"
    (package / "__pycache__").mkdir(parents=True)
    module = package / "kernels.py"
    module.write_text("def f():\n    return 1\n")
    import numba

    for name, data in (("kernels.f-1.py311", b"code-1"), ("kernels.g-4.py311", b"code-2")):
        (package / "__pycache__" / f"{name}.1.nbc").write_bytes(data)
        with (package / "__pycache__" / f"{name}.nbi").open("wb") as f:
            pickle.dump(numba.__version__, f)
            f.write(pickle.dumps((stamp, {("sig", "cpu"): f"{name}.1.nbc"})))
    return module


@pytest.fixture
def cache_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    from numba.core import config

    folder = tmp_path / "user-cache"
    monkeypatch.setattr(config, "CACHE_DIR", str(folder))
    return folder


def test_copies_index_and_data_where_numba_looks(tmp_path, cache_dir):
    module = _fake_module(tmp_path)
    assert _numba_cache.seed_user_cache(str(module)) == 4
    target = _numba_cache.user_cache_folder(str(module))
    assert target is not None and target.is_relative_to(cache_dir)
    assert sorted(p.name for p in target.iterdir()) == sorted(
        p.name for p in (module.parent / "__pycache__").iterdir())
    assert (target / "kernels.f-1.py311.1.nbc").read_bytes() == b"code-1"
    assert not list(target.glob(".*.tmp"))


def test_keeps_a_fresh_index_and_replaces_a_stale_one(tmp_path, cache_dir):
    module = _fake_module(tmp_path)
    _numba_cache.seed_user_cache(str(module))
    target = _numba_cache.user_cache_folder(str(module))
    fresh = target / "kernels.f-1.py311.nbi"
    fresh.write_bytes(fresh.read_bytes() + b"")  # same version and stamp: kept
    assert _numba_cache.seed_user_cache(str(module)) == 0
    import numba

    with (target / "kernels.g-4.py311.nbi").open("wb") as f:  # an older source
        pickle.dump(numba.__version__, f)
        f.write(pickle.dumps((b"old-hash", {})))
    assert _numba_cache.seed_user_cache(str(module)) == 2
    assert _numba_cache._index_head(target / "kernels.g-4.py311.nbi")[1] == b"source-hash"


def test_nothing_when_numba_uses_the_package_folder(tmp_path, monkeypatch):
    from numba.core import config

    monkeypatch.setattr(config, "CACHE_DIR", "")
    module = _fake_module(tmp_path)
    assert _numba_cache.seed_user_cache(str(module)) == 0  # writable: numba's own


def test_read_only_folder_seeds_the_user_cache(tmp_path, monkeypatch):
    from numba.core import config

    monkeypatch.setattr(config, "CACHE_DIR", "")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setattr(_numba_cache, "_writable", lambda folder: False)
    module = _fake_module(tmp_path)
    assert _numba_cache.seed_user_cache(str(module)) == 4
    assert _numba_cache.user_cache_folder(str(module)).is_relative_to(tmp_path / "xdg")


def test_incomplete_shipped_cache_is_not_copied(tmp_path, cache_dir):
    module = _fake_module(tmp_path)
    (module.parent / "__pycache__" / "kernels.g-4.py311.1.nbc").unlink()
    assert _numba_cache.seed_user_cache(str(module)) == 2  # f only


def test_a_plan_loads_the_shipped_kernels_from_another_cache_folder(tmp_path):
    """End to end: a fresh NUMBA_CACHE_DIR (where numba then looks first) gets the
    package's compiled kernels, and the plan says nothing about compiling."""
    from earlybird.engines.numba_cache import compiled
    from earlybird.model.generate import generate_scenario
    from earlybird.solvers import _ils_kernels
    from earlybird.solvers.ils import solve_ils

    solve_ils(generate_scenario("fig1", seed=1, targets=12, drones=2, rounds=2),
              iterations=300, restarts=2)  # the package's own cache is complete now
    if not compiled(_ils_kernels.search):
        pytest.skip("numba does not cache beside the package here")
    code = ("import sys; from earlybird.model.generate import generate_scenario;"
            "from earlybird.solvers.ils import solve_ils;"
            "solve_ils(generate_scenario('fig1', seed=1, targets=12, drones=2, rounds=2),"
            " iterations=300, restarts=2)")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "compiling" not in proc.stderr
    assert list((tmp_path / "numba").rglob("sisr.search-*.nbi"))
    shutil.rmtree(tmp_path / "numba")


def test_the_kernel_cache_guard_forgets_kernels_of_other_sources(tmp_path):
    """numba does not see a change in a callee of another file (numba issue
    1833): the guard stamps a cache folder with the digest of every kernel
    source and forgets the package's kernels where the stamp differs (only
    those: other files stay), keeping them where it matches."""
    from earlybird.solvers import _ils_kernels as kernels

    folder = tmp_path / "cache"
    folder.mkdir()
    ours = [folder / "operators.two_opt-15.py311.nbi", folder / "sisr.search-40.py311.1.nbc"]
    other = folder / "labelling.route-3.py311.nbi"
    for path in [*ours, other]:
        path.write_bytes(b"compiled")
    (folder / kernels.STAMP).write_text("the digest of older sources\n")
    kernels._guard_folder(folder, kernels.sources_digest())
    assert not any(path.exists() for path in ours) and other.exists()
    assert (folder / kernels.STAMP).read_text().strip() == kernels.sources_digest()
    for path in ours:
        path.write_bytes(b"compiled again")
    kernels._guard_folder(folder, kernels.sources_digest())
    assert all(path.exists() for path in ours)  # the same sources: kept
    fresh = tmp_path / "new"  # a folder numba has not made yet is stamped beforehand
    kernels._guard_folder(fresh, kernels.sources_digest())
    assert (fresh / kernels.STAMP).read_text().strip() == kernels.sources_digest()


def test_an_edited_callee_in_another_kernel_file_is_recompiled(tmp_path):
    """End to end, on a copy of the package: 2-opt (operators.py) is loaded
    from the cache; then only routes.py changes (every straight leg counted
    twice) and the next process must not run the cached 2-opt with the old
    leg length compiled into it: with the guard it reports twice the metres."""
    src = tmp_path / "src"
    shutil.copytree(Path(__file__).resolve().parents[2] / "src" / "earlybird", src / "earlybird",
                    ignore=shutil.ignore_patterns("__pycache__"))
    code = ("import numpy as np; from earlybird.solvers import _ils_kernels as K;"
            "x = np.array([0., 3., 1., 2., 0.]); y = np.array([0., 0., 1., 0., 2.]);"
            "nodes = np.zeros((1, 5), np.int64); nodes[0, :4] = [1, 2, 3, 0];"
            "length = np.array([4]); edge = np.zeros((1, 6)); rdist = np.zeros(1);"
            "K.two_opt(nodes, length, rdist, edge, 0, x, y, None, (4, 4), 1e-9);"
            "print(float(rdist[0]), sum(K.two_opt.stats.cache_misses.values()))")
    env = {**os.environ, "PYTHONPATH": str(src)}
    env.pop("NUMBA_CACHE_DIR", None)

    def run() -> tuple[float, int]:
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, timeout=600, cwd=tmp_path)
        assert out.returncode == 0, out.stderr
        metres, misses = out.stdout.split()
        return float(metres), int(misses)

    first, _ = run()
    again, misses = run()
    assert again == first and misses == 0  # loaded from the cache
    routes = src / "earlybird" / "solvers" / "_ils_kernels" / "routes.py"
    text = routes.read_text()
    straight = "return math.sqrt((x[a] - x[b]) ** 2 + (y[a] - y[b]) ** 2)"
    assert straight in text
    routes.write_text(text.replace(straight, "return 2.0 * " + straight.removeprefix("return ")))
    doubled, misses = run()
    assert misses > 0 and doubled == pytest.approx(2 * first)  # not the stale kernel
