// GET /api/v1/live (server-sent events) read with fetch, so the bearer token goes in the
// Authorization header (EventSource cannot send one). One connection shared by every view,
// opened while someone listens, reconnected with a back-off when it drops.
import { authHeaders } from './api.js';
import { labMode } from './mode.js';

const listeners = new Set();
const stateListeners = new Set();
let controller = null;
let state = 'closed';  // closed | connecting | open | error: <message>
let retryTimer = null;

function setState(s) {
  state = s;
  for (const f of stateListeners) f(s);
}

function dispatch(type, data) {
  for (const f of listeners) {
    try {
      f(type, data);
    } catch (e) {
      console.error('live listener', e);
    }
  }
}

// Splits an event-stream chunk sequence into events: {event, data} per blank-line block.
function parseBlock(block) {
  let type = 'message';
  const data = [];
  for (const line of block.split('\n')) {
    if (line.startsWith(':') || line === '') continue;
    const colon = line.indexOf(':');
    const field = colon < 0 ? line : line.slice(0, colon);
    let value = colon < 0 ? '' : line.slice(colon + 1);
    if (value.startsWith(' ')) value = value.slice(1);
    if (field === 'event') type = value;
    else if (field === 'data') data.push(value);
  }
  if (data.length === 0) return null;
  try {
    return { type, data: JSON.parse(data.join('\n')) };
  } catch {
    return { type, data: data.join('\n') };
  }
}

async function connect(delayMs = 1000) {
  if (labMode()) return;  // the lab has no live stream
  const ctl = new AbortController();
  controller = ctl;
  setState('connecting');
  try {
    const res = await fetch('/api/v1/live', { headers: { Accept: 'text/event-stream', ...authHeaders() }, signal: ctl.signal });
    if (!res.ok) {
      let message = res.statusText;
      try {
        message = (await res.json()).error.message;
      } catch {
        /* not JSON */
      }
      throw new Error(`${res.status} ${message}`);
    }
    setState('open');
    delayMs = 1000;
    const reader = res.body.pipeThrough(new TextDecoderStream()).getReader();
    let buf = '';
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      buf += value.replace(/\r\n?/g, '\n');
      let end;
      while ((end = buf.indexOf('\n\n')) >= 0) {
        const ev = parseBlock(buf.slice(0, end));
        buf = buf.slice(end + 2);
        if (ev) dispatch(ev.type, ev.data);
      }
    }
    throw new Error('the daemon closed the stream');
  } catch (e) {
    if (ctl.signal.aborted) return;
    setState(`error: ${e.message}`);
    if (controller === ctl && listeners.size > 0) {
      retryTimer = setTimeout(() => connect(Math.min(delayMs * 2, 15000)), delayMs);
    }
  }
}

function disconnect() {
  clearTimeout(retryTimer);
  if (controller) controller.abort();
  controller = null;
  setState('closed');
}

// Calls f(type, data) for every live event until the returned function is called.
export function subscribe(f) {
  listeners.add(f);
  if (!controller) connect();
  return () => {
    listeners.delete(f);
    if (listeners.size === 0) disconnect();
  };
}

// Calls f(state) on every connection state change (and now); returns the unsubscribe.
export function onState(f) {
  stateListeners.add(f);
  f(state);
  return () => stateListeners.delete(f);
}

// A new token: reconnect with it.
export function reconnect() {
  if (!controller) return;
  disconnect();
  if (listeners.size > 0) connect();
}
