"""The web planner's HTTP API (``earlybird serve``), in process: every
endpoint, every bad input, the token, the size limit and restarts."""

from __future__ import annotations

import io
import json
import os
import re
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fastapi", reason="the serve extra (fastapi) is not installed")
from fastapi.testclient import TestClient  # noqa: E402

from earlybird.check import check_plan  # noqa: E402
from earlybird.io.formats import scenario_from_dict, scenario_to_dict  # noqa: E402
from earlybird.serve import create_app, load_or_create_token  # noqa: E402
from earlybird.serve.store import Store  # noqa: E402
from tests.conftest import REPO, random_scenario  # noqa: E402

ORIGIN = [8.54, 47.37]
LOCAL = "http://127.0.0.1:8765"
JSON = {"content-type": "application/json"}


def small(seed: int = 1, **kw) -> dict:
    return scenario_to_dict(random_scenario(seed, targets=kw.pop("targets", 14), **kw))


def wait(client: TestClient, job_id: str, limit_s: float = 120.0) -> dict:
    ends = time.monotonic() + limit_s
    while time.monotonic() < ends:
        job = client.get(f"/api/jobs/{job_id}").json()
        if job["status"] not in ("queued", "running"):
            return job
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} did not finish")


def plan_job(client: TestClient, scenario: dict, origin=ORIGIN, **params) -> tuple[str, dict]:
    r = client.post("/api/scenarios", json={"scenario": scenario, "origin": origin})
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    r = client.post("/api/jobs", json={"scenario_id": sid, **params})
    assert r.status_code == 202, r.text
    return sid, wait(client, r.json()["id"])


def long_job(client: TestClient, seed: int) -> tuple[dict, str]:
    """A 300-target plan given 60 s, once it runs: (its scenario, its job id)."""
    from earlybird.model.generate import generate_scenario

    big = scenario_to_dict(generate_scenario("paper", seed=seed, targets=300))
    sid = client.post("/api/scenarios", json={"scenario": big}).json()["id"]
    jid = client.post("/api/jobs", json={"scenario_id": sid, "time_limit": 60}).json()["id"]
    while client.get(f"/api/jobs/{jid}").json()["status"] != "running":
        time.sleep(0.05)
    return big, jid


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("serve")


@pytest.fixture(scope="module")
def client(folder):
    with TestClient(create_app(folder, workers=1, max_upload_bytes=2_000_000), base_url=LOCAL) as c:
        yield c


def test_page_docs_and_assets_are_served_with_no_network(client):
    page = client.get("/")
    assert page.status_code == 200 and "earlybird" in page.text
    assert "script-src 'self'" in page.headers["content-security-policy"]
    assert page.headers["x-content-type-options"] == "nosniff"
    assert "access-control-allow-origin" not in page.headers  # CORS closed
    for asset in ("/static/app.js", "/static/app.css", "/static/vendor/leaflet/leaflet.js",
                  "/static/vendor/swagger-ui/swagger-ui-bundle.js", "/docs"):
        assert client.get(asset).status_code == 200, asset
    spec = client.get("/openapi.json").json()
    assert {"/api/scenarios", "/api/jobs", "/api/jobs/{job_id}/replan",
            "/api/jobs/{job_id}/download/{name}"} <= set(spec["paths"])
    # nothing the page or the docs load comes from elsewhere
    static = REPO / "src" / "earlybird" / "serve" / "static"
    for name in ("index.html", "docs.html", "app.js", "api.js", "dom.js", "map.js", "state.js",
                 "docs.js", "app.css"):
        assert not re.search(r"(src|href)=\"(https?:)?//", (static / name).read_text()), name
        assert "https://" not in (static / name).read_text() or name == "app.css", name


def test_plan_job_end_to_end_passes_the_checker(client):
    scenario = small(1)
    sid, job = plan_job(client, scenario)
    assert job["status"] == "done" and job["error"] is None
    assert job["summary"]["check"] == "OK"
    stored = scenario_from_dict(client.get(f"/api/scenarios/{sid}").json())
    report = check_plan(stored, job["plan"])  # the independent checker, from the tours alone
    assert report.ok, report.violations
    assert job["progress"]["w"] == pytest.approx(job["plan"]["metrics"]["weighted_coverage"])
    listed = client.get("/api/jobs").json()
    assert job["id"] in [j["id"] for j in listed] and "plan" not in listed[0]
    flights = client.get(f"/api/jobs/{job['id']}/flights").json()["flights"]
    flown = sorted(t for f in flights for t in f["targets"])
    planned = sorted(t for d in job["plan"]["tours"] for r in d["rounds"] for t in r)
    assert flown == planned
    for f in flights:  # each polyline leaves from and returns to the drone's depot
        depot = next(d["depot"] for d in scenario["drones"] if d["id"] == f["drone"])
        assert f["polyline"][0] == pytest.approx(depot)
        assert f["polyline"][-1] == pytest.approx(depot)
        assert f["landing_s"] > f["takeoff_s"]


