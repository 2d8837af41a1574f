// earlybird web planner: the map (Leaflet, planar metres in CRS.Simple)
// and what it draws: zones, the boundary, flights, targets, depots and
// landing points.
import {$, clock, el} from './dom.js';
import {colour, state} from './state.js';
import {drawGround, setupGround, showProfile} from './terrain.js';

/* global L */
export const hooks = {edited: () => {}};  // the editor's: a zone corner was dragged

export const map = L.map('map', {crs: L.CRS.Simple, minZoom: -6, maxZoom: 6, zoomSnap: 0.25,
                          attributionControl: false, doubleClickZoom: false});
map.setView([0, 0], 0);
export const layers = {
  zones: L.layerGroup().addTo(map), flights: L.layerGroup().addTo(map),
  targets: L.layerGroup().addTo(map), depots: L.layerGroup().addTo(map),
  shape: L.layerGroup().addTo(map),
};
export const ll = ([x, y]) => [y, x];
L.control.scale({imperial: false, metric: true}).addTo(map);  // CRS.Simple: units are metres
setupGround(map);
window.addEventListener('resize', () => map.invalidateSize());

// The nominal wind as an arrow in a corner: it points where the air goes
// (from_deg is where it comes from, clockwise from north, as weather reports say).
const WindControl = L.Control.extend({
  onAdd() {
    const box = el('div', {class: 'wind-arrow', role: 'img'});
    box.hidden = true;
    box.append(el('div', {class: 'wind-shaft', text: '\u2191'}), el('div', {class: 'wind-text'}));
    return box;
  },
});
const windControl = new WindControl({position: 'topright'}).addTo(map);

export function drawWind(wind) {
  const box = windControl.getContainer();
  const on = Boolean(wind && wind.speed_mps > 0);
  box.hidden = !on;
  if (!on) return;
  const towards = (Number(wind.from_deg) + 180) % 360;
  box.querySelector('.wind-shaft').style.transform = `rotate(${towards}deg)`;
  const text = `wind ${+Number(wind.speed_mps).toFixed(1)} m/s from ` +
    `${+Number(wind.from_deg).toFixed(0)}\u00b0`;
  box.querySelector('.wind-text').textContent = text;
  box.setAttribute('aria-label', text);
}

export function fit() {
  const s = state.scenario;
  if (!s) return;
  const pts = [...s.targets.map((t) => t.xy), ...s.drones.map((d) => d.depot),
               ...s.drones.filter((d) => d.landing).map((d) => d.landing)];
  if (s.boundary) pts.push(...s.boundary);
  if (!pts.length) return;
  map.fitBounds(L.latLngBounds(pts.map(ll)).pad(0.05));
}

export function tooltip(lines) {
  const box = el('div');
  lines.forEach((line, k) => { if (k) box.append(el('br')); box.append(document.createTextNode(line)); });
  return box;
}

export function inspections() {
  // target id -> {round, drone index, time}
  const seen = new Map();
  const index = new Map(state.scenario.drones.map((d, k) => [d.id, k]));
  for (const f of state.flights) {
    f.targets.forEach((t, k) => {
      if (!seen.has(t)) seen.set(t, {round: f.round, drone: index.get(f.drone) ?? 0,
                                     droneId: f.drone, time: f.arrival_s[k]});
    });
  }
  return seen;
}

// The wind of the next round to fly: after a replan (rounds 1..k flown) the
// forecast of round k + 1 (by_round), which a wind event may have changed.
// The drones that land away from their launch point, grouped by launch and
// landing point: [{depot, landing, drones}].
export function landingGroups(s) {
  const groups = new Map();
  for (const d of s.drones) {
    if (!d.landing) continue;
    const key = `${d.depot}|${d.landing}`;
    if (!groups.has(key)) groups.set(key, {depot: d.depot, landing: d.landing, drones: []});
    groups.get(key).drones.push(d);
  }
  return [...groups.values()];
}

export function nextWind() {
  const w = state.scenario && state.scenario.wind;
  if (!w || !w.by_round) return w;
  const flown = (state.job && state.job.plan && state.job.plan.fixed_rounds) || 0;
  return w.by_round[Math.min(flown, w.by_round.length - 1)];
}

