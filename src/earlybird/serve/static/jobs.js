// The jobs list.
import {$, el, fmt, say} from './dom.js';
import {api} from './api.js';
import {follow} from './plan.js';
import {showJob} from './results.js';

// ---------------------------------------------------------------- jobs list
export async function refreshJobs() {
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