def test_events_stream_reports_progress_until_the_end(client):
    sid = client.post("/api/scenarios", json={"scenario": small(2)}).json()["id"]
    jid = client.post("/api/jobs", json={"scenario_id": sid}).json()["id"]
    with client.stream("GET", f"/api/jobs/{jid}/events") as stream:
        assert stream.headers["content-type"].startswith("text/event-stream")
        events = [json.loads(line[6:]) for line in stream.iter_lines() if line.startswith("data: ")]
    assert events[-1]["status"] == "done" and events[-1]["progress"]["w"] > 0
    assert [e["status"] for e in events][0] in ("queued", "running", "done")


def test_cancel_keeps_the_best_plan_so_far(client):
    big, jid = long_job(client, seed=3)
    time.sleep(1.0)
    assert client.post(f"/api/jobs/{jid}/cancel").status_code == 202
    job = wait(client, jid)
    assert job["status"] == "cancelled"
    assert job["plan"]["status"] == "interrupted"  # stopped by the cancel, not its limit
    assert check_plan(scenario_from_dict(big), job["plan"]).ok
    assert client.post(f"/api/jobs/{jid}/cancel").status_code == 409  # over already


def test_bad_inputs_get_the_cli_one_line_message(client, tmp_path, capsys):
    from earlybird.cli import main

    bad = small(1)
    bad["drones"][0]["battery"] = -5
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    assert main(["plan", str(path), "-o", str(tmp_path / "p.json")]) == 2
    cli = capsys.readouterr().err.strip().removeprefix("earlybird: error: ")
    r = client.post("/api/scenarios", json={"scenario": bad})
    assert r.status_code == 400
    assert r.json()["error"] == cli.replace(str(path), "scenario")
    cases = [
        ({"scenario": small(1), "settings": {"rounds": 3}}, 400, "settings: apply to GeoJSON"),
        ({"scenario": small(1), "origin": [500, 1]}, 400, "origin: expected (lon, lat)"),
        ({"scenario": {"type": "FeatureCollection", "features": 3}}, 400, "features: expected"),
        ({"scenario": {"type": "FeatureCollection", "features": []}, "settings_toml": "a = ["},
         400, "settings_toml: not valid TOML"),
        ({"scenario": small(1), "settings_toml": "rounds = 3"}, 400, "settings: apply to GeoJSON"),
        ({"scenario": "x"}, 422, "scenario: "),
        ({}, 422, "scenario: Field required"),
    ]
    for body, code, text in cases:
        r = client.post("/api/scenarios", json=body)
        assert r.status_code == code and text in r.json()["error"], (body, r.text)
    r = client.post("/api/scenarios", content=b"{not json", headers=JSON)
    assert r.status_code == 422 and r.json()["error"].startswith("body: not valid JSON")
    sid = client.post("/api/scenarios", json={"scenario": small(1)}).json()["id"]
    for params, code, text in [({"method": "nope"}, 400, "method: unknown solver 'nope'"),
                               ({"time_limit": -1}, 400,
                                "time_limit: must be a number of seconds in (0, 604800]"),
                               ({"reserve": 1.5}, 400, "reserve: must be in [0, 1), got 1.5"),
                               ({"seed": "x"}, 422, "seed: ")]:
        r = client.post("/api/jobs", json={"scenario_id": sid, **params})
        assert r.status_code == code and text in r.json()["error"], (params, r.text)
    r = client.post("/api/jobs", json={"scenario_id": "0123456789abcdef"})
    assert r.status_code == 404 and r.json()["error"] == "no scenario '0123456789abcdef'"


def test_ids_from_requests_never_become_paths(client, folder):
    before = sorted(p.name for p in folder.iterdir())
    for hostile in ("..%2F..%2Fetc%2Fpasswd", "%2e%2e", "x' OR '1'='1", "a" * 300):
        for path in (f"/api/jobs/{hostile}", f"/api/scenarios/{hostile}",
                     f"/api/jobs/{hostile}/download/plan.json"):
            r = client.get(path)
            assert r.status_code == 404 and "error" in r.json(), (path, r.text)
    r = client.get("/api/jobs/0123456789abcdef/download/..%2F..%2Fetc%2Fpasswd")
    assert r.status_code in (404, 422)
    assert sorted(p.name for p in folder.iterdir()) == before


