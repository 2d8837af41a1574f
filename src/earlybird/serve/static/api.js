// earlybird web planner: the HTTP API client (same origin, the cookie
// carries the token where one is needed). A refusal throws its one-line
// {"error": ...} message.

export async function api(method, path, body) {
  const opts = {method, headers: {}, credentials: 'same-origin'};
  if (body !== undefined) {
    opts.headers['Content-Type'] = 'application/json';
    opts.body = JSON.stringify(body);
  }
  const res = await fetch(path, opts);
  const data = await res.json().catch(() => ({error: `HTTP ${res.status}`}));
  if (!res.ok) throw new Error(data.error || `HTTP ${res.status}`);
  return data;
}
