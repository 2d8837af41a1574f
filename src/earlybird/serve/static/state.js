// earlybird web planner: what the page holds, shared by its modules.

export const state = {
  scenario: null,      // the earlybird.scenario/1 document being edited
  scenarioId: null,    // its stored id once sent (null after an edit)
  job: null,           // the job shown (with its plan)
  flights: [],         // that job's flights (from /api/jobs/{id}/flights)
  tool: 'pan',
  shape: [],           // points of the polygon being drawn, [x, y]
  landingFor: null,    // the launch point whose landing point the next click places
  newTargets: [],      // targets added since the shown plan (for a replan)
  calibration: null,   // the last energy profile fitted from flight logs
  settingsFile: null,  // the GeoJSON settings file chosen: {name, toml} or {name, json}
  lastGeo: null,       // the last GeoJSON loaded ({text, fileName}), loaded again with new settings
  dem: null,           // the DEM chosen for GeoJSON input ({name, data: base64})
  basemap: false,      // whether the server draws a basemap (serve --basemap)
  logWind: null,       // the wind the last round's logs measured ({round, speed_mps, from_deg, ...})
  errorMembers: new Set(),  // the ensemble members the forecast error input made (memberKey)
  windTicket: 0,  // the latest wind edit: an earlier one whose members come back later is dropped
  colours: ['#1f77b4'],
  events: null,        // the EventSource following a job
  following: null,     // the id of the job it follows
  started: 0,          // when that job was asked for (performance.now())
};
window.state = state;  // for the console (and the browser tests)

export function colour(droneIndex) { return state.colours[droneIndex % state.colours.length]; }
