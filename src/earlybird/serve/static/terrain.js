// earlybird web planner: the ground. Relief shading of a scenario's terrain
// (drawn once per scenario on a canvas, laid on the map in planar metres),
// the server's basemap under it (serve --basemap), and the height profile
// of the flight clicked (the drone at the ground + agl_m, and the ground).
import {$, el} from './dom.js';
import {colour, state} from './state.js';

/* global L */
const NS = 'http://www.w3.org/2000/svg';
const shaded = new WeakMap();  // terrain object -> data URL

// The ground's height at planar (x, y): bilinear in the four samples around
// it (formats.md), NaN outside the grid or next to a null sample.
export function ground(t, x, y) {
  const fx = (x - t.origin[0]) / t.cell_m, fy = (y - t.origin[1]) / t.cell_m;
  const rows = t.heights.length, cols = t.heights[0].length;
  if (!(fx >= 0 && fx <= cols - 1 && fy >= 0 && fy <= rows - 1)) return NaN;
  const j = Math.min(Math.floor(fx), cols - 2), i = Math.min(Math.floor(fy), rows - 2);
  const tx = fx - j, ty = fy - i, h = t.heights;
  const c = [h[i][j], h[i][j + 1], h[i + 1][j], h[i + 1][j + 1]];
  if (c.some((v) => v === null)) return NaN;
  return (c[0] * (1 - tx) + c[1] * tx) * (1 - ty) + (c[2] * (1 - tx) + c[3] * tx) * ty;
}

export function extent(t) {
  const rows = t.heights.length, cols = t.heights[0].length;
  return [t.origin[0], t.origin[1], t.origin[0] + (cols - 1) * t.cell_m,
          t.origin[1] + (rows - 1) * t.cell_m];
}

// Light from the north-west, 45 degrees up: the normal (-dz/dx, -dz/dy, 1)
// against the light, grey with some transparency; no data stays clear.
function hillshade(t) {
  if (shaded.has(t)) return shaded.get(t);
  const rows = t.heights.length, cols = t.heights[0].length;
  const canvas = document.createElement('canvas');
  canvas.width = cols; canvas.height = rows;
  const ctx = canvas.getContext('2d'), img = ctx.createImageData(cols, rows);
  const at = (i, j) => {
    const v = t.heights[Math.max(0, Math.min(rows - 1, i))][Math.max(0, Math.min(cols - 1, j))];
    return v === null ? NaN : v;
  };
  const az = 315 * Math.PI / 180, alt = 45 * Math.PI / 180;
  const lx = Math.sin(az) * Math.cos(alt), ly = Math.cos(az) * Math.cos(alt), lz = Math.sin(alt);
  for (let r = 0; r < rows; r++) {
    const i = rows - 1 - r;  // picture rows run north to south
    for (let j = 0; j < cols; j++) {
      const east = (at(i, j + 1) - at(i, j - 1)) / (2 * t.cell_m);
      const north = (at(i + 1, j) - at(i - 1, j)) / (2 * t.cell_m);
      const shade = Math.max(0, Math.min(1, (-east * lx - north * ly + lz) /
                                         Math.sqrt(east * east + north * north + 1)));
      const k = 4 * (r * cols + j), known = Number.isFinite(shade) && !Number.isNaN(at(i, j));
      img.data[k] = img.data[k + 1] = img.data[k + 2] = Math.round(255 * (known ? shade : 0));
      img.data[k + 3] = known ? 140 : 0;
    }
  }
  ctx.putImageData(img, 0, 0);
  const url = canvas.toDataURL('image/png');
  shaded.set(t, url);
  return url;
}

