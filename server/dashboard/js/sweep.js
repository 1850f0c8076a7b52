// One sweep: its state (live), its jobs (sortable, filterable), its results plotted
// against a swept axis (a line per value of a second axis, or a heat map over two), and
// the results as CSV.
import { api, ApiError } from './api.js';
import { h, statusBadge, progressBar, duration, when, num, axisLabel, uncertaintyOf, withErrorBar } from './format.js';
import { DataTable } from './table.js';
import { lineChart, heatMap } from './charts.js';
import { cancelSweep } from './sweeps.js';

// The scalars first in the choice of quantity; the first two are asked for with the jobs,
// any other is fetched when chosen. Scalars that are counters, not results, are not offered.
const PREFERRED = ['damping_effect_dB', 'transmissibility_dB', 'bare_transmissibility_dB',
  'rigid_mass_damping_effect_dB', 'dissipative_damping_effect_dB'];
// Asked for with the jobs (each is a lookup per job): the first two and their error bars.
const FIRST = [...PREFERRED.slice(0, 2), 'damping_effect_uncertainty_dB', 'transmissibility_uncertainty_dB'];
const isUncertainty = (name) => name.endsWith('_uncertainty_dB') || name.startsWith('uncertainty.');
const NOT_QUANTITIES = new Set(['steps', 'neighbour_rebuilds', 'closed_form', 'settle.steps', 'settle.performed', 'settle.criterion_met']);
const MAX_LINES = 8;  // more values across than this: the grid is shown as a heat map

// The swept axes, by path; plottable where every job has the parameter.
function axesOf(description, parameters) {
  return (description.axes || []).map((a) => ({ path: a.path, column: a.path, plottable: parameters.includes(a.path) }));
}

function quantitiesOf(names) {
  const results = names.filter((n) => !NOT_QUANTITIES.has(n) && !n.startsWith('effects.') && !isUncertainty(n));
  return [...PREFERRED.filter((c) => results.includes(c)), ...results.filter((c) => !PREFERRED.includes(c)), 'wall_time_s'];
}

// The answer of GET /v1/sweeps/{id}/columns as a row object per job: the job's fields,
// its parameters by path and its scalars by name.
export function rowsOf(answer) {
  const c = answer.columns;
  const rows = new Array(answer.jobs);
  for (let i = 0; i < answer.jobs; i++) {
    rows[i] = {
      id: c.id[i], index: c.index[i], repeat: c.repeat[i], status: c.status[i], attempts: c.attempts[i],
      reused: c.reused_from[i] !== null, reused_from: c.reused_from[i], error: c.error[i], wall_time_s: c.wall_time_s[i],
      warnings: c.warnings ? c.warnings[i] : null,
    };
  }
  for (const { path, values } of answer.parameters) for (let i = 0; i < answer.jobs; i++) rows[i][path] = values[i];
  addScalars(rows, answer.scalars);
  return rows;
}

function addScalars(rows, scalars) {  // rows in the answer's order
  for (const { name, values } of scalars) for (let i = 0; i < rows.length; i++) rows[i][name] = values[i];
}

function distinct(values) {
  return [...new Set(values.filter((v) => v !== null && v !== undefined))].sort((a, b) => a - b);
}

// Mean of y over the rows sharing (series value, x): repeats of a point are averaged.
export function groupMeans(rows, x, y, by) {
  const sums = new Map();
  for (const r of rows) {
    if (r[y] === null || r[y] === undefined || r[x] === null || r[x] === undefined) continue;
    const key = `${by ? r[by] : ''}|${r[x]}`;
    const s = sums.get(key) || { sum: 0, n: 0 };
    s.sum += r[y]; s.n++;
    sums.set(key, s);
  }
  return (seriesValue, xValue) => {
    const s = sums.get(`${by ? seriesValue : ''}|${xValue}`);
    return s ? s.sum / s.n : null;
  };
}

const countsKey = (c) => `${c.succeeded}/${c.failed}/${c.cancelled}/${c.running}/${c.queued}`;

