// Talking to the job service: JSON requests, field errors, and a job's websocket frames.

export class ApiError extends Error {
  /** @param {number} status @param {any} detail */
  constructor(status, detail) {
    super(typeof detail === "string" ? detail : JSON.stringify(detail));
    this.status = status;
    this.detail = detail;
  }

  /** Field errors as {dottedField: message}; the rest under "" (the form shows them on top). */
  fieldErrors() {
    const out = {};
    const list = Array.isArray(this.detail) ? this.detail : [{ loc: [], msg: String(this.detail) }];
    for (const e of list) {
      const loc = (e.loc || []).filter((p) => p !== "body");
      const field = loc[0] === "overrides" || loc[0] === "config" ? String(loc.slice(1).join(".")) : "";
      const key = field.replace(/\[\d+\]$/, "");
      out[key] = out[key] ? `${out[key]}; ${e.msg}` : e.msg;
    }
    return out;
  }
}

const TOKEN_COOKIE = "uuv_token"; // read by the server's AccessGuard (app/api/security.py)

/** Ask once for the server's API token and keep it in a same-site cookie, which images, downloads
 * and websockets then carry too. Returns false if the user gave none. */
function askForToken() {
  const token = window.prompt("This server needs its API token (uuv serve --api-token):");
  if (!token) return false;
  document.cookie = `${TOKEN_COOKIE}=${encodeURIComponent(token)}; path=/; SameSite=Strict`;
  return true;
}

/** @param {string} path @param {RequestInit & {json?: any}} [options] */
export async function api(path, options = {}) {
  const init = { ...options, headers: { Accept: "application/json", ...(options.headers || {}) } };
  if (options.json !== undefined) {
    init.body = JSON.stringify(options.json);
    init.headers["Content-Type"] = "application/json";
  }
  let response = await fetch(path, init);
  if (response.status === 401 && askForToken()) response = await fetch(path, init);
  const text = await response.text();
  const body = text ? JSON.parse(text) : null;
  if (!response.ok) throw new ApiError(response.status, body ? body.detail : response.statusText);
  return body;
}

/** Follow a job's frames: onFrame(frame) for each, onFinal(message) once; returns a closer. */
export function streamJob(jobId, { onFrame, onFinal, rate = 20, replay = 800 }) {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const ws = new WebSocket(`${scheme}://${location.host}/ws/jobs/${jobId}?rate=${rate}&replay=${replay}`);
  ws.onmessage = (event) => {
    const message = JSON.parse(event.data);
    if (message.type === "frame") onFrame(message);
    else if (message.type === "final") onFinal(message);
  };
  return () => ws.close();
}

let health = null;
const healthOnce = () => (health = health || api("/api/health"));

/** The job statuses as the server declares them: {all: [...], ended: [...]} (GET /api/health). */
export function jobStatuses() {
  return healthOnce().then((h) => h.statuses);
}

/** What each event kind means, in words, as the server declares it: {kind: words} (GET /api/health). */
export function eventMeanings() {
  return healthOnce().then((h) => h.events);
}

/** The URL of the 3D scene (null if the scene is not running): a job's replay with ``{job: id}``,
 * a comparison's side-by-side replay with ``{comparison: id}``. */
export async function sceneUrl(jobId, { comparison } = {}) {
  const scene = await api("/api/scene");
  if (!scene.enabled) return null;
  const base = `${location.protocol}//${location.hostname}:${scene.port}/`;
  if (comparison) return `${base}?comparison=${comparison}`;
  return jobId ? `${base}?job=${jobId}` : base;
}
