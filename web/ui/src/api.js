// The daemon's API (docs/api.md): fetch with the bearer token, JSON in and out, errors as
// ApiError carrying the status, code, message and the field the daemon named. In lab mode
// (mode.js) only GET goes out: the lab is read-only, and the page sends it nothing that changes.
import { labMode } from './mode.js';

const TOKEN_KEY = 'fogrig.token';

export function token() {
  return sessionStorage.getItem(TOKEN_KEY) || '';
}

export function setToken(value) {
  if (value) sessionStorage.setItem(TOKEN_KEY, value);
  else sessionStorage.removeItem(TOKEN_KEY);
}

export function authHeaders() {
  const t = token();
  return t ? { Authorization: `Bearer ${t}` } : {};
}

export class ApiError extends Error {
  constructor(status, code, message, field) {
    super(message);
    this.status = status;
    this.code = code;
    this.field = field || null;
  }

  // One readable line: what went wrong, the field, and what to do about it.
  describe() {
    let text = `${this.status} ${this.code}: ${this.message}`;
    if (this.field) text += ` (field ${this.field})`;
    if (this.status === 401) text += ' — enter a valid token above';
    else if (this.status === 403) text += ' — enter the operator token above';
    else if (this.status === 429) text += ' — too many wrong tokens; wait and try again';
    return text;
  }
}

// api('/api/v1/runs') -> parsed JSON; api(path, {method: 'POST', body: {...}}).
export async function api(path, { method = 'GET', body, signal } = {}) {
  if (labMode() && method !== 'GET') throw new ApiError(0, 'read_only', `the lab page is read-only: ${method} ${path} not sent`);
  const headers = { Accept: 'application/json', ...authHeaders() };
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  let res;
  try {
    res = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body), signal });
  } catch (e) {
    if (e.name === 'AbortError') throw e;
    throw new ApiError(0, 'unreachable', `the daemon is not reachable (${e.message})`);
  }
  const text = await res.text();
  let data = null;
  try {
    data = text ? JSON.parse(text) : null;
  } catch {
    data = null;
  }
  if (!res.ok) {
    const err = data && data.error ? data.error : {};
    throw new ApiError(res.status, err.code || 'error', err.message || text || res.statusText, err.field);
  }
  return data;
}

// Opens an API document (report.html, .json, .csv) in a new tab. With a token it is fetched with
// the Authorization header and shown from a blob (a plain link cannot send the header).
export async function openDocument(path, filename) {
  if (!token()) {
    window.open(path, '_blank', 'noopener');
    return;
  }
  const res = await fetch(path, { headers: authHeaders() });
  if (!res.ok) {
    let err = {};
    try {
      err = (await res.json()).error || {};
    } catch {
      err = {};
    }
    throw new ApiError(res.status, err.code || 'error', err.message || res.statusText, err.field);
  }
  const url = URL.createObjectURL(await res.blob());
  if (filename) {
    const a = document.createElement('a');
    a.href = url;
    a.download = filename;
    a.click();
  } else {
    window.open(url, '_blank', 'noopener');
  }
  setTimeout(() => URL.revokeObjectURL(url), 60000);
}
