// The event stream (WebSocket /api/v1/stream?after=SEQ). Every event carries a database sequence
// number; on reconnect the client asks for everything after the last one it saw, so nothing is
// missed or seen twice. Reconnects with capped exponential backoff.
import { token } from './api.js';

export class EventStream {
  constructor({ topics = [], onEvent, onStatus, after = 0 } = {}) {
    this.topics = topics;
    this.onEvent = onEvent;
    this.onStatus = onStatus;
    this.lastSeq = after;
    this.delay = 500;
    this.closed = false;
    this.connect();
  }

  url() {
    const proto = location.protocol === 'https:' ? 'wss' : 'ws';
    const q = new URLSearchParams({ after: String(this.lastSeq) });
    if (this.topics.length) q.set('topics', this.topics.join(','));
    const t = token();
    if (t) q.set('access_token', t);
    return `${proto}://${location.host}/api/v1/stream?${q}`;
  }

  connect() {
    if (this.closed) return;
    this.onStatus?.('connecting');
    const ws = new WebSocket(this.url());
    this.ws = ws;
    ws.onopen = () => { this.delay = 500; this.onStatus?.('live'); };
    ws.onmessage = (m) => {
      let ev;
      try { ev = JSON.parse(m.data); } catch { return; }
      if (typeof ev.seq === 'number') {
        if (ev.seq <= this.lastSeq) return;  // already seen (never expected, but harmless)
        this.lastSeq = ev.seq;
      }
      this.onEvent?.(ev);
    };
    ws.onclose = () => {
      if (this.ws !== ws) return;
      this.onStatus?.('reconnecting');
      if (this.closed) return;
      setTimeout(() => this.connect(), this.delay);
      this.delay = Math.min(this.delay * 2, 8000);
    };
  }

  // Drops the connection (the stream then reconnects and resumes after lastSeq). For tests and
  // for the "reconnect" button.
  drop() { this.ws?.close(); }

  close() {
    this.closed = true;
    this.ws?.close();
  }
}
