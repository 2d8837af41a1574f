// earlybird web planner: load, edit, plan, follow, download, replan (the
// entry module: it loads the others, then asks the server what it offers).
// Everything from a scenario or plan (ids, names) is shown with textContent
// or as Leaflet tooltips built from text nodes: never as markup.
import {$, say} from './dom.js';
import {api} from './api.js';
import {refreshJobs} from './jobs.js';
import {state} from './state.js';
import './edit.js';
import './energy.js';
import './load.js';
import './plan.js';
import './replan.js';
import './results.js';

// ---------------------------------------------------------------- start
api('GET', '/api/health').then((h) => {
  state.colours = h.colours || state.colours;
  state.basemap = Boolean(h.basemap);
  $('server').textContent = `v${h.version}`;
  for (const opt of $('method').options) opt.disabled = !h.solvers.includes(opt.value);
  refreshJobs();
}).catch((err) => say(err.message));