def test_downloads_missions_zip_with_hostile_ids_stays_in_its_folders(client):
    scenario = small(3)
    scenario["drones"][0]["id"] = "../../evil<b>"
    scenario["targets"][0]["id"] = "<img src=x onerror=alert(1)>"
    _, job = plan_job(client, scenario)
    jid = job["id"]
    z = client.get(f"/api/jobs/{jid}/download/missions.zip")
    assert z.status_code == 200 and z.headers["content-type"] == "application/zip"
    assert f'filename="earlybird-{jid}-missions.zip"' in z.headers["content-disposition"]
    names = zipfile.ZipFile(io.BytesIO(z.content)).namelist()
    assert all(".." not in n and not n.startswith("/") and "<" not in n for n in names), names
    plans = [n for n in names if n.startswith("qgc/") and n.endswith(".plan")]
    flights = sum(1 for d in job["plan"]["tours"] for r in d["rounds"] if r)
    assert len(plans) == flights and any(n.startswith("wpl/") for n in names)
    assert {"plan.json", "scenario.json", "plan.geojson", "plan.kml"} <= set(names)
    for name in plans:  # what QGroundControl reads
        data = json.loads(zipfile.ZipFile(io.BytesIO(z.content)).read(name))
        assert data["fileType"] == "Plan" and data["mission"]["items"]
    for name, kind in [("plan.json", "application/json"), ("report.html", "text/html"),
                       ("plan.geojson", "application/geo+json"),
                       ("scenario.json", "application/json"),
                       ("plan.kml", "application/vnd.google-earth.kml+xml")]:
        r = client.get(f"/api/jobs/{jid}/download/{name}")
        assert r.status_code == 200 and r.headers["content-type"].startswith(kind), name
        assert r.headers["content-disposition"].startswith("attachment")
    report = client.get(f"/api/jobs/{jid}/download/report.html").text
    assert "<img src=x" not in report  # the report escapes ids
    assert client.get(f"/api/jobs/{jid}/download/other.txt").status_code == 422


def test_missions_need_a_map_origin(client):
    _, job = plan_job(client, small(4), origin=None)
    r = client.get(f"/api/jobs/{job['id']}/download/missions.zip")
    assert r.status_code == 400 and "no geographic reference" in r.json()["error"]
    assert client.get(f"/api/jobs/{job['id']}/download/plan.json").status_code == 200


def test_replan_with_events_and_a_drawn_zone(client):
    from earlybird.check import check_plan as check

    scenario = small(5, rounds=4, targets=20)
    sid, job = plan_job(client, scenario)
    first = job["plan"]["tours"][0]["rounds"][0]
    events = {"format": "earlybird.events/1", "after_round": 1, "events": [
        {"type": "flown", "drone": "u1", "round": 1, "inspected": first[:1]},
        {"type": "drone_lost", "drone": "u2"},
        {"type": "targets_added", "targets": [{"id": "n1", "xy": [50.0, 50.0], "hover_s": 0.0}]}]}
    zone = {"id": "z1", "polygon": [[60, 60], [80, 60], [80, 80], [60, 80]]}
    edited = dict(scenario, no_fly=[zone])
    r = client.post(f"/api/jobs/{job['id']}/replan", json={"events": events, "scenario": edited})
    assert r.status_code == 202, r.text
    new = wait(client, r.json()["id"])
    assert new["status"] == "done" and new["kind"] == "replan" and new["parent"] == job["id"]
    assert new["plan"]["fixed_rounds"] == 1
    assert new["summary"]["weighted_coverage"] >= new["summary"]["repaired_w"] - 1e-9
    result = client.get(f"/api/scenarios/{new['result_scenario_id']}").json()
    assert "n1" in [t["id"] for t in result["targets"]] and result["no_fly"][0]["id"] == "z1"
    assert check(scenario_from_dict(result), new["plan"]).ok  # airspace checked too
    lost = next(d for d in new["plan"]["tours"] if d["drone"] == "u2")
    assert not any(lost["rounds"][1:])
    # bad events: one line naming the event, 400; a plan-less job: 409
    bad = dict(events, events=[{"type": "drone_lost", "drone": "u9"}])
    r = client.post(f"/api/jobs/{job['id']}/replan", json={"events": bad})
    assert r.status_code == 400 and "u9" in r.json()["error"] and "events[0]" in r.json()["error"]
    r = client.post(f"/api/jobs/{job['id']}/replan", json={"events": dict(events, after_round=9)})
    assert r.status_code == 400 and "after_round" in r.json()["error"]
    other = dict(scenario, targets=scenario["targets"][1:])
    r = client.post(f"/api/jobs/{job['id']}/replan", json={"events": events, "scenario": other})
    assert r.status_code == 400 and "keep the plan's targets" in r.json()["error"]
    jid = client.post("/api/jobs", json={"scenario_id": sid, "time_limit": 30}).json()["id"]
    r = client.post(f"/api/jobs/{jid}/replan", json={"events": events})
    assert r.status_code == 409
    client.post(f"/api/jobs/{jid}/cancel")
    wait(client, jid)


def test_many_requests_queue_and_all_finish(client):
    sid = client.post("/api/scenarios", json={"scenario": small(6)}).json()["id"]
    ids = [client.post("/api/jobs", json={"scenario_id": sid, "method": m}).json()["id"]
           for m in ("gap", "ils", "tctpa", "gap", "opt")]
    jobs = [wait(client, j) for j in ids]
    assert all(j["status"] == "done" and j["summary"]["check"] == "OK" for j in jobs)


