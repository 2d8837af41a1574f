// Loading a scenario or GeoJSON file, its settings and map origin.
import {$, say} from './dom.js';
import {api} from './api.js';
import {edited, memberKey} from './edit.js';
import {fit} from './map.js';
import {showScenario} from './energy.js';
import {state} from './state.js';

// ---------------------------------------------------------------- loading
export async function loadText(text, fileName) {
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
    if (state.dem) {  // the DEM chosen: the terrain, flown at the height given (or the settings')
      body.dem = state.dem;
      if (!file) body.settings.agl_m = Number($('g-agl').value);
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

$('dem-file').addEventListener('change', async () => {
  const file = $('dem-file').files[0];
  if (!file) { state.dem = null; $('dem-note').textContent = 'Without a DEM the ground is flat.'; return; }
  const bytes = new Uint8Array(await file.arrayBuffer());
  let text = '';
  for (let k = 0; k < bytes.length; k += 0x8000) text += String.fromCharCode(...bytes.subarray(k, k + 0x8000));
  state.dem = {name: file.name, data: btoa(text)};
  $('dem-note').textContent = `${file.name}: the ground of the next GeoJSON loaded`;
  if (state.lastGeo) await loadText(state.lastGeo.text, state.lastGeo.fileName);
});

export function parseOrigin() {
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

export function readFile(file) {
  if (!file) return;
  const reader = new FileReader();
  reader.onload = () => loadText(String(reader.result), file.name);
  reader.onerror = () => say(`${file.name}: could not be read`);
  reader.readAsText(file);
}
$('file').addEventListener('change', (e) => readFile(e.target.files[0]));
export const drop = $('drop');
for (const target of [drop, document.body]) {
  target.addEventListener('dragover', (e) => { e.preventDefault(); drop.classList.add('over'); });
  target.addEventListener('dragleave', () => drop.classList.remove('over'));
  target.addEventListener('drop', (e) => {
    e.preventDefault(); drop.classList.remove('over');
    readFile(e.dataTransfer.files[0]);
  });
}
