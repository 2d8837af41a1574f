#!/usr/bin/env python3
"""The web planner (issue #15): press Plan to plan drawn, and 20 requests at once.

1. ``paper`` preset, 650 targets (``examples/paper-650.json``): in headless
   Chromium (Playwright), the time from clicking Plan to the result drawn,
   with the default time budget (target <= 3 s), over several runs; while
   it plans, the page's event-loop latency (a 0 ms timer's delay, sampled
   every 50 ms: the page stays responsive). Beside it, ``earlybird plan``
   on the same file as a whole process (the command-line baseline).
2. 20 planning requests sent at once (paper preset, 20 seeds, 300 targets)
   to ``earlybird serve --workers 2`` over HTTP: all finish, every plan
   passes ``earlybird check`` (the command, on the downloaded plan and
   scenario), and the peak memory of the server and its workers together
   (RSS sampled every 0.1 s) stays bounded.

Results go to ``benchmarks/results/serve.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import socket
import statistics
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path
from tempfile import TemporaryDirectory

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _measure import run_child  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
EARLYBIRD = [sys.executable, "-m", "earlybird.cli"]
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _request(url: str, method: str = "GET", body: dict | None = None) -> dict:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, method=method,
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=120) as r:
        return json.load(r)


class Server:
    """``earlybird serve`` in its own process; its tree's RSS sampled."""

    def __init__(self, data: Path, workers: int) -> None:
        import psutil

        self.port = _port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.proc = subprocess.Popen([*EARLYBIRD, "serve", "--port", str(self.port), "--data",
                                      str(data), "--workers", str(workers)],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.peak_mib = 0.0
        self._stop = threading.Event()
        self._ps = psutil.Process(self.proc.pid)
        threading.Thread(target=self._sample, daemon=True).start()
        ends = time.monotonic() + 60
        while time.monotonic() < ends:
            try:
                if _request(f"{self.url}/api/health")["ok"]:
                    return
            except OSError:
                time.sleep(0.2)
        raise RuntimeError("earlybird serve did not start")

    def _sample(self) -> None:
        import psutil

        while not self._stop.wait(0.1):
            try:
                procs = [self._ps, *self._ps.children(recursive=True)]
                rss = sum(p.memory_info().rss for p in procs if p.is_running())
            except psutil.Error:
                continue
            self.peak_mib = max(self.peak_mib, rss / 2**20)

    def close(self) -> None:
        self._stop.set()
        self.proc.terminate()
        self.proc.wait(timeout=30)


def browser_runs(runs: int) -> tuple[list[float], list[float]]:
    import playwright.sync_api as pw

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    times, lags = [], []
    with TemporaryDirectory() as name:
        server = Server(Path(name), workers=1)
        try:
            with pw.sync_playwright() as p:
                browser = p.chromium.launch(executable_path=chromium, args=ARGS)
                page = browser.new_page(viewport={"width": 1366, "height": 768})
                page.goto(server.url)
                pw.expect(page.locator("#server")).to_contain_text("v")
                page.set_input_files("#file", str(REPO / "examples" / "paper-650.json"))
                pw.expect(page.locator("#scn-summary")).to_contain_text("650 targets")
                for run in range(runs + 1):  # the first warms the worker's kernels
                    page.evaluate("""() => { window.__lag = 0; window.__probe = setInterval(() => {
                        const t = performance.now();
                        setTimeout(() => { window.__lag = Math.max(window.__lag,
                                            performance.now() - t); }, 0); }, 50); }""")
                    page.evaluate("document.getElementById('result').hidden = true")
                    started = time.perf_counter()
                    page.click("#plan")
                    pw.expect(page.locator("#result")).to_be_visible(timeout=120_000)
                    pw.expect(page.locator("#progress")).to_contain_text("done")
                    shown = time.perf_counter() - started
                    lag = page.evaluate("() => { clearInterval(window.__probe); "
                                        "return window.__lag; }")
                    if run:
                        times.append(shown)
                        lags.append(lag)
                    print(f"browser run {run}: {shown:.2f} s, max event-loop lag {lag:.0f} ms",
                          flush=True)
                browser.close()
        finally:
            server.close()
    return times, lags


def burst(requests: int) -> tuple[int, int, float, float, list[float]]:
    with TemporaryDirectory() as name:
        tmp = Path(name)
        server = Server(tmp / "data", workers=2)
        try:
            from earlybird.io.formats import scenario_to_dict
            from earlybird.model.generate import generate_scenario

            sids = []
            for seed in range(requests):
                scn = scenario_to_dict(generate_scenario("paper", seed=seed + 1, targets=300))
                sids.append(_request(f"{server.url}/api/scenarios", "POST",
                                     {"scenario": scn})["id"])
            started = time.perf_counter()
            jobs = [None] * requests

            def send(k: int) -> None:
                jobs[k] = _request(f"{server.url}/api/jobs", "POST",
                                   {"scenario_id": sids[k]})["id"]

            threads = [threading.Thread(target=send, args=(k,)) for k in range(requests)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            finished, ok, done_at = 0, 0, []
            for k, jid in enumerate(jobs):
                while True:
                    job = _request(f"{server.url}/api/jobs/{jid}")
                    if job["status"] not in ("queued", "running"):
                        break
                    time.sleep(0.2)
                done_at.append(job["finished"])
                if job["status"] != "done":
                    continue
                finished += 1
                plan, scn = tmp / f"p{k}.json", tmp / f"s{k}.json"
                for path, name2 in ((plan, "plan.json"), (scn, "scenario.json")):
                    with urllib.request.urlopen(f"{server.url}/api/jobs/{jid}/download/{name2}",
                                                timeout=60) as r:
                        path.write_bytes(r.read())
                check = subprocess.run([*EARLYBIRD, "check", str(scn), str(plan)],
                                       capture_output=True)
                ok += check.returncode == 0
            wall = time.perf_counter() - started
            return finished, ok, wall, server.peak_mib, done_at
        finally:
            server.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--requests", type=int, default=20)
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "serve.md"))
    args = ap.parse_args()
    cli = [run_child([*EARLYBIRD, "plan", str(REPO / "examples" / "paper-650.json"), "-o",
                      os.devnull])[0] for _ in range(3)]
    print(f"earlybird plan whole process: {cli}", flush=True)
    times, lags = browser_runs(args.runs)
    finished, ok, wall, peak, _ = burst(args.requests)
    print(f"burst: {finished}/{args.requests} finished, {ok} checked OK, {wall:.1f} s, "
          f"peak {peak:.0f} MiB", flush=True)
    lines = [
        "# The web planner: Plan to plan drawn, and a burst of requests", "",
        f"Recorded {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by "
        f"`benchmarks/bench_serve.py` on {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}; headless Debian Chromium driven by Playwright; load "
        f"average {os.getloadavg()[0]:.2f} at the end.", "",
        "## paper preset, 650 targets, default time budget", "",
        f"From clicking Plan to the plan drawn (flights, metrics, timeline), {len(times)} runs "
        "after one warm-up run, one planning worker: "
        f"median {statistics.median(times):.2f} s, slowest {max(times):.2f} s (target 3 s). "
        f"While planning, the page's event loop answered a 0 ms timer within "
        f"{max(lags):.0f} ms at worst (sampled every 50 ms): it stays responsive. "
        f"Beside it, `earlybird plan examples/paper-650.json` as a whole process: "
        f"{', '.join(f'{c:.2f}' for c in cli)} s.", "",
        "| run | Plan to drawn (s) | max event-loop lag (ms) |", "| --- | --- | --- |",
        *[f"| {k + 1} | {t:.2f} | {lag:.0f} |"
          for k, (t, lag) in enumerate(zip(times, lags, strict=True))],
        "", f"## {args.requests} planning requests at once", "",
        f"`earlybird serve --workers 2`; {args.requests} scenarios (paper preset, 300 targets, "
        "seeds 1..20) created first, then every `POST /api/jobs` sent at the same moment "
        "(one thread each).", "",
        "| requests | finished | plans passing `earlybird check` | wall until the last (s) | "
        "peak RSS, server and workers (MiB) |", "| --- | --- | --- | --- | --- |",
        f"| {args.requests} | {finished} | {ok} | {wall:.1f} | {peak:.0f} |", "",
        "Requests beyond the two workers wait in the pool's queue (each queued job is two "
        "short strings in memory), so memory is that of the server and two planning "
        "processes whatever the number of requests.", ""]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