def test_size_limit_gives_413(client):
    r = client.post("/api/scenarios", content=b"[" + b"1," * 1_100_000 + b"1]",
                    headers={"content-type": "application/json"})
    assert r.status_code == 413 and "MiB" in r.json()["error"]

    def chunks(n):  # no Content-Length: sent in chunks
        yield b"["
        for _ in range(n):
            yield b"1," * 20_000
        yield b"1]"

    r = client.post("/api/scenarios", content=chunks(200), headers=JSON)
    assert r.status_code == 413 and "over 1.91 MiB" in r.json()["error"]
    r = client.post("/api/scenarios", content=chunks(2), headers=JSON)
    assert r.status_code == 422  # under the limit: read whole, then refused as not a scenario


def test_the_store_is_for_its_user_only(tmp_path):
    store = Store(tmp_path / "data")
    assert (tmp_path / "data").stat().st_mode & 0o777 == 0o700
    assert store.path.stat().st_mode & 0o777 == 0o600


def test_token_is_required_when_set(tmp_path):
    token, created = load_or_create_token(tmp_path)
    assert created and (tmp_path / "token").stat().st_mode & 0o777 == 0o600
    assert load_or_create_token(tmp_path) == (token, False)
    with TestClient(create_app(tmp_path / "d", token=token), base_url=LOCAL) as c:
        r = c.get("/api/health")
        assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
        assert c.get("/").status_code == 401 and c.get("/static/app.js").status_code == 401
        assert c.get("/api/health", headers={"Authorization": "Bearer nope"}).status_code == 401
        assert c.get("/api/health", headers={"Authorization": f"Bearer {token}"}).json()["ok"]
        assert c.get("/?token=nope", follow_redirects=False).status_code == 401
        r = c.get(f"/?token={token}", follow_redirects=False)  # a browser: sets the cookie
        assert r.status_code == 303 and "httponly" in r.headers["set-cookie"].lower()
        assert c.get("/api/health").status_code == 200  # the cookie now
    os.chmod(tmp_path / "token", 0o644)
    with pytest.raises(ValueError, match="readable by others"):
        load_or_create_token(tmp_path)


def test_a_restart_loses_nothing(tmp_path):
    scenario = small(7)
    with TestClient(create_app(tmp_path, workers=1), base_url=LOCAL) as c:
        sid, job = plan_job(c, scenario)
    # a job left running by a server that died, and one still queued
    store = Store(tmp_path)
    running = store.add_job(sid, "plan", {"method": "gap", "time_limit": None, "seed": 0,
                                          "reserve": 0.0})
    store.update(running, status="running")
    with TestClient(create_app(tmp_path, workers=1), base_url=LOCAL) as c:
        again = c.get(f"/api/jobs/{job['id']}").json()
        assert again["status"] == "done" and again["plan"] == job["plan"]
        assert c.get(f"/api/jobs/{running}").json()["status"] == "interrupted"
        assert c.post(f"/api/jobs/{job['id']}/restart").status_code == 409
        assert c.post(f"/api/jobs/{running}/restart").status_code == 202
        restarted = wait(c, running)
        assert restarted["status"] == "done" and restarted["summary"]["check"] == "OK"


