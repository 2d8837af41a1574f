// earlybird web planner: the ground. The server's pictures laid on the map in
// planar metres: the terrain's relief shaded (/api/scenarios/{id}/relief.png)
// and the basemap under it (serve --basemap); and the height profile of the
// flight clicked (the server's, in the job's flights).
import {$} from './dom.js';
import {colour, state} from './state.js';

/* global L */
const NS = 'http://www.w3.org/2000/svg';

// The planar rectangle of the terrain's samples (formats.md: origin, cell_m, rows).
export function extent(t) {
  const rows = t.heights.length, cols = t.heights[0].length;
  return [t.origin[0], t.origin[1], t.origin[0] + (cols - 1) * t.cell_m,
          t.origin[1] + (rows - 1) * t.cell_m];
}

let reliefLayer = null, reliefFor = null, basemapLayer = null, basemapFor = null;
export function drawGround(view, latLng) {
  const s = state.scenario, id = state.scenarioId;
  const reliefKey = s && s.terrain && id;
  if (reliefLayer && reliefFor !== reliefKey) { reliefLayer.remove(); reliefLayer = null; }
  if (reliefKey && !reliefLayer) {
    const [x0, y0, x1, y1] = extent(s.terrain);
    reliefLayer = L.imageOverlay(`/api/scenarios/${encodeURIComponent(id)}/relief.png`,
                                 [latLng([x0, y0]), latLng([x1, y1])],
                                 {pane: 'relief', className: 'relief'}).addTo(view);
    reliefFor = reliefKey;
  }
  const key = s && s.geo && state.basemap && id;
  if (basemapLayer && basemapFor !== key) { basemapLayer.remove(); basemapLayer = null; }
  if (key && !basemapLayer) {  // the server's tiles over the stops, warped onto the plane
    const pts = [...s.targets.map((p) => p.xy), ...s.drones.map((d) => d.depot)];
    const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
    const pad = 0.1 * Math.max(Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys), 100);
    const box = [Math.min(...xs) - pad, Math.min(...ys) - pad, Math.max(...xs) + pad, Math.max(...ys) + pad];
    const q = `x0=${box[0]}&y0=${box[1]}&x1=${box[2]}&y1=${box[3]}&width=1200`;
    basemapLayer = L.imageOverlay(`/api/scenarios/${encodeURIComponent(id)}/basemap.png?${q}`,
                                  [latLng([box[0], box[1]]), latLng([box[2], box[3]])],
                                  {pane: 'basemap', className: 'basemap'}).addTo(view);
    basemapFor = key;
  }
}

// The profile of flight f (the server's: distance, ground, height along its path).
export function showProfile(f) {
  const box = $('profile-box'), p = f && f.profile;
  if (!p) { box.hidden = true; return; }
  box.hidden = false;
  const chart = $('profile'); chart.replaceChildren();
  const total = Math.max(...p.distance, 1);
  const lo = Math.min(...p.ground), hi = Math.max(...p.height), span = Math.max(hi - lo, 1);
  const X = (v) => 34 + 260 * v / total, Y = (v) => 150 - 135 * (v - lo) / span;
  const add = (tag, attrs, text) => {
    const e = document.createElementNS(NS, tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
    if (text) e.textContent = text;
    chart.append(e); return e;
  };
  add('polygon', {points: `${X(0)},150 ` + p.distance.map((v, i) => `${X(v)},${Y(p.ground[i])}`).join(' ') +
                  ` ${X(total)},150`, fill: '#c9b79c', class: 'ground'});
  const k = state.scenario.drones.findIndex((u) => u.id === f.drone);
  add('polyline', {points: p.distance.map((v, i) => `${X(v)},${Y(p.height[i])}`).join(' '),
                   fill: 'none', stroke: colour(k), 'stroke-width': 1.5, class: 'drone-height'});
  add('text', {x: 2, y: Y(lo) + 4, 'font-size': 10}, `${lo.toFixed(0)} m`);
  add('text', {x: 2, y: Y(hi) + 4, 'font-size': 10}, `${hi.toFixed(0)} m`);
  const agl = state.scenario.terrain ? state.scenario.terrain.agl_m : 0;
  $('profile-text').textContent = `${f.drone}, round ${f.round}: ${(total / 1000).toFixed(2)} km, ` +
    `ground ${lo.toFixed(0)}-${Math.max(...p.ground).toFixed(0)} m, flown ${agl} m above it`;
}

export function setupGround(view) {
  view.createPane('basemap').style.zIndex = 250;
  view.createPane('relief').style.zIndex = 300;
  for (const name of ['basemap', 'relief']) view.getPane(name).style.pointerEvents = 'none';
}
