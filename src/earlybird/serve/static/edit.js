// Editing the scenario on the map: targets, depots, landing points, no-fly
// zones, the boundary, search areas, rounds, weights and the wind (with the forecast
// error's members from the server).
import {$, say} from './dom.js';
import {api} from './api.js';
import {draw, hooks, map, nextWind} from './map.js';
import {showNewTargets} from './replan.js';
import {showScenario} from './energy.js';
import {state} from './state.js';

// ---------------------------------------------------------------- the map
map.on('click', (e) => {
  if (!state.scenario) return;
  const xy = [Math.round(e.latlng.lng * 10) / 10, Math.round(e.latlng.lat * 10) / 10];
  if (state.tool === 'target') addTarget(xy);
  else if (state.tool === 'landing') setLanding(xy);
  else if (state.tool === 'no_fly' || state.tool === 'boundary' || state.tool === 'area') {
    state.shape.push(xy);
    draw();
  }
});
map.on('dblclick', () => { if (state.shape.length >= 3) finishShape(); });

// ---------------------------------------------------------------- editing
hooks.edited = () => edited();

export function edited() {
  state.scenarioId = null;  // sent again at the next Plan
  showScenario();
}

export function setTool(tool) {
  state.tool = tool;
  for (const b of document.querySelectorAll('[data-tool]')) {
    b.setAttribute('aria-pressed', String(b.dataset.tool === tool));
  }
  $('shape-tools').hidden = !(tool === 'no_fly' || tool === 'boundary' || tool === 'area');
  $('area-tools').hidden = tool !== 'area';
  if (tool !== 'landing') state.landingFor = null;
  showLandingNote();
  state.shape = [];
  map.getContainer().style.cursor = tool === 'pan' || tool === 'edit' ? '' : 'crosshair';
  draw();
}
for (const b of document.querySelectorAll('[data-tool]')) b.addEventListener('click', () => setTool(b.dataset.tool));

// Landing elsewhere (formats.md, drones[].landing): the drones launched where
// the chosen drone is land where the map is clicked next, as a GeoJSON
// landing Point names its launch point (its depot).
export function placeLanding(drone) {
  setTool('landing');
  state.landingFor = drone.depot;
  showLandingNote();
}

export function setLanding(xy) {
  const s = state.scenario;
  if (!state.landingFor) return;
  const key = String(state.landingFor);
  for (const d of s.drones) if (String(d.depot) === key) d.landing = xy;
  setTool('pan');
  edited();
}

export function landAtHome(drone) {
  const key = String(drone.depot);
  for (const d of state.scenario.drones) if (String(d.depot) === key) delete d.landing;
  edited();
}

function showLandingNote() {
  const s = state.scenario;
  const from = state.landingFor && s ? s.drones.filter((d) => String(d.depot) === String(state.landingFor)) : [];
  $('landing-note').textContent = from.length
    ? `click the map where ${from.map((d) => d.id).join(', ')} should land (they launch from ${state.landingFor.join(', ')})`
    : '';
}

export function freshId(prefix, taken) {
  let k = 1;
  while (taken.has(`${prefix}${k}`)) k += 1;
  return `${prefix}${k}`;
}

export function addTarget(xy) {
  const s = state.scenario;
  const taken = new Set(s.targets.map((t) => t.id));
  const hover = s.targets.length ? s.targets[0].hover_s : 5;
  const t = {id: freshId(state.job ? 'n' : 't', taken), xy, hover_s: hover, value: 1};
  for (const o of state.newTargets) taken.add(o.id);
  t.id = freshId(state.job ? 'n' : 't', taken);
  if (state.job && state.job.plan) {
    state.newTargets.push(t);  // joins the next replan as targets_added
    showNewTargets();
    draw();
  } else {
    s.targets.push(t);
    edited();
  }
}

$('add-xy').addEventListener('submit', (e) => {
  e.preventDefault();
  if (!state.scenario) return say('load a scenario first');
  const parts = $('xy').value.split(',').map((v) => Number(v.trim()));
  if (parts.length !== 2 || !parts.every(isFinite)) return say(`target: expected "x, y" in metres, got "${$('xy').value}"`);
  addTarget(parts);
  $('xy').value = '';
});

export function finishShape() {
  if (state.shape.length < 3) return say('a zone needs at least 3 points');
  const s = state.scenario;
  if (state.tool === 'boundary') s.boundary = state.shape.slice();
  else if (state.tool === 'area') {
    const value = Number($('area-value').value), footprint = Number($('area-footprint').value);
    const altitude = $('area-altitude').value === '' ? null : Number($('area-altitude').value);
    if (!Number.isFinite(value) || value < 0) return say('area priority: a number >= 0');
    if (!Number.isFinite(footprint) || footprint <= 0) return say('sensor footprint: a number > 0 (metres)');
    if (altitude !== null && !(Number.isFinite(altitude) && altitude > 0)) return say('flying height: a number > 0 (metres), or empty');
    s.areas = s.areas || [];
    const area = {id: freshId('area', new Set(s.areas.map((a) => a.id))), polygon: state.shape.slice(),
                  value, footprint_m: footprint};
    if (altitude !== null) area.altitude_m = altitude;  // its points are flown at this height
    s.areas.push(area);
    // the server makes its inspection points when the scenario is sent (earlybird areas)
  } else {
    s.no_fly = s.no_fly || [];
    s.no_fly.push({id: freshId('zone', new Set(s.no_fly.map((z) => z.id))), polygon: state.shape.slice()});
  }
  state.shape = [];
  edited();
}
$('finish-shape').addEventListener('click', finishShape);
$('undo-point').addEventListener('click', () => { state.shape.pop(); draw(); });
$('drop-shape').addEventListener('click', () => { state.shape = []; draw(); });

