// The energy model (linear, or fitted to flight logs by the server) and the
// scenario's panel.
import {$, el, fmt, say} from './dom.js';
import {api} from './api.js';
import {base64} from './replan.js';
import {colour, state} from './state.js';
import {draw} from './map.js';
import {edited, landAtHome, placeLanding, showWind} from './edit.js';

// ---------------------------------------------------------------- energy
// The scenario's energy model (formats.md: linear by default, hover_cost and
// distance_cost 1); a fit from flight logs (POST /api/calibrate) replaces it.
for (const id of ['e-hover', 'e-distance']) $(id).addEventListener('change', setLinear);

export function setLinear() {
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

export function showEnergy() {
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

export async function calibrateFromLogs() {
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

export function sig(x) { return Number(x.toPrecision(4)).toString(); }

export function useFit(model) {
  const s = state.scenario, p = state.calibration;
  if (!s || !p || !model) return;
  s.energy = model;
  edited();
  say(`energy model set from the logs (${model.model}): batteries are now read in ${p.units}` +
      (p.battery ? `; the logs state ${fmt(p.battery)} ${p.units}` : '') + ', check them in the Drones table', true);
}
$('use-linear').addEventListener('click', () => useFit(state.calibration && state.calibration.linear));
$('use-rotary').addEventListener('click', () => useFit(state.calibration && state.calibration.rotary_wing));

export function showScenario() {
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
    const lands = el('td', {class: 'nowrap'}, el('span', {text: d.landing ? `${d.landing[0]}, ${d.landing[1]} ` : 'launch point '}),
      el('button', {type: 'button', text: d.landing ? 'Move' : 'Elsewhere', 'aria-label': `place the landing point of ${d.id}`,
                    onclick: () => placeLanding(d)}));
    if (d.landing) {
      lands.append(el('button', {type: 'button', text: 'Home', 'aria-label': `${d.id} lands at its launch point`,
                                 onclick: () => landAtHome(d)}));
    }
    body.append(el('tr', {}, name, el('td', {}, num('battery', '100')), el('td', {}, num('speed_mps', '0.5')), lands));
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
