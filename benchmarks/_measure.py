"""Run a child process and measure its wall time and its own peak memory."""

from __future__ import annotations

import contextlib
import os
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path


def run_child(cmd: list[str]) -> tuple[float, float, str]:
    """Wall seconds, the child's peak RSS in MiB (``wait4``), and its stdout."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        start = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, text=True)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - start
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}: {err.read().strip()}")
        return wall, usage.ru_maxrss / 1024.0, out.read()


@contextlib.contextmanager
def reference_tree(repo: Path, commit: str) -> Iterator[Path]:
    """A checkout of ``commit`` in a temporary git worktree (its root), removed after."""
    with tempfile.TemporaryDirectory() as tmp:
        ref = Path(tmp) / "ref"
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(ref), commit],
                       cwd=repo, check=True)
        try:
            yield ref
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(ref)], cwd=repo,
                           check=False)