let reliefLayer = null, basemapLayer = null, basemapFor = null;
export function drawGround(map, ll) {
  const s = state.scenario, t = s && s.terrain;
  if (reliefLayer) { reliefLayer.remove(); reliefLayer = null; }
  if (t) {
    const [x0, y0, x1, y1] = extent(t);
    reliefLayer = L.imageOverlay(hillshade(t), [ll([x0, y0]), ll([x1, y1])],
                                 {pane: 'relief', className: 'relief'}).addTo(map);
  }
  const key = s && s.geo && state.basemap && state.scenarioId;
  if (basemapLayer && basemapFor !== key) { basemapLayer.remove(); basemapLayer = null; }
  if (key && !basemapLayer) {  // the server's tiles over the stops, warped onto the plane
    const pts = [...s.targets.map((p) => p.xy), ...s.drones.map((d) => d.depot)];
    const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
    const pad = 0.1 * Math.max(Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys), 100);
    const box = [Math.min(...xs) - pad, Math.min(...ys) - pad, Math.max(...xs) + pad, Math.max(...ys) + pad];
    const q = `x0=${box[0]}&y0=${box[1]}&x1=${box[2]}&y1=${box[3]}&width=1200`;
    basemapLayer = L.imageOverlay(`/api/scenarios/${encodeURIComponent(state.scenarioId)}/basemap.png?${q}`,
                                  [ll([box[0], box[1]]), ll([box[2], box[3]])],
                                  {pane: 'basemap', className: 'basemap'}).addTo(map);
    basemapFor = key;
  }
}

// The profile of flight f (its polyline, depot to depot): samples every
// cell_m / 2 along it, thinned to about 300 points.
export function showProfile(f) {
  const s = state.scenario, t = s && s.terrain;
  const box = $('profile-box');
  if (!t || !f) { box.hidden = true; return; }
  box.hidden = false;
  const path = f.polyline;
  let total = 0;
  for (let k = 1; k < path.length; k++) total += Math.hypot(path[k][0] - path[k - 1][0], path[k][1] - path[k - 1][1]);
  const step = Math.max(t.cell_m / 2, total / 300);
  const d = [0], g = [ground(t, path[0][0], path[0][1])];
  let at = 0;
  for (let k = 1; k < path.length; k++) {
    const [px, py] = path[k - 1], [qx, qy] = path[k], length = Math.hypot(qx - px, qy - py);
    const n = Math.max(1, Math.ceil(length / step));
    for (let i = 1; i <= n; i++) {
      d.push(at + length * i / n); g.push(ground(t, px + (qx - px) * i / n, py + (qy - py) * i / n));
    }
    at += length;
  }
  const z = g.map((v) => v + t.agl_m);
  const chart = $('profile'); chart.replaceChildren();
  const known = g.filter(Number.isFinite), lo = Math.min(...known), hi = Math.max(...z.filter(Number.isFinite));
  const span = Math.max(hi - lo, 1), X = (v) => 34 + 260 * v / Math.max(total, 1), Y = (v) => 150 - 135 * (v - lo) / span;
  const add = (tag, attrs, text) => {
    const e = document.createElementNS(NS, tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
    if (text) e.textContent = text;
    chart.append(e); return e;
  };
  add('polygon', {points: `${X(0)},150 ` + d.map((v, i) => `${X(v)},${Y(g[i])}`).join(' ') + ` ${X(total)},150`,
                  fill: '#c9b79c', class: 'ground'});
  const k = s.drones.findIndex((u) => u.id === f.drone);
  add('polyline', {points: [`${X(0)},${Y(g[0])}`, ...d.map((v, i) => `${X(v)},${Y(z[i])}`), `${X(total)},${Y(g[g.length - 1])}`].join(' '),
                   fill: 'none', stroke: colour(k), 'stroke-width': 1.5, class: 'drone-height'});
  add('text', {x: 2, y: Y(lo) + 4, 'font-size': 10}, `${lo.toFixed(0)} m`);
  add('text', {x: 2, y: Y(hi) + 4, 'font-size': 10}, `${hi.toFixed(0)} m`);
  $('profile-text').textContent = `${f.drone}, round ${f.round}: ${(total / 1000).toFixed(2)} km, ` +
    `ground ${lo.toFixed(0)}-${Math.max(...known).toFixed(0)} m, flown ${t.agl_m} m above it`;
}

export function setup(map) {
  map.createPane('basemap').style.zIndex = 250;
  map.createPane('relief').style.zIndex = 300;
  for (const name of ['basemap', 'relief']) map.getPane(name).style.pointerEvents = 'none';
}
