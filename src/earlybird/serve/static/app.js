// earlybird web planner: load, edit, plan, follow, download, replan.
// Everything from a scenario or plan (ids, names) is shown with textContent
// or as Leaflet tooltips built from text nodes: never as markup.
import {api} from './api.js';
import {$, clock, cssId, el, fmt, say} from './dom.js';
import {draw, fit, hooks, layers, ll, map, nextWind, tooltip} from './map.js';
import {colour, state} from './state.js';

// ---------------------------------------------------------------- helpers
// ---------------------------------------------------------------- the map
map.on('click', (e) => {
  if (!state.scenario) return;
  const xy = [Math.round(e.latlng.lng * 10) / 10, Math.round(e.latlng.lat * 10) / 10];
  if (state.tool === 'target') addTarget(xy);
  else if (state.tool === 'no_fly' || state.tool === 'boundary' || state.tool === 'area') {
    state.shape.push(xy);
    draw();
  }
});
map.on('dblclick', () => { if (state.shape.length >= 3) finishShape(); });

// ---------------------------------------------------------------- editing
hooks.edited = () => edited();

function edited() {
  state.scenarioId = null;  // sent again at the next Plan
  showScenario();
}

function setTool(tool) {
  state.tool = tool;
  for (const b of document.querySelectorAll('[data-tool]')) {
    b.setAttribute('aria-pressed', String(b.dataset.tool === tool));
  }
  $('shape-tools').hidden = !(tool === 'no_fly' || tool === 'boundary' || tool === 'area');
  $('area-tools').hidden = tool !== 'area';
  state.shape = [];
  map.getContainer().style.cursor = tool === 'pan' || tool === 'edit' ? '' : 'crosshair';
  draw();
}
for (const b of document.querySelectorAll('[data-tool]')) b.addEventListener('click', () => setTool(b.dataset.tool));

function freshId(prefix, taken) {
  let k = 1;
  while (taken.has(`${prefix}${k}`)) k += 1;
  return `${prefix}${k}`;
}

