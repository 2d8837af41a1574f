// Between rounds: the events of a round (typed or from the logs) and the replan.
import {$, cssId, el, say} from './dom.js';
import {api} from './api.js';
import {draw} from './map.js';
import {follow, planParams} from './plan.js';
import {state} from './state.js';

// ---------------------------------------------------------------- between rounds
export function showBetween() {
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

export function showFlown() {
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

export async function readLogs() {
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

export async function base64(file) {
  const bytes = new Uint8Array(await file.arrayBuffer());
  let text = '';
  for (let i = 0; i < bytes.length; i += 0x8000) text += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(text);
}

export function showNewTargets() {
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

export async function events() {
  // (async: a forecast error's members for the measured wind come from the server)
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
    if (error > 0) {
      wind.ensemble = (await api('POST', '/api/wind/spread',
        {speed_mps: w.speed_mps, from_deg: w.from_deg, error_mps: error})).members;
    }
    out.push({type: 'wind', wind});
  }
  return {format: 'earlybird.events/1', after_round: k, events: out};
}

$('replan').addEventListener('click', async () => {
  if (!state.job) return;
  say('');
  let body;
  try {
    body = {events: await events(), ...planParams(), stable: $('stable').checked};
  } catch (err) { say(err.message); return; }
  // drawn zones, edited drones or rounds: the replan uses the edited scenario
  if (state.scenarioId === null) body.scenario = state.scenario;
  try {
    const job = await api('POST', `/api/jobs/${state.job.id}/replan`, body);
    $('cancel-ids').value = '';
    follow(job.id);
  } catch (err) { say(err.message); }
});