export function draw() {
  const s = state.scenario;
  for (const g of Object.values(layers)) g.clearLayers();
  drawWind(nextWind());
  drawGround(map, ll);
  if (!s) return;
  for (const z of s.no_fly || []) {
    L.polygon(z.polygon.map(ll), {color: '#8b0000', weight: 2, fillOpacity: 0.25, dashArray: '4 3'})
      .bindTooltip(tooltip([`no-fly zone ${z.id}`])).addTo(layers.zones);
  }
  if (s.boundary) {
    L.polygon(s.boundary.map(ll), {color: '#1f3d7a', weight: 2, fill: false, dashArray: '8 4'})
      .bindTooltip(tooltip(['boundary'])).addTo(layers.zones);
  }
  for (const a of s.areas || []) {
    const rings = [a.polygon, ...(a.holes || [])].map((r) => r.map(ll));
    L.polygon(rings, {color: '#e07b00', weight: 2, fillOpacity: 0.08})
      .bindTooltip(tooltip([`search area ${a.id}`, `value ${a.value}, footprint ${a.footprint_m} m`]))
      .addTo(layers.zones);
  }
  const shown = $('round').value;
  const seen = state.flights.length ? inspections() : new Map();
  for (const f of state.flights) {
    if (shown !== 'all' && String(f.round) !== shown) continue;
    const k = s.drones.findIndex((d) => d.id === f.drone);
    L.polyline(f.polyline.map(ll), {color: colour(k), weight: 2, opacity: 0.85})
      .bindTooltip(tooltip([`${f.drone}, round ${f.round}`, `${f.targets.length} targets, ` +
                            `${clock(f.takeoff_s)} to ${clock(f.landing_s)}`]))
      .on('click', () => showProfile(f))
      .addTo(layers.flights);
  }
  for (const t of state.newTargets) {
    L.circleMarker(ll(t.xy), {radius: 6, color: '#000', weight: 2, fillColor: '#fff', fillOpacity: 1})
      .bindTooltip(tooltip([`new target ${t.id}`, 'joins the next replan'])).addTo(layers.targets);
  }
  for (const t of s.targets) {
    const info = seen.get(t.id);
    const visible = !info || shown === 'all' || String(info.round) === shown;
    const c = info ? colour(info.drone) : '#999999';
    const lines = [`target ${t.id}`, `value ${t.value ?? 1}, hover ${t.hover_s ?? 0} s`];
    if (info) lines.push(`round ${info.round} by ${info.droneId} at ${clock(info.time)}`);
    else if (state.flights.length) lines.push('not inspected');
    L.circleMarker(ll(t.xy), {radius: 4, color: c, weight: 1,
                              fillColor: c, fillOpacity: visible ? 0.9 : 0.15,
                              opacity: visible ? 1 : 0.3})
      .bindTooltip(tooltip(lines)).addTo(layers.targets);
  }
  s.drones.forEach((d, k) => {
    L.circleMarker(ll(d.depot), {radius: 7, color: '#000', weight: 2, fillColor: colour(k), fillOpacity: 1})
      .bindTooltip(tooltip([`depot of ${d.id}`, `battery ${d.battery} J, ${d.speed_mps} m/s`]))
      .addTo(layers.depots);
  });
  for (const group of landingGroups(s)) {  // one mark per landing point, linked to its launch point
    const k = s.drones.indexOf(group.drones[0]);
    const names = group.drones.map((d) => d.id).join(', ');
    L.polyline([ll(group.depot), ll(group.landing)], {color: colour(k), weight: 1.5, dashArray: '2 6', opacity: 0.9})
      .bindTooltip(tooltip([`${names}: carried back to the launch point`])).addTo(layers.depots);
    const mark = L.marker(ll(group.landing), {draggable: state.tool === 'edit', keyboard: false,
      title: `landing point of ${names}`,
      icon: L.divIcon({className: 'landing-mark', iconSize: [14, 14], html: ''})});
    mark.bindTooltip(tooltip([`landing point of ${names}`, 'their flights end here']));
    mark.on('add', () => { mark.getElement().style.borderColor = colour(k); });
    mark.on('dragend', () => {
      const at = mark.getLatLng();
      const xy = [Math.round(at.lng * 10) / 10, Math.round(at.lat * 10) / 10];
      for (const d of group.drones) d.landing = xy;
      hooks.edited();
    });
    mark.addTo(layers.depots);
  }
  if (state.tool === 'edit') {  // a draggable handle on every corner of every zone
    const rings = [...(s.no_fly || []).map((z) => z.polygon), ...(s.boundary ? [s.boundary] : [])];
    for (const ring of rings) {
      ring.forEach((corner, k) => {
        const handle = L.marker(ll(corner), {draggable: true, keyboard: false,
          icon: L.divIcon({className: 'corner-handle', iconSize: [12, 12]})});
        handle.on('dragend', () => {
          const at = handle.getLatLng();
          ring[k] = [Math.round(at.lng * 10) / 10, Math.round(at.lat * 10) / 10];
          hooks.edited();
        });
        handle.addTo(layers.shape);
      });
    }
  }
  if (state.shape.length) {
    const style = {color: state.tool === 'boundary' ? '#1f3d7a' : state.tool === 'area' ? '#e07b00' : '#8b0000', weight: 2};
    L.polyline(state.shape.map(ll), style).addTo(layers.shape);
    for (const p of state.shape) L.circleMarker(ll(p), {radius: 3, ...style}).addTo(layers.shape);
  }
}
