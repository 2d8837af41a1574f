"""Build hook: compile the ils kernels into the wheel (see earlybird/_warm.py).

Everything else is in pyproject.toml. The hook never fails a build: without
numba in the build environment, or on any error, the kernels are compiled
at the first run instead.
"""

import os
import subprocess
import sys

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildPyWithKernels(build_py):
    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False) or os.environ.get("EARLYBIRD_NO_PRECOMPILE"):
            return  # an editable install compiles in the source tree at the first run
        # The build's own package first, then what this build sees (pip's build
        # environment, with numba, reaches us through the path)
        path = [os.path.abspath(self.build_lib), *sys.path]
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in path if p)}
        try:
            subprocess.run([sys.executable, "-m", "earlybird._warm"], env=env,
                           check=True, timeout=900, capture_output=True)
            print("earlybird: ils kernels compiled into the build")
        except (OSError, subprocess.SubprocessError) as exc:
            detail = (getattr(exc, "stderr", b"") or b"").decode(errors="replace").strip()
            print(f"earlybird: ils kernels not precompiled ({type(exc).__name__}: "
                  f"{detail.splitlines()[-1] if detail else exc}); the first run compiles them")


setup(cmdclass={"build_py": BuildPyWithKernels})