$('rounds').addEventListener('change', () => {
  const n = Number($('rounds').value);
  if (state.scenario && Number.isInteger(n) && n >= 1) { state.scenario.rounds = n; edited(); }
});
$('weights').addEventListener('change', () => {
  if (state.scenario) { state.scenario.weights = $('weights').value; edited(); }
});
for (const id of ['wind-speed', 'wind-from', 'wind-error']) $(id).addEventListener('change', setWind);

export async function setWind() {
  // the scenario's nominal wind (formats.md): a speed >= 0 and the direction it blows
  // FROM in [0, 360); an ensemble or by_round from a loaded file is kept as it is. A
  // forecast error E adds eight ensemble members around the nominal wind, every 45
  // degrees, on the octagon whose inscribed circle has radius E (as generate
  // --wind-error-mps and RoundWind.spread): every plan then holds under every wind
  // within E of the nominal one, the members it made last time replaced. The server
  // makes the members (POST /api/wind/spread): one definition, RoundWind.spread.
  const s = state.scenario;
  if (!s) return;
  const speed = $('wind-speed').value === '' ? 0 : Number($('wind-speed').value);
  const from = $('wind-from').value === '' ? 0 : Number($('wind-from').value);
  const error = $('wind-error').value === '' ? 0 : Number($('wind-error').value);
  if (!Number.isFinite(speed) || speed < 0 || !Number.isFinite(from) || from < 0 || from >= 360) {
    $('wind-note').textContent = 'wind: a speed >= 0 m/s and a direction in [0, 360) degrees';
    return;
  }
  if (!Number.isFinite(error) || error < 0 || error > 50) {
    $('wind-note').textContent = 'forecast error: a number from 0 to 50 m/s';
    return;
  }
  const winds = [{speed_mps: speed, from_deg: from}, ...((s.wind && s.wind.by_round) || [])];
  const ticket = (state.windTicket = (state.windTicket || 0) + 1);
  let spreads = [];
  try {
    spreads = error > 0 ? await Promise.all(winds.map((w) => api('POST', '/api/wind/spread',
      {speed_mps: w.speed_mps, from_deg: w.from_deg || 0, error_mps: error}))) : [];
  } catch (err) {
    $('wind-note').textContent = `forecast error: ${err.message}`;
    return;
  }
  if (ticket !== state.windTicket || s !== state.scenario) return;  // a later edit won
  const rest = s.wind ? {...s.wind} : {};
  delete rest.speed_mps; delete rest.from_deg;
  const own = (list) => (list || []).filter((m) => !state.errorMembers.has(memberKey(m)));
  rest.ensemble = own(rest.ensemble);
  if (rest.by_round) rest.by_round = rest.by_round.map((r) => ({...r, ensemble: own(r.ensemble)}));
  state.errorMembers = new Set();
  if (error > 0) {
    const made = spreads.map((out) => out.members);
    made.flat().forEach((m) => state.errorMembers.add(memberKey(m)));
    rest.ensemble = [...rest.ensemble, ...made[0]];
    if (rest.by_round) rest.by_round = rest.by_round.map((r, k) => ({...r, ensemble: [...r.ensemble, ...made[k + 1]]}));
  }
  if (rest.by_round) rest.by_round = rest.by_round.map((r) => { if (!r.ensemble.length) delete r.ensemble; return r; });
  if (!rest.ensemble.length) delete rest.ensemble;
  if (speed === 0 && !Object.keys(rest).length) delete s.wind;
  else s.wind = {speed_mps: speed, from_deg: from, ...rest};
  showWind();
  edited();
}

// members are told apart by value: the page's scenario is replaced by the server's
// normalised copy when it is sent
export function memberKey(m) { return `${m.speed_mps},${m.from_deg}`; }

export function showWind() {
  const w = state.scenario && state.scenario.wind;
  $('wind-speed').value = w && w.speed_mps ? w.speed_mps : '';
  $('wind-from').value = w && w.speed_mps ? w.from_deg : '';
  const members = w && w.ensemble ? w.ensemble.length : 0;
  const made = w && w.ensemble ? w.ensemble.filter((m) => state.errorMembers.has(memberKey(m))).length : 0;
  const flown = (state.job && state.job.plan && state.job.plan.fixed_rounds) || 0;
  const replanned = Boolean(w && w.by_round && flown > 0);
  const extra = w ? [members - made ? `${members - made} ensemble members (from the file)` : '',
                     made ? `${made} members for the forecast error` : '',
                     w.by_round && !replanned ? 'a forecast per round (from the file)' : '']
    .filter(Boolean) : [];
  const next = nextWind();
  $('wind-note').textContent = !w ? '' : replanned
    ? `rounds ${flown + 1} on are planned in ${fmtWind(next)}` +
      ((next.ensemble || []).length ? ` and ${next.ensemble.length} ensemble members` : '') +
      ' (the forecast of the replan: the wind event, from the logs or typed)'
    : `plans hold in ${fmtWind(w)}` + (extra.length ? ` and ${extra.join(', ')}` : '');
}

export function fmtWind(w) {
  return `${+Number(w.speed_mps).toFixed(1)} m/s from ${+Number(w.from_deg).toFixed(0)}\u00b0`;
}
