// A job's results: metrics, rounds on the map, flights, downloads.
import {$, clock, el, fmt, say} from './dom.js';
import {api} from './api.js';
import {colour, state} from './state.js';
import {draw} from './map.js';
import {showBetween} from './replan.js';
import {showScenario} from './energy.js';
import {parseOrigin} from './load.js';

// ---------------------------------------------------------------- results
export async function showJob(jobId) {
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

export function showMetrics(job) {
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

export function showLegend() {
  const box = $('legend');
  box.replaceChildren();
  state.scenario.drones.forEach((d, k) => {
    const sw = el('span', {class: 'swatch'});
    sw.style.background = colour(k);
    box.append(sw, document.createTextNode(d.id));
  });
}

export function showTimeline() {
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

// Downloads go through fetch, so that a refusal (missions without a map
// origin) is shown, not saved as a file; the origin typed in 1. Scenario
// applies to an existing job's downloads too.
export async function download(event) {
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