def test_serve_command_errors_are_one_line(capsys, tmp_path):
    from earlybird.cli import main

    afile = tmp_path / "afile"
    afile.write_text("")

    for argv, text in [(["--port", "0"], "--port: must be in 1..65535, got 0"),
                       (["--workers", "0"], "--workers: must be >= 1, got 0"),
                       (["--max-upload-mb", "-1"], "--max-upload-mb: must be > 0"),
                       (["--data", str(afile)], "is a file, not a folder"),
                       (["--data", str(afile / "sub")], "--data: cannot keep data in")]:
        assert main(["serve", "--data", str(tmp_path), *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert text in err and "\n" not in err


def test_a_dead_worker_fails_its_job_and_the_next_job_runs(tmp_path):
    """A planning process killed mid-job (as by the out-of-memory killer): its
    job fails with a one-line reason; the job queued behind it, which never
    started, runs on the fresh pool, and so does the next one."""
    import signal

    with TestClient(create_app(tmp_path, workers=1), base_url=LOCAL) as c:
        _, jid = long_job(c, seed=5)
        sid = c.post("/api/scenarios", json={"scenario": small(9)}).json()["id"]
        queued = c.post("/api/jobs", json={"scenario_id": sid}).json()["id"]
        import psutil

        workers = [p for p in psutil.Process().children(recursive=True)
                   if "spawn" in " ".join(p.cmdline())]
        assert workers
        for p in workers:
            os.kill(p.pid, signal.SIGKILL)
        job = wait(c, jid)
        assert job["status"] == "failed" and "worker stopped" in job["error"]
        behind = wait(c, queued)
        assert behind["status"] == "done" and behind["summary"]["check"] == "OK"
        sid2 = c.post("/api/scenarios", json={"scenario": small(8)}).json()["id"]
        again = wait(c, c.post("/api/jobs", json={"scenario_id": sid2}).json()["id"])
        assert again["status"] == "done"


def test_stopping_the_server_ends_its_workers(tmp_path):
    """Stopped while a plan runs (Ctrl-C, SIGTERM): no planning process is
    left behind, busy or idle."""
    import psutil

    with TestClient(create_app(tmp_path, workers=2), base_url=LOCAL) as c:
        long_job(c, seed=9)
        workers = [p for p in psutil.Process().children(recursive=True)
                   if "spawn_main" in " ".join(p.cmdline())]
        assert len(workers) >= 2
    gone, alive = psutil.wait_procs(workers, timeout=10)
    assert alive == []


def test_other_hosts_and_cross_site_posts_are_refused(client):
    """DNS rebinding: a page on evil.example resolving to 127.0.0.1 sends its
    own Host; a cross-site form or fetch sends its Origin."""
    for host in ("evil.example:8765", "evil.example", "127.0.0.1.evil.example:8765", "",
                 "[::1"):
        r = client.get("/api/jobs", headers={"Host": host})
        assert r.status_code == 421 and "is not served here" in r.json()["error"], host
    for host in ("127.0.0.1:8765", "localhost:8765", "[::1]:8765", "LOCALHOST"):
        assert client.get("/api/health", headers={"Host": host}).status_code == 200, host
    body = {"scenario": small(1)}
    r = client.post("/api/scenarios", json=body, headers={"Origin": "http://evil.example"})
    assert r.status_code == 403 and "cross-site" in r.json()["error"]
    r = client.post("/api/scenarios", json=body, headers={"Origin": "null"})
    assert r.status_code == 403
    r = client.post("/api/scenarios", json=body, headers={"Origin": LOCAL})  # the page's own
    assert r.status_code == 201


def test_allowed_hosts_follow_the_address_and_the_options():
    from earlybird.serve import allowed_hosts
    from earlybird.serve.security import HostCheck as _HostCheck

    local = _HostCheck(allowed_hosts("127.0.0.1", 8765))
    assert local.allows("127.0.0.1:8765") and local.allows("localhost:8765")
    assert local.allows("[::1]:8765") and not local.allows("127.0.0.1:9999")
    assert not local.allows("evil.example:8765")
    named = _HostCheck(allowed_hosts("10.1.2.3", 80, ["planner.lan"]))
    assert named.allows("10.1.2.3") and named.allows("planner.lan:1234")
    assert not named.allows("evil.example")
    assert allowed_hosts("0.0.0.0", 8765) == ["*"]  # the token is required there
    with pytest.raises(ValueError, match="--allowed-host: not a host name"):
        _HostCheck(["bad:port"])


def test_a_non_ascii_token_is_401_not_500(tmp_path):
    token, _ = load_or_create_token(tmp_path)
    with TestClient(create_app(tmp_path / "d", token=token), base_url=LOCAL) as c:
        assert c.get("/?token=éééé", follow_redirects=False).status_code == 401
        r = c.get("/api/health", headers={"Authorization": "Bearer ééé".encode()})
        assert r.status_code == 401
        r = c.get("/api/health", headers={"Cookie": "earlybird_token=ñ".encode()})
        assert r.status_code == 401


def test_a_data_folder_open_to_others_is_tightened_or_named(tmp_path, capsys):
    from earlybird.serve import tighten_folder

    mine = tmp_path / "mine"
    Store(mine)
    mine.chmod(0o755)
    assert "now 700" in tighten_folder(mine)
    assert mine.stat().st_mode & 0o777 == 0o700
    assert tighten_folder(mine) is None
    shared = tmp_path / "shared"
    shared.mkdir(mode=0o755)
    (shared / "notes.txt").write_text("")
    Store(shared)
    shared.chmod(0o755)
    assert "holds other files" in tighten_folder(shared)
    assert shared.stat().st_mode & 0o777 == 0o755  # not ours to change


def test_seeds_and_time_limits_have_limits(client):
    sid = client.post("/api/scenarios", json={"scenario": small(1)}).json()["id"]
    for params, code, text in [({"seed": 1e30}, 422, "seed: "), ({"seed": -1}, 422, "seed: "),
                               ({"time_limit": 1e308}, 400,
                                "time_limit: at most 3600 s on this server"),
                               ({"time_limit": 3601}, 400, "--max-time-limit")]:
        r = client.post("/api/jobs", json={"scenario_id": sid, **params})
        assert r.status_code == code and text in r.json()["error"], (params, r.text)
    big = 2**63 - 1  # the largest seed: the kernels take it mod 2**32
    r = client.post("/api/jobs", json={"scenario_id": sid, "seed": big})
    job = wait(client, r.json()["id"])
    assert job["status"] == "done" and job["params"]["seed"] == big, job["error"]


def test_the_server_time_limit_stops_a_job_that_set_none(tmp_path):
    with TestClient(create_app(tmp_path, workers=1, max_time_limit=1.0), base_url=LOCAL) as c:
        from earlybird.model.generate import generate_scenario

        big = scenario_to_dict(generate_scenario("paper", seed=2, targets=1000, side_m=3000,
                                                 battery=3600))  # ils: about 20 s unlimited
        sid = c.post("/api/scenarios", json={"scenario": big}).json()["id"]
        jid = c.post("/api/jobs", json={"scenario_id": sid}).json()["id"]
        job = wait(c, jid)
    assert job["status"] == "done", job["error"]
    assert job["summary"]["stopped"] == "at the server's time limit (1 s)"
    # the server's limit (through the Ctrl-C flag), not the search's end, nor a user's stop
    assert job["plan"]["status"] == job["summary"]["status"] == "time_limit"
    assert check_plan(scenario_from_dict(big), job["plan"]).ok


def test_stopping_the_server_keeps_the_running_jobs_best_plan(tmp_path):
    """Shut down mid-plan (Ctrl-C or SIGTERM: the same path): the running job
    stores its best plan so far as interrupted; a queued one is interrupted."""
    with TestClient(create_app(tmp_path, workers=1), base_url=LOCAL) as c:
        big, jid = long_job(c, seed=4)
        sid = c.post("/api/scenarios", json={"scenario": small(2)}).json()["id"]
        queued = c.post("/api/jobs", json={"scenario_id": sid}).json()["id"]
        time.sleep(1.0)
    store = Store(tmp_path)
    job = store.job(jid)
    assert job["status"] == "interrupted" and "best plan so far is kept" in job["error"]
    assert check_plan(scenario_from_dict(big), job["plan"]).ok
    assert store.job(queued)["status"] == "interrupted"


def test_one_server_per_data_folder(tmp_path):
    from earlybird.serve.app import data_in_use

    assert not data_in_use(tmp_path)
    with TestClient(create_app(tmp_path, workers=1), base_url=LOCAL):
        assert data_in_use(tmp_path)
        with pytest.raises(ValueError, match="in use by another earlybird serve"), \
                TestClient(create_app(tmp_path, workers=1), base_url=LOCAL):
            pass
    assert not data_in_use(tmp_path)


def test_the_openapi_document_says_what_errors_really_look_like(client):
    spec = client.get("/openapi.json").json()
    assert "HTTPValidationError" not in spec["components"]["schemas"]
    error_schema = spec["components"]["schemas"]["ErrorOut"]
    assert error_schema["required"] == ["error"]
    sid = client.post("/api/scenarios", json={"scenario": small(1)}).json()["id"]
    cases = [  # (method, path template, the concrete request, the code it gets)
        ("post", "/api/scenarios", dict(json={"scenario": {"format": "x"}}), 400),
        ("post", "/api/scenarios", dict(json={}), 422),
        ("post", "/api/scenarios", dict(content=b"[" + b"1," * 1_100_000 + b"1]",
                                        headers=JSON), 413),
        ("post", "/api/scenarios", dict(json={"scenario": small(1)},
                                        headers={"Origin": "http://evil.example"}), 403),
        ("get", "/api/jobs", dict(headers={"Host": "evil.example"}), 421),
        ("get", "/api/jobs/{job_id}", dict(), 404),
        ("post", "/api/jobs", dict(json={"scenario_id": sid, "method": "x"}), 400),
    ]
    for method, template, kwargs, code in cases:
        path = template.replace("{job_id}", "0123456789abcdef")
        r = getattr(client, method)(path, **kwargs)
        assert r.status_code == code, (template, r.text)
        documented = spec["paths"][template][method]["responses"]
        assert str(code) in documented, (template, code)
        assert documented[str(code)]["content"]["application/json"]["schema"] == {
            "$ref": "#/components/schemas/ErrorOut"}
        body = r.json()
        assert set(body) == {"error"} and isinstance(body["error"], str), body


def test_calibrate_from_uploaded_logs(client, tmp_path):
    """Logs uploaded (base64) give the energy profile of ``calibrate --json`` in
    the units asked, its linear object a scenario energy model; a log with no
    flight is a one-line 400 naming the upload, not a server path."""
    import base64

    pytest.importorskip("pymavlink")
    from earlybird.io.flightlogs import write_tlog
    from earlybird.model.energy import energy_model_from_dict
    from tests.operations.test_logs import _linear_power, _survey

    logs = []
    for k, minutes in enumerate((12, 6)):
        t, xy, v, p, air = _survey(k, minutes, _linear_power(180.0, 25.0))
        write_tlog(tmp_path / f"f{k}.tlog", t, xy, v, power_w=p, armed=air)
        logs.append({"name": f"../flight {k}.tlog", "data": base64.b64encode(
            (tmp_path / f"f{k}.tlog").read_bytes()).decode()})
    r = client.post("/api/calibrate", json={"logs": logs, "units": "J"})
    assert r.status_code == 200, r.text
    profile = r.json()
    model = energy_model_from_dict(profile["linear"])
    assert model.hover_cost == pytest.approx(180.0, rel=0.05)
    assert model.distance_cost == pytest.approx(25.0, rel=0.05)
    assert profile["units"] == "J" and profile["fit"]["linear"]["r2"] > 0.95
    assert [f["log"] for f in profile["flights"]] == ["logs[0] (../flight 0.tlog)",
                                                      "logs[1] (../flight 1.tlog)"]
    assert profile["battery"] is None  # no capacity in these logs
    still = np.zeros((50, 2))
    write_tlog(tmp_path / "ground.tlog", np.arange(50.0), still, still,
               armed=np.zeros(50, dtype=bool))
    ground = [{"name": "ground.tlog", "data": base64.b64encode(
        (tmp_path / "ground.tlog").read_bytes()).decode()}]
    r = client.post("/api/calibrate", json={"logs": ground})
    assert r.status_code == 400
    assert r.json()["error"].startswith("logs[0] (ground.tlog): no flight in this log")
    r = client.post("/api/calibrate", json={"logs": logs, "units": "mAh"})
    assert r.status_code == 422 and "units" in r.json()["error"]


def test_events_from_flight_logs_then_replan(client, tmp_path):
    """A round's logs uploaded (base64): the events of what was really flown,
    which /replan takes; bad logs and names are one-line 400s."""
    import base64

    pytest.importorskip("pymavlink")
    from earlybird.io.flightlogs import write_tlog
    from earlybird.model.generate import generate_scenario
    from tests.operations.test_logs import _fly

    s = generate_scenario("fig1", seed=3, targets=80, drones=3, rounds=3)
    sid, job = plan_job(client, scenario_to_dict(s), origin=None)
    assert job["status"] == "done"
    ids = {t.id: i for i, t in enumerate(s.targets)}
    flights = [[ids[t] for t in d["rounds"][0]] for d in job["plan"]["tours"]]
    logs = []
    for u in range(3):
        t, xy, v, p, air = _fly(s, u, flights[u], stop_after=2 if u == 1 else None)
        path = tmp_path / f"../u{u}.tlog"  # a name with a path: it never becomes one
        write_tlog(tmp_path / f"u{u}.tlog", t, xy, v, power_w=p, armed=air, system_id=u + 1)
        logs.append({"name": str(path), "data": base64.b64encode(
            (tmp_path / f"u{u}.tlog").read_bytes()).decode()})
    r = client.post(f"/api/jobs/{job['id']}/events-from-logs", json={"round": 1, "logs": logs})
    assert r.status_code == 200, r.text
    doc = r.json()
    flown = {e["drone"]: e["inspected"] for e in doc["events"] if e["type"] == "flown"}
    assert flown["u2"] == job["plan"]["tours"][1]["rounds"][0][:2]
    assert flown["u1"] == job["plan"]["tours"][0]["rounds"][0]
    r = client.post(f"/api/jobs/{job['id']}/replan", json={"events": doc})
    assert r.status_code == 202, r.text
    assert wait(client, r.json()["id"])["status"] == "done"
    bad = [{"name": "x.exe", "data": "AAAA"}]
    r = client.post(f"/api/jobs/{job['id']}/events-from-logs", json={"round": 1, "logs": bad})
    assert r.status_code == 400 and "logs[0].name" in r.json()["error"]
    bad = [{"name": "x.tlog", "data": "not base64!"}]
    r = client.post(f"/api/jobs/{job['id']}/events-from-logs", json={"round": 1, "logs": bad})
    assert r.status_code == 400 and "not base64" in r.json()["error"]
    bad = [{"name": "x.ulg", "data": base64.b64encode(b"junk" * 10).decode()}]
    r = client.post(f"/api/jobs/{job['id']}/events-from-logs", json={"round": 1, "logs": bad})
    assert r.status_code == 400 and "logs[0] (x.ulg)" in r.json()["error"]
    assert "/tmp" not in r.json()["error"]  # no server path in the message


def test_killing_one_worker_fails_its_job_only(tmp_path):
    """Two workers, two jobs running: kill -9 of one worker fails its job; the
    other worker's job runs to its end with its plan (each job has a process
    of its own, not one pool that breaks as a whole)."""
    import signal

    import psutil

    from earlybird.model.generate import generate_scenario

    def spawned() -> set:
        return {p for p in psutil.Process().children(recursive=True)
                if "spawn_main" in " ".join(p.cmdline())}

    others = spawned()  # (other tests' servers)
    with TestClient(create_app(tmp_path, workers=2), base_url=LOCAL) as c:
        jobs = []
        for seed in (3, 4):
            big = scenario_to_dict(generate_scenario("paper", seed=seed, targets=300))
            sid = c.post("/api/scenarios", json={"scenario": big}).json()["id"]
            jobs.append(c.post("/api/jobs", json={"scenario_id": sid,
                                                  "time_limit": 4}).json()["id"])
        while not all(c.get(f"/api/jobs/{j}").json()["status"] == "running" for j in jobs):
            time.sleep(0.05)
        workers = sorted(spawned() - others, key=lambda p: p.pid)
        assert len(workers) == 2
        os.kill(workers[0].pid, signal.SIGKILL)
        ends = [wait(c, j) for j in jobs]
        assert sorted(j["status"] for j in ends) == ["done", "failed"]
        survivor = next(j for j in ends if j["status"] == "done")
        assert survivor["summary"]["check"] == "OK" and survivor["plan"] is not None
        # the final progress is the result's, never a stale one written after it
        assert survivor["progress"]["w"] == survivor["summary"]["weighted_coverage"]


def test_a_scenario_is_refused_from_what_its_areas_would_make(tmp_path):
    """A 300-byte area at a 1 m footprint is 690,000 points: refused from the
    count before any point is made; a scenario over the server's --max-targets
    too; an area within it is parsed in a process of its own."""
    area = {"id": "a", "polygon": [[0, 0], [600, 0], [600, 600], [0, 600]], "value": 1.0,
            "footprint_m": 1.0}
    with TestClient(create_app(tmp_path, workers=1, max_targets=2000), base_url=LOCAL) as c:
        r = c.post("/api/scenarios", json={"scenario": {**small(1), "areas": [area]}})
        assert r.status_code == 400 and "inspection points" in r.json()["error"]
        assert "--max-targets" in r.json()["error"]
        r = c.post("/api/scenarios", json={"scenario": small(1, targets=2001)})
        assert r.status_code == 400 and "more than the 2,000" in r.json()["error"]
        r = c.post("/api/scenarios", json={"scenario": {**small(1), "areas": [
            {**area, "footprint_m": 60.0}]}})
        assert r.status_code == 201 and r.json()["summary"]["targets"] > 14


def test_api_fields_are_typed_strictly_and_bounded(client):
    sid = client.post("/api/scenarios", json={"scenario": small(2)}).json()["id"]
    for body in ({"time_limit": True}, {"seed": "5"}, {"reserve": "0.1"}):
        r = client.post("/api/jobs", json={"scenario_id": sid, **body})
        assert r.status_code == 422, (body, r.text)
    r = client.post("/api/jobs", headers=JSON,
                    content=f'{{"scenario_id": "{sid}", "time_limit": Infinity}}'.encode())
    assert r.status_code == 422 and "time_limit" in r.json()["error"]
    stormy = small(2)
    stormy["wind"] = {"speed_mps": 1e308, "from_deg": 0.0}
    r = client.post("/api/scenarios", json={"scenario": stormy})
    assert r.status_code == 400 and "wind.speed_mps: must be a number in [0, 100]" in r.text
    for field in ("inspect_radius", "home_radius"):
        for value in ("1e308", "Infinity"):
            r = client.post("/api/jobs/x/events-from-logs", headers=JSON, content=(
                '{"round": 1, "logs": [{"name": "a.tlog", "data": ""}], '
                f'"{field}": {value}}}').encode())
            assert r.status_code == 422 and field in r.json()["error"], (field, value)
    # refusals by the guards carry the headers every answer does
    r = client.get("/api/jobs", headers={"Host": "evil.example"})
    assert r.status_code == 421 and r.headers["X-Content-Type-Options"] == "nosniff"
    assert "Content-Security-Policy" in r.headers


def test_the_forecast_error_members_are_the_library_s(client):
    """The page asks for a forecast error's members (one definition: the
    library's RoundWind.spread), and a bad value is refused naming it."""
    from earlybird.model.wind import RoundWind, WindVector

    r = client.post("/api/wind/spread", json={"speed_mps": 5, "from_deg": 250, "error_mps": 2})
    assert r.status_code == 200
    expected = RoundWind(WindVector(5.0, 250.0)).spread(2.0).ensemble
    assert r.json()["members"] == [m.to_dict() for m in expected] and len(expected) == 8
    for body, field in [({"speed_mps": 5, "from_deg": 360, "error_mps": 2}, "from_deg"),
                        ({"speed_mps": 5, "from_deg": 0, "error_mps": 51}, "error_mps")]:
        r = client.post("/api/wind/spread", json=body)
        assert r.status_code == 422 and field in r.json()["error"], r.text


def test_the_token_is_documented_in_openapi(tmp_path):
    """With a token the schema names the bearer scheme (the guard enforces it)."""
    with TestClient(create_app(tmp_path / "t", workers=1, token="s3cret"), base_url=LOCAL) as c:
        schema = c.get("/openapi.json", headers={"Authorization": "Bearer s3cret"}).json()
        assert "HTTPBearer" in schema["components"]["securitySchemes"]
        assert c.get("/api/jobs").status_code == 401
    with TestClient(create_app(tmp_path / "o", workers=1), base_url=LOCAL) as c:
        assert "securitySchemes" not in c.get("/openapi.json").json().get("components", {})
