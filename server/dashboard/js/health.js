// Health: whether the server answers, its workers and queue, the store's size.
import { api } from './api.js';
import { h, bytes } from './format.js';

export function showHealth(main) {
  const facts = h('div', { class: 'summary', 'aria-live': 'polite' });
  main.append(h('h2', {}, 'Health'), facts);
  async function refresh() {
    const started = performance.now();
    const health = await api('/v1/health');
    const ms = performance.now() - started;
    const busy = Math.min(health.jobs_running, health.workers);
    facts.replaceChildren(h('dl', { class: 'facts', id: 'health-facts' },
      h('dt', {}, 'status'), h('dd', {}, health.status),
      h('dt', {}, 'workers busy'), h('dd', {}, `${busy} of ${health.workers}`),
      h('dt', {}, 'jobs running'), h('dd', {}, `${health.jobs_running} (in this server and any other process on the store)`),
      h('dt', {}, 'queue'), h('dd', {}, `${health.jobs_queued} jobs queued`),
      h('dt', {}, 'store size'), h('dd', {}, bytes(health.store_bytes)),
      h('dt', {}, 'engine'), h('dd', {}, health.engine_version),
      h('dt', {}, 'store schema version'), h('dd', {}, String(health.schema_version)),
      h('dt', {}, 'answered in'), h('dd', {}, `${ms.toFixed(1)} ms`)));
  }
  return { ready: refresh(), refresh, everyMs: 2000 };
}
