// Sweeps: every sweep with its live status, progress and ETA; cancel; submit a new one
// in a JSON editor that marks the schema's errors on the offending lines.
import { api, allPages, ApiError } from './api.js';
import { h, statusBadge, progressBar, duration, when } from './format.js';
import { DataTable } from './table.js';
import { JsonEditor } from './editor.js';

const EXAMPLE = {
  name: 'mass-scan',
  scene: {
    kind: 'damper',
    excitation: { frequency_Hz: 230, acceleration_m_s2: 1.0 },
    granules: { diameter_m: 0.006, restitution: 0.04, count: 40 },
    numerics: { duration_s: 0.05, settle_max_s: 0.02, steady_state_cycles: 2 },
  },
  axes: [{ path: 'granules.count', values: [0, 40, 80] }],
};

function isLive(sweep) { return sweep.status === 'queued' || sweep.status === 'running'; }

export async function cancelSweep(sweep, onDone) {
  if (!window.confirm(`Cancel sweep ${sweep.id} (${sweep.name})? Its queued and running jobs stop; finished ones are kept.`)) return;
  try {
    await api(`/v1/sweeps/${sweep.id}/cancel`, { method: 'POST' });
  } catch (error) {
    if (!(error instanceof ApiError && error.status === 409)) throw error;  // it finished meanwhile
  }
  await onDone();
}

export function showSweeps(main) {
  const table = new DataTable({
    caption: 'Sweeps, newest first',
    key: (s) => s.id,
    open: (s) => { location.hash = `#/sweeps/${s.id}`; },
    statusFilter: true,
    initialSort: { id: 'id', descending: true },
    columns: [
      { id: 'id', label: 'id', numeric: true, value: (s) => s.id, render: (s) => h('a', { href: `#/sweeps/${s.id}` }, String(s.id)) },
      { id: 'name', label: 'name', value: (s) => s.name, render: (s) => h('a', { href: `#/sweeps/${s.id}` }, s.name) },
      { id: 'status', label: 'status', value: (s) => s.status, render: (s) => statusBadge(s.status) },
      { id: 'progress', label: 'progress', numeric: true, value: (s) => s.progress, render: (s) => progressBar(s.progress, `progress of sweep ${s.id}`) },
      { id: 'eta', label: 'ETA', numeric: true, value: (s) => s.eta_s, render: (s) => (isLive(s) ? duration(s.eta_s) : '–') },
      { id: 'done', label: 'done / failed / total', numeric: true, value: (s) => s.counts.succeeded, render: (s) => `${s.counts.succeeded} / ${s.counts.failed} / ${s.counts.total}` },
      { id: 'created', label: 'created', value: (s) => s.created_unix_s, render: (s) => when(s.created_unix_s) },
      { id: 'action', label: 'action', value: () => '', render: (s) => (isLive(s)
        ? h('button', { type: 'button', class: 'danger', 'aria-label': `cancel sweep ${s.id}`, onclick: () => cancelSweep(s, refresh) }, 'Cancel')
        : '') },
    ],
  });

  const editor = new JsonEditor({ id: 'sweep-editor', label: 'Sweep description (schemas/sweep.schema.json; the scene inline)', value: JSON.stringify(EXAMPLE, null, 2) });
  const outcome = h('p', { class: 'outcome', role: 'status', 'aria-live': 'polite' });
  const submit = async (event) => {
    event.preventDefault();
    editor.clearErrors();
    outcome.textContent = 'Submitting…';
    try {
      JSON.parse(editor.text);
    } catch (error) {
      outcome.textContent = 'The text is not JSON.';
      editor.showErrors([{ pointer: '', detail: `not JSON: ${error.message}` }]);
      return;
    }
    try {
      const sweep = await api('/v1/sweeps', { method: 'POST', body: editor.text });
      outcome.replaceChildren('Queued ', h('a', { href: `#/sweeps/${sweep.id}` }, `sweep ${sweep.id} (${sweep.name})`), ` with ${sweep.counts.total} jobs.`);
      await refresh();
    } catch (error) {
      if (!(error instanceof ApiError)) { outcome.textContent = `The server did not answer: ${error.message}`; return; }
      outcome.textContent = `${error.problem.title} (${error.status}): the errors are marked in the text.`;
      editor.showErrors(error.fieldErrors.length ? error.fieldErrors : [{ pointer: '', detail: error.message }]);
    }
  };

  main.append(
    h('h2', {}, 'Sweeps'),
    table.element,
    h('details', { class: 'submit', open: true },
      h('summary', {}, 'Submit a sweep'),
      h('form', { onsubmit: submit, novalidate: true },
        editor.element,
        h('p', { class: 'actions' }, h('button', { type: 'submit', id: 'submit-sweep' }, 'Submit sweep')),
        outcome)),
  );

  async function refresh() {
    table.setRows(await allPages('/v1/sweeps', 'sweeps'));
  }
  return { ready: refresh(), refresh, everyMs: 1000 };
}
