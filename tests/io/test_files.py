"""Safe outputs: ids never become paths, outputs are checked first, writes are atomic."""

import json
import os
import re
import subprocess
import sys
import threading

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from earlybird.errors import InputError
from earlybird.io.files import check_output, check_output_folder, inside, safe_names
from earlybird.io.formats import write_json

SAFE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


@pytest.mark.parametrize("text", ["../../evil", "/tmp/x", "Hangar 2/North", "..", ".", "",
                                  "CON", "nul.txt", "-rf", ".hidden", "a\x00b", "é/ü",
                                  "x" * 500])
def test_a_hostile_id_becomes_a_plain_file_name(text):
    (name,) = safe_names([text]).values()
    assert SAFE.match(name) and "/" not in name and ".." not in name.split(".")[0:1]
    assert len(name) <= 80 and name.lower().split(".")[0] not in ("con", "nul")


def test_a_plain_id_is_kept_as_it_is():
    assert safe_names(["u1", "drone-2.b"]) == {"u1": "u1", "drone-2.b": "drone-2.b"}


@settings(max_examples=200, deadline=None)
@given(st.lists(st.text(min_size=1, max_size=12), min_size=1, max_size=8, unique=True))
def test_names_are_unique_even_case_insensitively(ids):
    names = safe_names(ids)
    assert len({n.lower() for n in names.values()}) == len(ids)
    assert all(SAFE.match(n) for n in names.values())


def test_inside_refuses_anything_outside_the_folder(tmp_path):
    assert inside(tmp_path, "a.plan") == tmp_path / "a.plan"
    for bad in ("../a.plan", "/tmp/a.plan", "sub/a.plan"):
        with pytest.raises(InputError, match="outside the output folder"):
            inside(tmp_path, bad)


def test_an_output_equal_to_an_input_or_a_folder_is_refused(tmp_path):
    src = tmp_path / "s.json"
    src.write_text("{}")
    with pytest.raises(InputError, match="also an input file"):
        check_output(tmp_path / "." / "s.json", [src])
    with pytest.raises(InputError, match="is a folder"):
        check_output(tmp_path, [src])
    with pytest.raises(InputError, match="is a file; give a folder"):
        check_output_folder(src)
    assert check_output(tmp_path / "new" / "deeper" / "p.json").parent.is_dir()


def test_concurrent_writers_never_mix_their_bytes(tmp_path):
    """Writers of one path each rename their own temporary file: the result is
    one writer's whole document, and no temporary file is left behind."""
    path = tmp_path / "p.json"
    docs = [{"writer": k, "data": [k] * 20_000} for k in range(8)]
    threads = [threading.Thread(target=write_json, args=(d, path)) for d in docs]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert json.loads(path.read_text()) in docs
    assert os.listdir(tmp_path) == ["p.json"]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "p.json"
    write_json({"old": True}, path)
    with pytest.raises(ValueError):
        write_json({"bad": float("nan")}, path)  # not JSON: refused before the rename
    assert json.loads(path.read_text()) == {"old": True}
    assert os.listdir(tmp_path) == ["p.json"]


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0
                    or not os.path.exists("/usr/bin/setpriv"),
                    reason="needs root to run the CLI as another user")
def test_a_read_only_output_folder_is_one_line_for_every_writing_command(tmp_path_factory):
    """As an unprivileged user (root ignores permissions), every writing command
    refuses a folder it cannot write, in one line with exit 2, before any work."""
    import shutil
    import tempfile

    base = tempfile.mkdtemp(prefix="eb-ro-")
    try:
        os.chmod(base, 0o755)
        scn = os.path.join(base, "s.json")
        subprocess.run([sys.executable, "-m", "earlybird.cli", "generate", "--preset", "fig1",
                        "--targets", "10", "-o", scn], check=True, capture_output=True)
        plan = os.path.join(base, "p.json")
        subprocess.run([sys.executable, "-m", "earlybird.cli", "plan", scn, "-a", "gap", "-o",
                        plan], check=True, capture_output=True)
        for path in (scn, plan):
            os.chmod(path, 0o644)
        locked = os.path.join(base, "locked")
        os.mkdir(locked, 0o555)
        out = os.path.join(locked, "x")
        commands = [["generate", "-o", out + ".json"], ["plan", scn, "-a", "gap", "-o", out],
                    ["plot", scn, plan, "-o", out + ".png"],
                    ["report", scn, plan, "-o", out + ".html"],
                    ["timeline", scn, plan, "-o", out + ".csv"],
                    ["convert", scn, "--from", "scenario", "-o", out + ".json"],
                    ["export", scn, plan, "--format", "kml", "--origin", "2,48", "-o", locked]]
        for argv in commands:
            proc = subprocess.run(["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups",
                                   sys.executable, "-m", "earlybird.cli", *argv],
                                  capture_output=True, text=True, env={**os.environ,
                                                                       "HOME": base})
            assert proc.returncode == 2, (argv, proc.stderr)
            assert proc.stderr.count("\n") == 1 and "permission denied" in proc.stderr, argv
    finally:
        shutil.rmtree(base, ignore_errors=True)


def test_a_write_that_cannot_start_names_the_output_not_its_temporary_file():
    from earlybird.errors import InputError
    from earlybird.io.files import atomic_write

    with pytest.raises(InputError, match=r"^/proc/plan\.json: cannot write \("):
        atomic_write("/proc/plan.json", "{}")  # /proc takes no new files, even as root