export function showSweep(main, [id]) {
  const state = { sweep: null, jobs: [], parameters: [], names: [], loaded: new Set(), fetchedCounts: '', fetching: null, fetchMs: 0, lastFetch: 0 };
  const choice = { quantity: null, x: null, by: null, view: 'lines', fixed: {} };
  let chart = null;

  const title = h('h2', {}, `Sweep ${id}`);
  const summary = h('div', { class: 'summary', 'aria-live': 'polite' });
  const controls = h('div', { class: 'plot-controls' });
  const figure = h('div', { class: 'chart', id: 'sweep-chart' });
  const caption = h('p', { class: 'chart-note' });
  const jobsTable = new DataTable({
    caption: 'Jobs of this sweep',
    key: (j) => j.id,
    open: (j) => { location.hash = `#/jobs/${j.id}`; },
    statusFilter: true,
    columns: [
      { id: 'id', label: 'job', numeric: true, value: (j) => j.id, render: (j) => h('a', { href: `#/jobs/${j.id}` }, String(j.id)) },
      { id: 'index', label: 'point', numeric: true, value: (j) => j.index },
      { id: 'repeat', label: 'repeat', numeric: true, value: (j) => j.repeat },
      { id: 'status', label: 'status', value: (j) => j.status, render: (j) => statusBadge(j.status) },
      { id: 'effect', label: 'damping effect (dB) ± 2u', numeric: true, value: (j) => j.damping_effect_dB, render: (j) => withErrorBar(j.damping_effect_dB, j.damping_effect_uncertainty_dB, 3, 2) },
      { id: 'wall', label: 'wall time (s)', numeric: true, value: (j) => j.wall_time_s, render: (j) => num(j.wall_time_s, 3) },
      { id: 'attempts', label: 'attempts', numeric: true, value: (j) => j.attempts },
      { id: 'reused', label: 'reused', value: (j) => (j.reused ? `yes, from job ${j.reused_from}` : 'no') },
      { id: 'error', label: 'error', value: (j) => j.error || '', render: (j) => (j.error ? h('span', { class: 'error-text' }, j.error) : '') },
      { id: 'warnings', label: 'warnings', value: (j) => j.warnings || '', render: (j) => (j.warnings ? h('span', { class: 'warning-text', role: 'note' }, `⚠ ${j.warnings}`) : '') },
    ],
  });
  const csvButton = h('button', { type: 'button', onclick: () => downloadCsv() }, 'Download results (CSV)');
  const cancelButton = h('button', { type: 'button', class: 'danger', onclick: () => cancelSweep(state.sweep, refresh) }, 'Cancel sweep');

  main.append(title, summary, h('p', { class: 'actions' }, cancelButton, ' ', csvButton),
    h('section', { 'aria-labelledby': 'plot-title' }, h('h3', { id: 'plot-title' }, 'Results'), controls, figure, caption),
    h('section', { 'aria-labelledby': 'jobs-title' }, h('h3', { id: 'jobs-title' }, 'Jobs'), jobsTable.element));

  async function downloadCsv() {
    const csv = await api(`/v1/results?sweep=${id}&format=csv`, { text: true, accept: 'text/csv' });
    const url = URL.createObjectURL(new Blob([csv], { type: 'text/csv' }));
    const a = h('a', { href: url, download: `sweep-${id}-results.csv` });
    document.body.append(a); a.click(); a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  }

  function renderSummary() {
    const s = state.sweep;
    title.textContent = `Sweep ${s.id}: ${s.name}`;
    const live = s.status === 'queued' || s.status === 'running';
    summary.replaceChildren(h('dl', { class: 'facts' },
      h('dt', {}, 'status'), h('dd', { id: 'sweep-status' }, statusBadge(s.status)),
      h('dt', {}, 'progress'), h('dd', {}, progressBar(s.progress, 'progress of the sweep')),
      h('dt', {}, 'ETA'), h('dd', {}, live ? duration(s.eta_s) : '–'),
      h('dt', {}, 'jobs'), h('dd', {}, `${s.counts.succeeded} succeeded, ${s.counts.failed} failed, ${s.counts.running} running, ${s.counts.queued} queued, ${s.counts.cancelled} cancelled (${s.counts.total} in all)`),
      h('dt', {}, 'created'), h('dd', {}, when(s.created_unix_s))));
    cancelButton.hidden = !live;
  }

  function select(label, key, options, onChange) {
    const sid = `choose-${key}`;
    const element = h('select', { id: sid, onchange: () => { onChange(element.value); draw(); } },
      options.map(([value, text]) => h('option', { value, selected: value === String(choice[key] ?? '') }, text)));
    return h('span', { class: 'control' }, h('label', { for: sid }, label), ' ', element);
  }

  function draw() {
    const rows = state.jobs;
    const axes = axesOf(state.sweep.description, state.parameters).filter((a) => a.plottable);
    const quantities = quantitiesOf(state.names);
    const done = rows.filter((r) => r.status === 'succeeded');
    // A quantity first chosen is fetched, then drawn; the plot shown stays till then.
    if (choice.quantityChosen && quantities.includes(choice.quantity) && !isLoaded(choice.quantity)) {
      const u = uncertaintyOf(choice.quantity);
      loadScalars([choice.quantity, ...(u && state.names.includes(u) ? [u] : [])]).then(draw, showError);
      return;
    }
    if (chart) { chart.dispose(); chart = null; }
    if (!axes.length || !done.length) {
      controls.replaceChildren();
      figure.replaceChildren(h('p', {}, axes.length ? 'No results yet.' : 'This sweep has no axis to plot against (every job is the same point).'));
      figure.dataset.points = '0';
      caption.textContent = '';
      return;
    }
    // The first quantity that differs between the results, unless one was chosen.
    if (!choice.quantityChosen || !quantities.includes(choice.quantity)) {
      const loaded = quantities.filter(isLoaded);
      choice.quantity = loaded.find((q) => distinct(done.map((r) => r[q])).length > 1) || loaded[0];
    }
    if (!axes.some((a) => a.column === choice.x)) choice.x = axes[0].column;
    const others = axes.filter((a) => a.column !== choice.x);
    if (choice.by !== '' && !others.some((a) => a.column === choice.by)) choice.by = others.length ? others[0].column : '';
    if (others.length === 0) choice.view = 'lines';
    // A line per value is legible for a few values; a grid with more is a heat map.
    if (!choice.viewChosen && others.length) {
      const across = choice.by || others[0].column;
      choice.view = distinct(rows.map((r) => r[across])).length > MAX_LINES ? 'heatmap' : 'lines';
    }
    const parts = [
      select('Quantity', 'quantity', quantities.map((q) => [q, axisLabel(q)]), (v) => { choice.quantity = v; choice.quantityChosen = true; }),
      select('Against', 'x', axes.map((a) => [a.column, axisLabel(a.column)]), (v) => { choice.x = v; }),
    ];
    if (others.length) {
      parts.push(select(choice.view === 'heatmap' ? 'Up the side' : 'A line per', 'by', [...(choice.view === 'heatmap' ? [] : [['', 'none (all together)']]), ...others.map((a) => [a.column, axisLabel(a.column)])], (v) => { choice.by = v; }));
      parts.push(select('View', 'view', [['lines', 'lines'], ['heatmap', 'heat map']], (v) => { choice.view = v; choice.viewChosen = true; if (v === 'heatmap' && !choice.by) choice.by = others[0].column; }));
    }
    // Axes neither along nor across are held at one value each.
    let shown = done;
    for (const a of others.filter((o) => o.column !== choice.by)) {
      const values = distinct(rows.map((r) => r[a.column]));
      if (!values.includes(choice.fixed[a.column])) choice.fixed[a.column] = values[0];
      const sid = `fix-${a.column}`;
      const element = h('select', { id: sid, onchange: () => { choice.fixed[a.column] = Number(element.value); draw(); } },
        values.map((v) => h('option', { value: String(v), selected: v === choice.fixed[a.column] }, num(v))));
      parts.push(h('span', { class: 'control' }, h('label', { for: sid }, `at ${axisLabel(a.column)}`), ' ', element));
      shown = shown.filter((r) => r[a.column] === choice.fixed[a.column]);
    }
    controls.replaceChildren(...parts);

    const x = choice.x, y = choice.quantity, by = choice.by || null;
    const mean = groupMeans(shown, x, y, by);
    // Error bars of +-2u where the quantity has an uncertainty (the mean u of a point's repeats).
    const uName = uncertaintyOf(y);
    const meanU = uName && isLoaded(uName) ? groupMeans(shown, x, uName, by) : null;
    const errors = (b) => (meanU ? xs.map((v) => { const u = meanU(b, v); return u === null ? null : 2 * u; }) : undefined);
    const xs = distinct(rows.map((r) => r[x]));
    const bys = by ? distinct(rows.map((r) => r[by])) : [null];
    if (choice.view === 'heatmap' && by) {
      chart = heatMap(figure, { xName: x, yName: by, zName: y, xs, ys: bys, values: bys.map((b) => xs.map((v) => mean(b, v))) });
    } else {
      chart = lineChart(figure, {
        xName: x, yName: y, xs,
        series: bys.map((b) => ({ label: by ? `${axisLabel(by)} = ${num(b)}` : axisLabel(y), values: xs.map((v) => mean(b, v)), errors: errors(b) })),
      });
    }
    const repeats = Math.max(...state.jobs.map((j) => j.repeat + 1), 1);
    caption.textContent = `${figure.dataset.points} points from ${done.length} succeeded jobs of ${rows.length}` +
      (repeats > 1 ? `; each point is the mean of its ${repeats} repeats` : '') +
      (meanU && choice.view !== 'heatmap' ? '; the bars are ±2u, the error bar of each result (docs/results.md "The error bar")' : '') +
      (done.some((r) => r.warnings) ? `; ${done.filter((r) => r.warnings).length} result(s) carry a warning (see the jobs table)` : '') + '.';
  }

  const isLoaded = (name) => name === 'wall_time_s' || state.loaded.has(name);
  const showError = (e) => { figure.replaceChildren(h('p', { class: 'error-text' }, `The results could not be fetched: ${e.message}`)); };

  // The jobs, their parameters and the preferred scalars in one compact, column-wise
  // answer (GET /v1/sweeps/{id}/columns); a sweep whose results lack those scalars (a
  // scene that is not a damper) is asked again for its first scalar. Fetched again when
  // the counts have moved, at most every few fetch times, so that a large sweep does not
  // keep the server busy.
  const columnsPath = (names) => `/v1/sweeps/${id}/columns${names.length ? `?scalars=${names.map(encodeURIComponent).join(',')}` : ''}`;
  async function fetchColumns(names = [...new Set([...FIRST, ...state.loaded])]) {
    try {
      return { answer: await api(columnsPath(names)), names };
    } catch (e) {
      if (!(e instanceof ApiError) || e.status !== 400 || !names.length) throw e;
      const bare = await api(columnsPath([]));
      const first = quantitiesOf(bare.scalar_names).filter((n) => n !== 'wall_time_s').slice(0, 1);
      return { answer: first.length ? await api(columnsPath(first)) : bare, names: first };
    }
  }

  async function loadScalars(names) {
    const answer = await api(columnsPath(names));
    const row = new Map(state.jobs.map((r) => [r.id, r]));
    for (const { name, values } of answer.scalars) {
      answer.columns.id.forEach((jobId, i) => { const r = row.get(jobId); if (r) r[name] = values[i]; });
      state.loaded.add(name);
    }
  }

  async function fetchData(request = fetchColumns()) {
    const started = performance.now();
    const { answer, names } = await request;
    const fetched = performance.now();
    state.jobs = rowsOf(answer);
    state.parameters = answer.parameters.map((p) => p.path);
    state.names = answer.scalar_names;
    state.loaded = new Set(answer.scalars.map((c) => c.name).filter((n) => names.includes(n)));
    const parsed = performance.now();
    jobsTable.setRows(state.jobs);
    const listed = performance.now();
    draw();
    // Where the first drawing's time goes (the benchmark prints it).
    window.dashboardTimings = { columns_fetch_ms: fetched - started, rows_ms: parsed - fetched, table_ms: listed - parsed, plot_ms: performance.now() - listed };
    state.lastFetch = performance.now();
    state.fetchMs = state.lastFetch - started;
  }

  async function refresh() {
    // The first time, the columns are asked for beside the sweep's state, not after it.
    const first = state.sweep === null;
    const request = first ? fetchColumns() : null;
    if (request) request.catch(() => {});  // its error is met below, or with the state's
    state.sweep = await api(`/v1/sweeps/${id}`);
    if (first) {
      renderSummary();
      // Columns asked for beside a live sweep's state may predate its counts: the next
      // look fetches them again. A finished sweep's are final.
      const c = state.sweep.counts;
      state.fetchedCounts = c.queued + c.running === 0 ? countsKey(c) : '';
      await fetchData(request);
      return;
    }
    renderSummary();
    const c = state.sweep.counts;
    const counts = countsKey(c);
    const due = performance.now() - state.lastFetch > Math.max(1000, 5 * state.fetchMs);
    const finished = c.queued + c.running === 0;
    if (counts !== state.fetchedCounts && (due || finished)) {
      state.fetchedCounts = counts;
      await fetchData();
    }
  }

  return { ready: refresh(), refresh, everyMs: 1000, dispose: () => chart && chart.dispose() };
}
