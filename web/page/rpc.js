// JSON-RPC 2.0 over the dashboard's WebSocket (/ws): the same messages as thermoformd's socket.
// Reconnects by itself with a growing delay; "web.daemon" notices say whether the daemon is reachable.
export class Rpc {
  constructor(onNotification, onLink) {
    this.onNotification = onNotification;
    this.onLink = onLink;
    this.pending = new Map();
    this.nextId = 1;
    this.delayMs = 250;
    this.connect();
  }

  connect() {
    const scheme = location.protocol === 'https:' ? 'wss:' : 'ws:';
    const ws = new WebSocket(`${scheme}//${location.host}/ws`);
    this.ws = ws;
    ws.onmessage = (event) => this.receive(JSON.parse(event.data));
    ws.onclose = () => {
      for (const { reject } of this.pending.values()) reject(new Error('connection lost'));
      this.pending.clear();
      this.onLink(false, 'dashboard connection lost: reconnecting');
      setTimeout(() => this.connect(), this.delayMs);
      this.delayMs = Math.min(this.delayMs * 2, 5000);
    };
  }

  receive(message) {
    if (message.method === 'web.daemon') {
      if (message.params.connected) this.delayMs = 250;
      this.onLink(message.params.connected, message.params.message || '');
      return;
    }
    if (message.method) {
      this.onNotification(message.method, message.params);
      return;
    }
    const waiter = this.pending.get(message.id);
    if (!waiter) return;
    this.pending.delete(message.id);
    if (message.error) waiter.reject(Object.assign(new Error(message.error.message), { code: message.error.code }));
    else waiter.resolve(message.result);
  }

  call(method, params = {}) {
    const id = this.nextId++;
    return new Promise((resolve, reject) => {
      if (!this.ws || this.ws.readyState !== WebSocket.OPEN) {
        reject(new Error('not connected to the dashboard'));
        return;
      }
      this.pending.set(id, { resolve, reject });
      this.ws.send(JSON.stringify({ jsonrpc: '2.0', id, method, params }));
    });
  }
}
