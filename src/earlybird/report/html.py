"""One self-contained HTML file that shows a plan on a map, round by round.

No network, no CDN: the data is embedded as JSON and drawn as SVG by a few
lines of inline JavaScript. A round selector shows one round or all;
targets have tooltips with their round, drone and inspection time.
``#round=K`` in the address selects round K on load. Over terrain the map
shows the relief shaded and the side a profile of the flight picked (the
drone's height and the ground's along its path); with ``basemap`` (an
MBTiles archive the user gives) its tiles are drawn under everything,
warped onto the plan's planar frame (:mod:`earlybird.report.relief`).
"""

from __future__ import annotations

import html
import json
import os
import re
from collections.abc import Sequence
from typing import Any

from earlybird.colours import DRONE_COLOURS
from earlybird.io.files import atomic_write
from earlybird.model.areas import shading
from earlybird.model.plan import Plan
from earlybird.model.scenario import Scenario
from earlybird.model.timeline import clock_text, flight_times
from earlybird.report.sentences import terrain_summary, tightest_flight_line, wind_summary

_TEMPLATE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>__TITLE__</title>
<style>
body{font:14px system-ui,sans-serif;margin:0;display:flex;height:100vh}
#side{width:300px;padding:12px;overflow:auto;border-right:1px solid #ddd}
#map{flex:1}svg{width:100%;height:100%;background:#fafafa}
table{border-collapse:collapse;width:100%}td{padding:2px 4px;border-bottom:1px solid #eee}
.legend span{display:inline-block;width:12px;height:12px;margin-right:4px}
</style></head><body>
<div id="side"><h3>__TITLE__</h3>__WARNING__
<label>Round <select id="round"></select></label>
<p id="status"></p><table id="metrics"></table><h4>Drones</h4><div class="legend" id="legend"></div>
<div id="terrain" hidden><h4>Terrain profile</h4><select id="profile"></select>
<svg id="profile-chart" viewBox="0 0 300 160" style="width:100%;height:160px;background:#fff"></svg>
<p id="profile-text"></p></div>
</div><div id="map"><svg id="svg" xmlns="http://www.w3.org/2000/svg"></svg></div>
<script id="data" type="application/json">__DATA__</script>
<script>
const D = JSON.parse(document.getElementById('data').textContent);
const svg = document.getElementById('svg'), sel = document.getElementById('round');
const NS = 'http://www.w3.org/2000/svg';
const pts = D.targets.map(t => t.xy).concat(D.depots.map(d => d.xy),
  D.depots.filter(d => d.landing).map(d => d.landing));
const xs = pts.map(p => p[0]), ys = pts.map(p => p[1]);
const minX = Math.min(...xs), maxX = Math.max(...xs), minY = Math.min(...ys), maxY = Math.max(...ys);
const pad = 0.05 * Math.max(maxX - minX, maxY - minY, 1);
svg.setAttribute('viewBox', `${minX - pad} ${-(maxY + pad)} ${maxX - minX + 2 * pad} ${maxY - minY + 2 * pad}`);
const unit = (maxX - minX + 2 * pad) / 800;
function el(tag, attrs, parent, title) {
  const e = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (title) { const t = document.createElementNS(NS, 'title'); t.textContent = title; e.appendChild(t); }
  (parent || svg).appendChild(e); return e;
}
const ringPath = rings => rings.map(r => 'M' + r.map(p => `${p[0]},${-p[1]}`).join('L') + 'Z').join('');
function picture(p, cls) {
  const [x0, y0, x1, y1] = p.extent;
  el('image', {href: p.png, x: x0, y: -y1, width: x1 - x0, height: y1 - y0,
    preserveAspectRatio: 'none', class: cls});
}
if (D.basemap) picture(D.basemap, 'basemap');
if (D.relief) picture(D.relief, 'relief');
if (D.boundary) el('path', {d: ringPath([D.boundary]), fill: 'none', stroke: '#333',
  'stroke-width': 1.2 * unit, 'stroke-dasharray': `${6 * unit} ${4 * unit}`, class: 'boundary'},
  null, 'operating boundary');
(D.areas || []).forEach(a => el('path', {d: ringPath(a.rings), 'fill-rule': 'evenodd',
  fill: '#e07b00', 'fill-opacity': a.opacity, stroke: '#e07b00', 'stroke-width': unit, class: 'area'},
  null, `search area ${a.id} (value ${a.value}; darker: more value per square metre)`));
D.zones.forEach(z => el('path', {d: ringPath(z.rings), 'fill-rule': 'evenodd', fill: '#d62728',
  'fill-opacity': 0.18, stroke: '#d62728', 'stroke-width': unit, class: 'zone'}, null,
  `no-fly zone ${z.id}`));
const flights = D.flights.map((f, k) => el('polyline', {
  points: f.path.map(p => `${p[0]},${-p[1]}`).join(' '), fill: 'none',
  stroke: D.colours[f.drone % D.colours.length], 'stroke-width': 1.6 * unit,
  'data-round': f.round, class: 'flight'}, null,
  `${D.depots[f.drone].id}, round ${f.round}: ${f.count} targets, take-off ${f.takeoff}, landing ${f.landing}`));
const psel = document.getElementById('profile'), chart = document.getElementById('profile-chart');
function profile(k) {
  k = Number(k); psel.value = String(k); chart.replaceChildren();
  const p = D.profiles[k], f = D.flights[k];
  const dmax = Math.max(...p.distance, 1);
  const lo = Math.min(...p.ground), hi = Math.max(...p.height), span = Math.max(hi - lo, 1);
  const X = d => 30 + 265 * d / dmax, Y = z => 150 - 135 * (z - lo) / span;
  const line = (zs, attrs) => el('polyline', Object.assign({points: p.distance.map((d, i) =>
    `${X(d)},${Y(zs[i])}`).join(' '), fill: 'none'}, attrs), chart);
  el('polygon', {points: `${X(0)},150 ` + p.distance.map((d, i) => `${X(d)},${Y(p.ground[i])}`)
    .join(' ') + ` ${X(dmax)},150`, fill: '#c9b79c', class: 'ground'}, chart, 'the ground');
  line(p.height, {stroke: D.colours[f.drone % D.colours.length], 'stroke-width': 1.5,
    class: 'drone-height'});
  for (const [z, text] of [[lo, `${lo.toFixed(0)} m`], [hi, `${hi.toFixed(0)} m`]]) {
    const t = el('text', {x: 2, y: Y(z) + 4, 'font-size': 10}, chart); t.textContent = text;
  }
  document.getElementById('profile-text').textContent = `${D.depots[f.drone].id}, round ` +
    `${f.round}: ${(dmax / 1000).toFixed(2)} km, ground ${lo.toFixed(0)}-` +
    `${Math.max(...p.ground).toFixed(0)} m, flown ${D.agl} m above it`;
}
if (D.profiles) {
  document.getElementById('terrain').hidden = false;
  D.flights.forEach((f, k) => psel.appendChild(new Option(`${D.depots[f.drone].id}, round ${f.round}`, String(k))));
  psel.addEventListener('change', () => profile(psel.value));
  flights.forEach((line, k) => line.addEventListener('click', () => profile(k)));
  if (D.flights.length) profile(0);
}
const dots = D.targets.map(t => el('circle', {cx: t.xy[0], cy: -t.xy[1], r: 3 * unit,
  fill: t.round ? D.colours[t.drone % D.colours.length] : '#999', 'data-round': t.round || 0,
  class: 'target'}, null,
  t.round ? `${t.id}: round ${t.round}, drone ${D.depots[t.drone].id}, inspected at ${t.when}` :
            `${t.id}: not inspected`));
D.depots.forEach((d, u) => el('rect', {x: d.xy[0] - 5 * unit, y: -d.xy[1] - 5 * unit,
  width: 10 * unit, height: 10 * unit, fill: D.colours[u % D.colours.length], stroke: '#000',
  'stroke-width': unit}, null, `depot of ${d.id}`));
D.depots.forEach((d, u) => { if (!d.landing) return;
  const [x, y] = [d.landing[0], -d.landing[1]];
  el('path', {d: `M${x},${y - 7 * unit}L${x + 6 * unit},${y + 5 * unit}L${x - 6 * unit},${y + 5 * unit}Z`,
    fill: D.colours[u % D.colours.length], stroke: '#000', 'stroke-width': unit, class: 'landing'},
    null, `landing point of ${d.id}: its flights end here`); });
sel.appendChild(new Option('all rounds', '0'));
for (let k = 1; k <= D.rounds; k++) sel.appendChild(new Option(`round ${k}`, String(k)));
function show(k) {
  k = Number(k); sel.value = String(k); let shown = 0;
  flights.forEach(f => { const on = k === 0 || Number(f.dataset.round) === k;
    f.style.display = on ? '' : 'none'; shown += on; });
  dots.forEach(d => { const r = Number(d.dataset.round);
    d.style.opacity = (k === 0 || r === k || r === 0) ? 1 : 0.15; });
  svg.dataset.round = String(k);
  document.getElementById('status').textContent = `showing ${shown} flight(s)` +
    (k ? ` of round ${k}` : ' of all rounds');
}
sel.addEventListener('change', () => show(sel.value));
const m = document.getElementById('metrics');
for (const [k, v] of D.metrics) { const r = m.insertRow(); r.insertCell().textContent = k; r.insertCell().textContent = v; }
const lg = document.getElementById('legend');
D.depots.forEach((d, u) => { const s = document.createElement('div');
  s.innerHTML = `<span style="background:${D.colours[u % D.colours.length]}"></span>`;
  s.appendChild(document.createTextNode(d.id)); lg.appendChild(s); });
const h = location.hash.match(/round=(\\d+)/);
show(h ? h[1] : 0);
</script></body></html>
"""


def plan_report_html(scenario: Scenario, plan: Plan, problems: Sequence[str] = (),
                     basemap: str | os.PathLike[str] | None = None) -> str:
    """The report as one HTML string; ``problems``: what the checker found
    wrong with the plan (a report made with ``--force``), shown at the top;
    ``basemap``: an MBTiles archive drawn under the plan."""
    times = flight_times(scenario, plan)
    first: dict[int, tuple[int, int, float]] = {}
    flights = []
    for f in times:
        path = scenario.legs.polyline(scenario.flight_nodes(f.drone, f.targets)).tolist()
        flights.append({"drone": f.drone, "round": f.round, "path": path,
                        "count": len(f.targets), "takeoff": clock_text(f.takeoff_s),
                        "landing": clock_text(f.landing_s)})
        for t, when in zip(f.targets, f.arrival_s, strict=True):
            first.setdefault(t, (f.round, f.drone, when))
    targets = []
    for i, target in enumerate(scenario.targets):
        entry: dict[str, Any] = {"id": target.id, "xy": scenario.target_xy[i].tolist()}
        if i in first:
            entry.update(round=first[i][0], drone=first[i][1], when=clock_text(first[i][2]))
        targets.append(entry)
    m = plan.metrics
    n = scenario.num_targets
    metrics = [
        ("algorithm", plan.algorithm),
        ("targets inspected", f"{m.total_coverage} / {n}"),
        ("new per round", ", ".join(map(str, m.new_per_round))),
        ("accumulative coverage", f"{m.accumulative_coverage} (max {n * scenario.rounds})"),
        ("weighted coverage", f"{m.weighted_coverage:.6g}"),
        ("average delay", f"{m.avg_delay_rounds:.3f} rounds, {m.avg_delay_s:.0f} s"),
        ("completion round", str(m.completion_round)),
        ("energy", f"{m.energy_total:.6g}"),
        ("flight time", clock_text(m.flight_time_s)),
    ]
    tight = tightest_flight_line(scenario, plan)
    if tight:
        metrics.append(("tightest flight", tight))
    if scenario.windy:
        metrics.append(("wind", wind_summary(scenario)))
    if scenario.terrain is not None:
        metrics.append(("terrain", terrain_summary(scenario, plan)))
    data = {"rounds": max((f.round for f in times), default=0), "flights": flights,
            "targets": targets, "colours": list(DRONE_COLOURS),
            "depots": [{"id": d.id, "xy": list(d.depot)}
                       | ({"landing": list(d.landing)} if d.landing is not None else {})
                       for d in scenario.drones],
            "metrics": metrics, "zones": [], "boundary": None,
            "areas": [{"id": a.id, "value": a.value, "opacity": round(opacity, 3),
                       "rings": [list(map(list, r)) for r in (a.polygon, *a.holes)]}
                      for a, opacity in zip(scenario.areas, shading(scenario.areas),
                                            strict=True)]}
    if scenario.terrain is not None:
        from earlybird.report.relief import flight_profile, hillshade_png

        png, extent = hillshade_png(scenario)
        data["relief"] = {"png": _data_uri(png), "extent": list(extent)}
        data["profiles"] = [flight_profile(scenario, f.drone, f.targets) for f in times]
        data["agl"] = scenario.terrain.agl_m
    if basemap is not None:
        from earlybird.report.relief import basemap_png

        data["basemap"] = {"png": _data_uri(basemap_png(scenario, basemap, view_extent(
            scenario))), "extent": list(view_extent(scenario))}
    if scenario.airspace is not None:
        data["zones"] = [{"id": z.id, "rings": [list(map(list, r)) for r in (z.polygon, *z.holes)]}
                         for z in scenario.airspace.no_fly]
        if scenario.airspace.boundary is not None:
            data["boundary"] = [list(v) for v in scenario.airspace.boundary]
    # Ids and names are data: JSON inside a <script> block, with <, > and &
    # escaped so that no input text can close the block or open a comment,
    # and shown by textContent only, never parsed as markup.
    payload = (json.dumps(data, separators=(",", ":"), allow_nan=False)
               .replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026"))
    title = html.escape(f"{scenario.name or 'earlybird plan'}: {plan.algorithm}")
    # One pass, so that a name containing "__DATA__" stays text.
    warning = ""
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        warning = ('<p id="infeasible" style="background:#fdd;border:1px solid #c00;padding:6px">'
                   "<b>This plan is infeasible</b>: the checker refuses it, so it cannot be "
                   f"flown as shown. {html.escape(problems[0])}{more}</p>")
    fill = {"__TITLE__": title, "__DATA__": payload, "__WARNING__": warning}
    return re.sub("__TITLE__|__DATA__|__WARNING__", lambda m: fill[m.group(0)], _TEMPLATE)


def write_plan_report(scenario: Scenario, plan: Plan, path: str | os.PathLike[str],
                      problems: Sequence[str] = (),
                      basemap: str | os.PathLike[str] | None = None) -> None:
    """Write :func:`plan_report_html` of ``plan`` to ``path``, atomically."""
    atomic_write(path, plan_report_html(scenario, plan, problems, basemap))


def view_extent(scenario: Scenario) -> tuple[float, float, float, float]:
    """(x0, y0, x1, y1): what the report's map shows (the stops, padded as
    its script pads them)."""
    import numpy as np

    pts = np.vstack([scenario.target_xy, scenario.depot_xy]
                    + ([scenario.landing_xy] if scenario.has_landing else []))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.05 * max(float(hi[0] - lo[0]), float(hi[1] - lo[1]), 1.0)
    return (float(lo[0]) - pad, float(lo[1]) - pad, float(hi[0]) + pad, float(hi[1]) + pad)


def _data_uri(png: bytes) -> str:
    import base64

    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")
