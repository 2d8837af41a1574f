// Planning: sending a job and following its progress.
import {$, fmt, say} from './dom.js';
import {api} from './api.js';
import {refreshJobs} from './jobs.js';
import {showJob} from './results.js';
import {state} from './state.js';

// ---------------------------------------------------------------- planning
export async function ensureScenario() {
  if (state.scenarioId) return state.scenarioId;
  const out = await api('POST', '/api/scenarios', {scenario: state.scenario});
  state.scenario = out.scenario;
  state.scenarioId = out.id;
  return out.id;
}

export function planParams() {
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

export function follow(jobId) {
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