function addTarget(xy) {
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

function finishShape() {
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

async function setWind() {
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
function memberKey(m) { return `${m.speed_mps},${m.from_deg}`; }

function showWind() {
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

function fmtWind(w) {
  return `${+Number(w.speed_mps).toFixed(1)} m/s from ${+Number(w.from_deg).toFixed(0)}\u00b0`;
}

// ---------------------------------------------------------------- energy
// The scenario's energy model (formats.md: linear by default, hover_cost and
// distance_cost 1); a fit from flight logs (POST /api/calibrate) replaces it.
for (const id of ['e-hover', 'e-distance']) $(id).addEventListener('change', setLinear);

function setLinear() {
  const s = state.scenario;
  if (!s) return;
  const hover = Number($('e-hover').value), distance = Number($('e-distance').value);
  if (!Number.isFinite(hover) || hover < 0 || !Number.isFinite(distance) || distance < 0) {
    $('energy-now').textContent = 'energy: hover and distance costs must be numbers >= 0';
    return;
  }
  s.energy = {model: 'linear', hover_cost: hover, distance_cost: distance};
  edited();
}

function showEnergy() {
  const e = (state.scenario && state.scenario.energy) || {model: 'linear', hover_cost: 1, distance_cost: 1};
  const linear = e.model === 'linear';
  $('e-hover').disabled = $('e-distance').disabled = !linear;
  $('e-hover').value = linear ? e.hover_cost : '';
  $('e-distance').value = linear ? e.distance_cost : '';
  $('energy-now').textContent = linear
    ? `linear: ${e.hover_cost} per hover second, ${e.distance_cost} per metre, in the batteries' units`
    : `${e.model}` + (e.preset ? ` (${e.preset})` : '') + ': set from a file or a fit; the costs above are for linear models';
}

$('cal-logs').addEventListener('change', calibrateFromLogs);

async function calibrateFromLogs() {
  const files = [...$('cal-logs').files];
  if (!files.length) return;
  const units = $('cal-units').value;
  $('cal-use').hidden = true;
  state.calibration = null;
  $('cal-note').textContent = `fitting ${files.length} log${files.length > 1 ? 's' : ''}…`;
  try {
    const logs = [];
    for (const file of files) logs.push({name: file.name, data: await base64(file)});
    const p = await api('POST', '/api/calibrate', {logs, units});
    state.calibration = p;
    const lin = p.fit.linear, rot = p.fit.rotary_wing;
    const worst = (key) => Math.max(0, ...p.validation.map((r) => Math.abs(r[key])));
    const minutes = p.flights.reduce((sum, f) => sum + f.duration_s, 0) / 60;
    $('cal-note').textContent =
      `${p.flights.length} flight${p.flights.length > 1 ? 's' : ''}, ${fmt(minutes)} min: ` +
      `linear ${sig(p.linear.hover_cost)} ${units}/s hovering, ${sig(p.linear.distance_cost)} ${units}/m ` +
      `(R\u00b2 ${fmt(lin.r2, 3)}` + (p.validation.length ? `, a left-out flight within ${fmt(worst('linear_error_pct'))} %` : '') + ')' +
      (p.rotary_wing ? `; rotary-wing R\u00b2 ${fmt(rot.r2, 3)}` +
        (p.validation.length ? ` (within ${fmt(worst('rotary_wing_error_pct'))} %)` : '') : '') +
      (p.battery ? `; the logs state a ${fmt(p.battery)} ${units} battery` : '') +
      (p.notes.length ? `. ${p.notes.join('; ')}` : '');
    $('use-rotary').hidden = !p.rotary_wing;
    $('cal-use').hidden = false;
  } catch (err) {
    $('cal-note').textContent = err.message;
  }
}

function sig(x) { return Number(x.toPrecision(4)).toString(); }

function useFit(model) {
  const s = state.scenario, p = state.calibration;
  if (!s || !p || !model) return;
  s.energy = model;
  edited();
  say(`energy model set from the logs (${model.model}): batteries are now read in ${p.units}` +
      (p.battery ? `; the logs state ${fmt(p.battery)} ${p.units}` : '') + ', check them in the Drones table', true);
}
$('use-linear').addEventListener('click', () => useFit(state.calibration && state.calibration.linear));
$('use-rotary').addEventListener('click', () => useFit(state.calibration && state.calibration.rotary_wing));

function showScenario() {
  const s = state.scenario;
  $('rounds').value = s.rounds;
  $('weights').value = typeof s.weights === 'string' ? s.weights : 'ac';
  showWind();
  showEnergy();
  const body = $('drones').tBodies[0];
  body.replaceChildren();
  s.drones.forEach((d, k) => {
    const num = (key, step) => {
      const input = el('input', {type: 'number', step, min: '0', 'aria-label': `${d.id} ${key}`});
      input.value = d[key];
      input.addEventListener('change', () => {
        const v = Number(input.value);
        if (isFinite(v) && v > 0) { d[key] = v; edited(); } else say(`${key}: must be > 0`);
      });
      return input;
    };
    const name = el('td', {class: 'nowrap'});
    name.append(el('span', {class: 'swatch'}), document.createTextNode(d.id));
    name.firstChild.style.background = colour(k);
    body.append(el('tr', {}, name, el('td', {}, num('battery', '100')), el('td', {}, num('speed_mps', '0.5'))));
  });
  const zones = $('zones');
  zones.replaceChildren();
  for (const z of s.no_fly || []) {
    zones.append(el('li', {}, el('span', {text: `no-fly ${z.id} (${z.polygon.length} corners)`}),
      el('button', {type: 'button', text: 'Remove', 'aria-label': `remove no-fly zone ${z.id}`,
                    onclick: () => { s.no_fly = s.no_fly.filter((o) => o !== z); if (!s.no_fly.length) delete s.no_fly; edited(); }})));
  }
  if (s.boundary) {
    zones.append(el('li', {}, el('span', {text: `boundary (${s.boundary.length} corners)`}),
      el('button', {type: 'button', text: 'Remove', 'aria-label': 'remove the boundary',
                    onclick: () => { delete s.boundary; edited(); }})));
  }
  if (!zones.children.length) zones.append(el('li', {class: 'muted', text: 'no zones'}));
  const areas = $('areas');
  areas.replaceChildren();
  for (const a of s.areas || []) {
    const points = s.targets.filter((t) => t.area === a.id).length;
    areas.append(el('li', {}, el('span', {text: `area ${a.id}: value ${a.value}, footprint ${sig(a.footprint_m)} m` +
                                             (a.altitude_m ? ` at ${a.altitude_m} m` : '') + ', ' +
                                             (points ? `${points} points` : 'points made when planned')}),
      el('button', {type: 'button', text: 'Remove', 'aria-label': `remove search area ${a.id}`,
                    onclick: () => {
                      s.areas = s.areas.filter((o) => o !== a);
                      s.targets = s.targets.filter((t) => t.area !== a.id);
                      if (!s.areas.length) delete s.areas;
                      edited();
                    }})));
  }
  if (!areas.children.length) areas.append(el('li', {class: 'muted', text: 'no search areas'}));
  $('scn-summary').textContent = `${s.name || 'scenario'}: ${s.targets.length} targets, ` +
    `${s.drones.length} drones, ${s.rounds} rounds` + (s.geo ? ', on the map' : ', metres (no map origin)');
  draw();
}

// ---------------------------------------------------------------- loading
async function loadText(text, fileName) {
  let data;
  try { data = JSON.parse(text); } catch (err) { return say(`${fileName}: not JSON (${err.message})`); }
  const body = {scenario: data};
  if (data && data.type === 'FeatureCollection') {
    const battery = Number($('g-battery').value), speed = Number($('g-speed').value);
    for (const f of data.features || []) {
      const p = f && f.properties;
      if (p && p.role === 'depot' && !p.profile) {
        if (p.battery === undefined) p.battery = battery;
        if (p.speed_mps === undefined) p.speed_mps = speed;
      }
    }
    const embedded = (data.earlybird && typeof data.earlybird === 'object') ? data.earlybird : {};
    const file = state.settingsFile;
    if (file && file.toml !== undefined) {  // the command line's --settings file: it decides
      body.settings_toml = file.toml;
      body.settings = {name: fileName.replace(/\.[^.]*$/, '')};
    } else if (file) {
      body.settings = {...file.json, name: file.json.name ?? fileName.replace(/\.[^.]*$/, '')};
    } else {
      body.settings = {rounds: embedded.rounds ?? Number($('g-rounds').value),
                       weights: embedded.weights ?? $('g-weights').value,
                       clearance_m: Number($('g-clearance').value),
                       hover_s: embedded.hover_s ?? Number($('g-hover').value),
                       name: fileName.replace(/\.[^.]*$/, '')};
    }
    state.lastGeo = {text, fileName};
  }
  const origin = parseOrigin();
  if (origin === false) return;
  if (origin) body.origin = origin;
  try {
    const out = await api('POST', '/api/scenarios', body);
    state.scenario = out.scenario;
    state.scenarioId = out.id;
    state.job = null; state.flights = []; state.newTargets = [];
    state.errorMembers = new Set(); $('wind-error').value = '';  // a new file's own ensemble
    const error = out.summary.wind_error_mps || 0;
    if (error > 0 && state.scenario.wind) {  // a settings file's forecast error made these
      $('wind-error').value = String(error);
      const last8 = (list) => (list || []).slice(-8).forEach((m) => state.errorMembers.add(memberKey(m)));
      last8(state.scenario.wind.ensemble);
      (state.scenario.wind.by_round || []).forEach((r) => last8(r.ensemble));
    }
    state.logWind = null; $('logs-wind-box').hidden = true;
    $('result').hidden = true; $('between').hidden = true;
    showScenario();
    fit();
    say(`loaded ${fileName}: ${out.summary.targets} targets, ${out.summary.drones} drones`, true);
  } catch (err) { say(err.message); }
}

$('settings-file').addEventListener('change', async () => {
  // a settings file as the command line takes it (TOML is read by the server); a GeoJSON
  // loaded before is loaded again with it
  const file = $('settings-file').files[0];
  if (!file) { state.settingsFile = null; $('settings-note').textContent = 'Without a file, these:'; return; }
  const text = await file.text();
  if (/\.json$/i.test(file.name)) {
    let json;
    try { json = JSON.parse(text); } catch (err) { return say(`${file.name}: not JSON (${err.message})`); }
    if (!json || typeof json !== 'object' || Array.isArray(json)) return say(`${file.name}: not a settings object`);
    state.settingsFile = {name: file.name, json};
  } else {
    state.settingsFile = {name: file.name, toml: text};
  }
  $('settings-note').textContent = `${file.name} gives the settings (the fields below are not used)`;
  if (state.lastGeo) await loadText(state.lastGeo.text, state.lastGeo.fileName);
});

function parseOrigin() {
  const text = $('origin').value.trim();
  if (!text) return null;
  const parts = text.split(',').map((v) => Number(v.trim()));
  if (parts.length !== 2 || !parts.every(isFinite)) {
    say(`origin: expected "lon, lat" in degrees, got "${text}"`);
    return false;
  }
  return parts;
}
$('origin').addEventListener('change', () => {
  const o = parseOrigin();
  if (o && state.scenario) { state.scenario.geo = {projection: 'aeqd', lon_0: o[0], lat_0: o[1]}; edited(); }
});

function readFile(file) {
  if (!file) return;
  const reader = new FileReader();
  reader.onload = () => loadText(String(reader.result), file.name);
  reader.onerror = () => say(`${file.name}: could not be read`);
  reader.readAsText(file);
}
$('file').addEventListener('change', (e) => readFile(e.target.files[0]));
const drop = $('drop');
for (const target of [drop, document.body]) {
  target.addEventListener('dragover', (e) => { e.preventDefault(); drop.classList.add('over'); });
  target.addEventListener('dragleave', () => drop.classList.remove('over'));
  target.addEventListener('drop', (e) => {
    e.preventDefault(); drop.classList.remove('over');
    readFile(e.dataTransfer.files[0]);
  });
}

// ---------------------------------------------------------------- planning
async function ensureScenario() {
  if (state.scenarioId) return state.scenarioId;
  const out = await api('POST', '/api/scenarios', {scenario: state.scenario});
  state.scenario = out.scenario;
  state.scenarioId = out.id;
  return out.id;
}

function planParams() {
  const limit = $('time-limit').value.trim();
  return {method: $('method').value, time_limit: limit ? Number(limit) : null,
          reserve: Number($('reserve').value || 0), seed: 0};
}

$('plan').addEventListener('click', async () => {
  if (!state.scenario) return say('load a scenario first (drop a file or choose one)');
  say('');
  try {
    const sid = await ensureScenario();
    const job = await api('POST', '/api/jobs', {scenario_id: sid, ...planParams()});
    follow(job.id);
  } catch (err) { say(err.message); }
});

$('cancel').addEventListener('click', async () => {
  if (!state.following) return;
  try { await api('POST', `/api/jobs/${state.following}/cancel`); } catch (err) { say(err.message); }
});

function follow(jobId) {
  if (state.events) state.events.close();
  state.following = jobId;
  state.started = performance.now();
  $('plan').disabled = true; $('replan').disabled = true; $('cancel').disabled = false;
  $('progress').textContent = 'queued…';
  const source = new EventSource(`/api/jobs/${jobId}/events`);
  state.events = source;
  source.onmessage = async (e) => {
    const ev = JSON.parse(e.data);
    const p = ev.progress || {};
    if (ev.status === 'queued') {
      $('progress').textContent = 'queued: waiting for a free planning worker (a job ahead of ' +
        'it, or the worker loading its compiled kernels)…';
      return;
    }
    if (ev.status === 'running') {
      $('progress').textContent = p.w == null
        ? `running: building the first plan (candidate flights, construction), ${fmt(p.elapsed_s ?? 0)} s…`
        : `running: searching; best W(N) so far ${fmt(p.w, 0)}, ${fmt(p.elapsed_s ?? 0)} s`;
      return;
    }
    source.close(); state.events = null;
    $('plan').disabled = false; $('replan').disabled = false; $('cancel').disabled = true;
    if (ev.status === 'done' || ev.status === 'cancelled') {
      await showJob(jobId);
      const took = (performance.now() - state.started) / 1000;
      $('progress').textContent = `${ev.status}: W(N) ${fmt(p.w, 0)} (solver ${fmt(p.elapsed_s)} s, ` +
        `shown after ${fmt(took)} s)`;
    } else {
      $('progress').textContent = ev.status;
      say(ev.error || `the job ended ${ev.status}`);
    }
    refreshJobs();
  };
  source.onerror = () => { if (state.events === source) $('progress').textContent += ' (reconnecting…)'; };
}

// ---------------------------------------------------------------- results
async function showJob(jobId) {
  const job = await api('GET', `/api/jobs/${jobId}`);
  if (!job.plan) { say(`job ${jobId} has no plan (${job.status})`); return; }
  const sid = job.result_scenario_id || job.scenario_id;
  const [scenario, flights] = await Promise.all([api('GET', `/api/scenarios/${sid}`),
                                                 api('GET', `/api/jobs/${jobId}/flights`)]);
  state.job = job; state.flights = flights.flights; state.newTargets = [];
  state.scenario = scenario; state.scenarioId = sid;
  showScenario();
  const rounds = $('round');
  rounds.replaceChildren(el('option', {value: 'all', text: 'all rounds'}));
  // rounds 1 to the last one with a flight (never N options for a huge N)
  const last = Math.max(1, ...state.flights.map((f) => f.round));
  for (let k = 1; k <= last; k += 1) {
    rounds.append(el('option', {value: String(k), text: `round ${k}` + (k <= (job.plan.fixed_rounds || 0) ? ' (flown)' : '')}));
  }
  rounds.value = 'all';
  showMetrics(job);
  showLegend();
  showTimeline();
  for (const [id, name] of [['dl-missions', 'missions.zip'], ['dl-plan', 'plan.json'],
                            ['dl-report', 'report.html'], ['dl-scenario', 'scenario.json']]) {
    $(id).href = `/api/jobs/${jobId}/download/${name}`;
  }
  $('dl-missions').title = scenario.geo ? '' : 'needs a map origin: set it in 1. Scenario';
  state.jobGeo = Boolean(scenario.geo);  // the job's own scenario, whatever is edited since
  $('result').hidden = false;
  showBetween();
  draw();
}
$('round').addEventListener('change', draw);

function showMetrics(job) {
  const m = job.plan.metrics, s = job.summary || {};
  const rows = [
    ['W(N)', fmt(m.weighted_coverage, 0)],
    ['covered', `${m.total_coverage} of ${state.scenario.targets.length}`],
    ['new per round', (m.new_per_round || []).join(' ')],
    ['completion round', m.completion_round ?? '–'],
    ['average delay', `${fmt(m.avg_delay_rounds, 2)} rounds, ${fmt(m.avg_delay_s, 0)} s`],
    ['flight time', `${fmt(m.flight_time_s, 0)} s`],
    ['status', `${job.plan.status || s.status || ''} (${job.plan.algorithm || ''})`],
    ['check', s.check || ''],
  ];
  if (s.repaired_w !== undefined) rows.push(['old plan repaired', fmt(s.repaired_w, 0)]);
  if (s.unreachable) {  // as the command line names them
    const ids = (s.unreachable_ids || []).join(', ') + (s.unreachable > (s.unreachable_ids || []).length ? ', …' : '');
    rows.push(['unreachable', `${s.unreachable} targets no drone can reach and return from (${ids})`]);
  }
  if (s.hint) say(s.hint);
  $('metrics').replaceChildren(...rows.map(([k, v]) => el('tr', {}, el('th', {scope: 'row', text: k}), el('td', {text: String(v)}))));
}

function showLegend() {
  const box = $('legend');
  box.replaceChildren();
  state.scenario.drones.forEach((d, k) => {
    const sw = el('span', {class: 'swatch'});
    sw.style.background = colour(k);
    box.append(sw, document.createTextNode(d.id));
  });
}

function showTimeline() {
  const svg = $('timeline');
  const NS = 'http://www.w3.org/2000/svg';
  svg.replaceChildren();
  const drones = state.scenario.drones;
  const end = Math.max(1, ...state.flights.map((f) => f.landing_s));
  const width = 330, left = 46, row = 18;
  svg.setAttribute('width', String(width));
  svg.setAttribute('height', String(drones.length * row + 20));
  drones.forEach((d, k) => {
    const label = document.createElementNS(NS, 'text');
    label.setAttribute('x', '0'); label.setAttribute('y', String(k * row + 13));
    label.setAttribute('font-size', '11');
    label.textContent = d.id.length > 7 ? `${d.id.slice(0, 6)}…` : d.id;
    svg.append(label);
  });
  for (const f of state.flights) {
    const k = drones.findIndex((d) => d.id === f.drone);
    const r = document.createElementNS(NS, 'rect');
    const x0 = left + (width - left) * f.takeoff_s / end, x1 = left + (width - left) * f.landing_s / end;
    r.setAttribute('x', String(x0)); r.setAttribute('y', String(k * row + 3));
    r.setAttribute('width', String(Math.max(1, x1 - x0 - 0.5))); r.setAttribute('height', String(row - 6));
    r.setAttribute('fill', colour(k));
    const title = document.createElementNS(NS, 'title');
    title.textContent = `${f.drone}, round ${f.round}: ${clock(f.takeoff_s)} to ${clock(f.landing_s)}, ${f.targets.length} targets`;
    r.append(title);
    svg.append(r);
  }
  const axis = document.createElementNS(NS, 'text');
  axis.setAttribute('x', String(left)); axis.setAttribute('y', String(drones.length * row + 16));
  axis.setAttribute('font-size', '10');
  axis.textContent = `0 to ${clock(end)} (h:mm or m:ss)`;
  svg.append(axis);
}

// ---------------------------------------------------------------- between rounds
function showBetween() {
  const plan = state.job.plan, fixed = plan.fixed_rounds || 0, N = state.scenario.rounds;
  const after = $('after');
  after.replaceChildren();
  // after rounds fixed+1 .. the last with a flight (bounded by the plan, not by N)
  const last = Math.min(N - 1, Math.max(fixed + 1, ...state.flights.map((f) => f.round)));
  for (let k = fixed + 1; k <= last; k += 1) after.append(el('option', {value: String(k), text: `1 to ${k}`}));
  $('between').hidden = after.children.length === 0;
  showFlown();
  showNewTargets();
}
$('after').addEventListener('change', showFlown);

function showFlown() {
  const box = $('flown');
  box.replaceChildren();
  if (!state.job) return;
  const fixed = state.job.plan.fixed_rounds || 0, k = Number($('after').value || fixed + 1);
  for (const d of state.scenario.drones) {
    const set = el('fieldset', {'data-drone': d.id});
    set.append(el('legend', {text: d.id}));
    const lost = el('input', {type: 'checkbox', 'data-lost': d.id, id: `lost-${cssId(d.id)}`});
    set.append(el('label', {}, lost, document.createTextNode('lost after these rounds')));
    for (const f of state.flights.filter((f) => f.drone === d.id && f.round > fixed && f.round <= k)) {
      const group = el('div', {'data-round': String(f.round)});
      group.append(el('span', {class: 'muted', text: `round ${f.round}: `}));
      for (const t of f.targets) {
        const box2 = el('input', {type: 'checkbox', 'data-target': t});
        box2.checked = true;
        group.append(el('label', {}, box2, document.createTextNode(t)));
      }
      if (!f.targets.length) group.append(el('span', {class: 'muted', text: 'no flight'}));
      set.append(group);
    }
    box.append(set);
  }
}

$('round-logs').addEventListener('change', readLogs);

async function readLogs() {
  // the logs of round k (the last round flown chosen): what they say ticks the boxes
  const files = [...$('round-logs').files];
  if (!state.job || !files.length) return;
  const k = Number($('after').value);
  $('logs-note').textContent = `reading ${files.length} log${files.length > 1 ? 's' : ''}…`;
  try {
    const logs = [];
    for (const file of files) logs.push({name: file.name, data: await base64(file)});
    const doc = await api('POST', `/api/jobs/${state.job.id}/events-from-logs`, {round: k, logs});
    let changed = 0;
    for (const e of doc.events) {
      const set = [...$('flown').querySelectorAll('fieldset')].find((f) => f.dataset.drone === e.drone);
      if (!set) continue;
      if (e.type === 'drone_lost') { set.querySelector('input[data-lost]').checked = true; changed += 1; }
      if (e.type !== 'flown') continue;
      const group = [...set.querySelectorAll('[data-round]')].find((g) => Number(g.dataset.round) === e.round);
      if (!group) continue;
      const seen = new Set(e.inspected);
      for (const box of group.querySelectorAll('input[data-target]')) {
        box.checked = seen.has(box.dataset.target);
        if (!box.checked) changed += 1;
      }
    }
    $('logs-note').textContent = `round ${k} from ${files.length} log${files.length > 1 ? 's' : ''}: ` +
      `${doc.events.filter((e) => e.type === 'flown').length} flights read, ${changed} changes ticked below`;
    // what the logs measured of the wind: offered as the forecast of the rounds left
    state.logWind = doc.measured_wind ? {round: k, ...doc.measured_wind} : null;
    $('logs-wind-box').hidden = !state.logWind || k >= state.scenario.rounds;
    $('logs-wind').checked = false;
    if (state.logWind) {
      $('logs-wind-text').textContent = `Plan the rounds left in the wind ${state.logWind.text}` +
        ($('wind-error').value ? `, with the forecast error of ${$('wind-error').value} m/s` : '');
    }
  } catch (err) {
    $('logs-note').textContent = err.message;
  }
}

async function base64(file) {
  const bytes = new Uint8Array(await file.arrayBuffer());
  let text = '';
  for (let i = 0; i < bytes.length; i += 0x8000) text += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(text);
}

function showNewTargets() {
  const list = $('new-targets');
  list.replaceChildren();
  for (const t of state.newTargets) {
    list.append(el('li', {}, el('span', {text: `new target ${t.id} at ${t.xy[0]}, ${t.xy[1]}`}),
      el('button', {type: 'button', text: 'Remove', 'aria-label': `remove new target ${t.id}`, onclick: () => {
        state.newTargets = state.newTargets.filter((o) => o !== t);
        showNewTargets(); draw();
      }})));
  }
}

function events() {
  const k = Number($('after').value);
  const out = [];
  for (const set of $('flown').querySelectorAll('fieldset')) {
    const drone = set.dataset.drone;
    for (const group of set.querySelectorAll('[data-round]')) {
      const boxes = [...group.querySelectorAll('input[data-target]')];
      if (boxes.some((b) => !b.checked)) {
        out.push({type: 'flown', drone, round: Number(group.dataset.round),
                  inspected: boxes.filter((b) => b.checked).map((b) => b.dataset.target)});
      }
    }
    if (set.querySelector('input[data-lost]').checked) out.push({type: 'drone_lost', drone});
  }
  if (state.newTargets.length) {
    out.push({type: 'targets_added', targets: state.newTargets.map((t) => ({id: t.id, xy: t.xy, hover_s: t.hover_s, value: t.value}))});
  }
  const cancelled = $('cancel-ids').value.split(',').map((v) => v.trim()).filter(Boolean);
  if (cancelled.length) out.push({type: 'targets_cancelled', ids: cancelled});
  const w = state.logWind;
  if ($('logs-wind').checked && w && w.round === k) {
    const error = Number($('wind-error').value || 0);
    const wind = {speed_mps: w.speed_mps, from_deg: w.from_deg};
    if (error > 0) wind.ensemble = errorMembers(w.speed_mps, w.from_deg, error);
    out.push({type: 'wind', wind});
  }
  return {format: 'earlybird.events/1', after_round: k, events: out};
}

$('replan').addEventListener('click', async () => {
  if (!state.job) return;
  say('');
  const body = {events: events(), ...planParams(), stable: $('stable').checked};
  // drawn zones, edited drones or rounds: the replan uses the edited scenario
  if (state.scenarioId === null) body.scenario = state.scenario;
  try {
    const job = await api('POST', `/api/jobs/${state.job.id}/replan`, body);
    $('cancel-ids').value = '';
    follow(job.id);
  } catch (err) { say(err.message); }
});

// ---------------------------------------------------------------- jobs list
async function refreshJobs() {
  try {
    const jobs = await api('GET', '/api/jobs');
    const list = $('jobs');
    list.replaceChildren();
    for (const job of jobs.slice(0, 20)) {
      const w = job.summary ? ` W ${fmt(job.summary.weighted_coverage, 0)}` : '';
      const when = new Date(job.created * 1000).toLocaleTimeString();
      const item = el('li', {}, el('span', {text: `${when} ${job.kind} ${job.params.method}: ${job.status}${w}`}));
      if (job.status === 'done' || job.status === 'cancelled') {
        item.append(el('button', {type: 'button', text: 'Show', 'aria-label': `show job ${job.id}`, onclick: () => showJob(job.id).catch((e) => say(e.message))}));
      } else if (['interrupted', 'failed'].includes(job.status)) {
        item.append(el('button', {type: 'button', text: 'Restart', 'aria-label': `restart job ${job.id}`, onclick: async () => {
          try { await api('POST', `/api/jobs/${job.id}/restart`); follow(job.id); } catch (e) { say(e.message); }
        }}));
      }
      list.append(item);
    }
    if (!jobs.length) list.append(el('li', {class: 'muted', text: 'none yet'}));
  } catch (err) { say(err.message); }
}

// ---------------------------------------------------------------- start
api('GET', '/api/health').then((h) => {
  state.colours = h.colours || state.colours;
  $('server').textContent = `v${h.version}`;
  for (const opt of $('method').options) opt.disabled = !h.solvers.includes(opt.value);
  refreshJobs();
}).catch((err) => say(err.message));

// Downloads go through fetch, so that a refusal (missions without a map
// origin) is shown, not saved as a file; the origin typed in 1. Scenario
// applies to an existing job's downloads too.
async function download(event) {
  event.preventDefault();
  const link = event.currentTarget;
  if (!link.href || link.getAttribute('href') === '#') return;
  const url = new URL(link.href);
  if (state.job && !state.jobGeo && link.id === 'dl-missions') {
    const origin = parseOrigin();
    if (origin === false) return;
    if (!origin) {
      say('missions need a map origin: enter it as "lon, lat" under 1. Scenario, then download again');
      $('origin').focus();
      return;
    }
    url.searchParams.set('origin', origin.join(','));
  }
  try {
    const res = await fetch(url, {credentials: 'same-origin'});
    if (!res.ok) {
      const data = await res.json().catch(() => ({error: `HTTP ${res.status}`}));
      say(`download: ${data.error || res.status}`);
      return;
    }
    const blob = await res.blob();
    const name = (res.headers.get('content-disposition') || '').match(/filename="([^"]+)"/);
    const a = el('a', {href: URL.createObjectURL(blob), download: name ? name[1] : 'download'});
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
    say(`downloaded ${name ? name[1] : ''}`, true);
  } catch (err) { say(`download: ${err.message}`); }
}
for (const id of ['dl-missions', 'dl-plan', 'dl-report', 'dl-scenario']) {
  $(id).addEventListener('click', download);
}
