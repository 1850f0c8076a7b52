// One sweep: its state (live), its jobs (sortable, filterable), its results plotted
// against a swept axis (a line per value of a second axis, or a heat map over two), and
// the results as CSV.
import { api, allPages } from './api.js';
import { h, statusBadge, progressBar, duration, when, num, axisLabel } from './format.js';
import { DataTable } from './table.js';
import { lineChart, heatMap } from './charts.js';
import { cancelSweep } from './sweeps.js';

// Columns of results_view that are not results: identity and the scene's parameters end
// at numerics_seed (results/schema.cpp); what follows it is a result.
const NOT_QUANTITIES = new Set(['job_id', 'sweep_id', 'status', 'reused', 'steps']);
const PREFERRED = ['damping_effect_dB', 'transmissibility_dB', 'bare_transmissibility_dB'];
const MAX_LINES = 8;  // more values across than this: the grid is shown as a heat map

// The swept axes as results columns: "granules.count" is the column granules_count.
function axesOf(description, columns) {
  return (description.axes || []).map((a) => ({ path: a.path, column: a.path.replace(/\./g, '_') }))
    .map((a) => ({ ...a, plottable: columns.includes(a.column) }));
}

function quantitiesOf(columns) {
  const seed = columns.indexOf('numerics_seed');
  const results = columns.slice(seed + 1).filter((c) => !NOT_QUANTITIES.has(c));
  return [...PREFERRED.filter((c) => results.includes(c)), ...results.filter((c) => !PREFERRED.includes(c))];
}

// The server's results CSV (sweeper::to_csv: a header, then a row per job; an empty
// cell is a missing value) as {columns, rows}, numbers as numbers.
export function parseCsv(text) {
  const lines = text.split('\n');
  if (lines.length && lines[lines.length - 1] === '') lines.pop();
  const split = (line) => (line.includes('"') ? splitQuoted(line) : line.split(','));
  const columns = lines.length ? split(lines[0].replace(/\r$/, '')) : [];
  const rows = new Array(Math.max(0, lines.length - 1));
  for (let i = 1; i < lines.length; i++) {
    const cells = split(lines[i].replace(/\r$/, ''));
    const row = {};
    for (let k = 0; k < columns.length; k++) {
      const v = cells[k];
      if (v === undefined || v === '') row[columns[k]] = null;
      else {
        const x = Number(v);
        row[columns[k]] = Number.isNaN(x) ? v : x;
      }
    }
    rows[i - 1] = row;
  }
  return { columns, rows };
}

// One CSV line with quoted cells ("a ""b"", c" is one cell).
function splitQuoted(line) {
  const cells = [];
  let cell = '', quoted = false;
  for (let i = 0; i < line.length; i++) {
    const c = line[i];
    if (quoted) {
      if (c === '"' && line[i + 1] === '"') { cell += '"'; i++; } else if (c === '"') quoted = false; else cell += c;
    } else if (c === '"') quoted = true;
    else if (c === ',') { cells.push(cell); cell = ''; } else cell += c;
  }
  cells.push(cell);
  return cells;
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
  const state = { sweep: null, jobs: [], results: { columns: [], rows: [] }, details: null, fetchedCounts: '', fetchMs: 0, lastFetch: 0 };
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
      { id: 'wall', label: 'wall time (s)', numeric: true, value: (j) => j.wall_time_s, render: (j) => num(j.wall_time_s, 3) },
      { id: 'attempts', label: 'attempts', numeric: true, value: (j) => j.attempts },
      { id: 'reused', label: 'reused', value: (j) => (j.reused ? `yes, from job ${j.reused_from}` : 'no') },
      { id: 'error', label: 'error', value: (j) => j.error || '', render: (j) => (j.error ? h('span', { class: 'error-text' }, j.error) : '') },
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
    const { columns, rows } = state.results;
    const axes = axesOf(state.sweep.description, columns).filter((a) => a.plottable);
    const quantities = quantitiesOf(columns);
    const done = rows.filter((r) => r.status === 'succeeded');
    if (chart) { chart.dispose(); chart = null; }
    if (!axes.length || !quantities.length) {
      controls.replaceChildren();
      figure.replaceChildren(h('p', {}, axes.length ? 'No results yet.' : 'This sweep has no axis to plot against (every job is the same point).'));
      figure.dataset.points = '0';
      caption.textContent = '';
      return;
    }
    // The first quantity that differs between the results, unless one was chosen.
    if (!choice.quantityChosen || !quantities.includes(choice.quantity)) {
      choice.quantity = quantities.find((q) => distinct(done.map((r) => r[q])).length > 1) || quantities[0];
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
    const xs = distinct(rows.map((r) => r[x]));
    const bys = by ? distinct(rows.map((r) => r[by])) : [null];
    if (choice.view === 'heatmap' && by) {
      chart = heatMap(figure, { xName: x, yName: by, zName: y, xs, ys: bys, values: bys.map((b) => xs.map((v) => mean(b, v))) });
    } else {
      chart = lineChart(figure, {
        xName: x, yName: y, xs,
        series: bys.map((b) => ({ label: by ? `${axisLabel(by)} = ${num(b)}` : axisLabel(y), values: xs.map((v) => mean(b, v)) })),
      });
    }
    const repeats = Math.max(...state.jobs.map((j) => j.repeat + 1), 1);
    caption.textContent = `${figure.dataset.points} points from ${done.length} succeeded jobs of ${rows.length}` +
      (repeats > 1 ? `; each point is the mean of its ${repeats} repeats` : '') + '.';
  }

  // The results (as CSV: a fifth of the JSON's bytes, and faster to make) fill the plot
  // and the jobs table at once; the jobs listing, ten requests for 10,000 jobs, then adds
  // each job's attempts, point, repeat and error. Both are fetched again when the counts
  // have moved, at most every few fetch times, so that a large sweep does not keep the
  // server busy.
  const fetchCsv = () => api(`/v1/results?sweep=${id}&format=csv`, { text: true, accept: 'text/csv' });

  async function fetchData(csvRequest = fetchCsv()) {
    const started = performance.now();
    const csv = await csvRequest;
    const fetched = performance.now();
    const results = parseCsv(csv);
    const parsed = performance.now();
    state.results = results;
    const known = new Map(state.jobs.map((j) => [j.id, j]));
    state.jobs = results.rows.map((r) => ({
      ...(known.get(r.job_id) || { index: null, repeat: null, attempts: null, error: null }),
      id: r.job_id, status: r.status, reused: r.reused === 1, wall_time_s: r.wall_time_s,
    }));
    jobsTable.setRows(state.jobs);
    const listed = performance.now();
    draw();
    // Where the first drawing's time goes (the benchmark prints it).
    window.dashboardTimings = { results_fetch_ms: fetched - started, csv_parse_ms: parsed - fetched, table_ms: listed - parsed, plot_ms: performance.now() - listed };
    state.details = fetchDetails(results).then(() => {
      state.fetchMs = performance.now() - started;
      window.dashboardDetails = { sweep: id, since_navigation_ms: performance.now() };
    });
    state.lastFetch = performance.now();
    state.fetchMs = state.lastFetch - started;
  }

  async function fetchDetails(results) {
    const jobs = await allPages(`/v1/jobs?sweep=${id}`, 'jobs');
    if (state.results !== results) return;  // a newer fetch is under way
    const wall = new Map(results.rows.map((r) => [r.job_id, r.wall_time_s]));
    for (const j of jobs) j.wall_time_s = wall.get(j.id) ?? null;
    state.jobs = jobs;
    jobsTable.setRows(jobs);
    if (jobs.some((j) => j.repeat > 0)) draw();  // the caption names the repeats averaged
  }

  async function refresh() {
    // The first time, the results are asked for beside the sweep's state, not after it.
    const first = state.sweep === null;
    const csvRequest = first ? fetchCsv() : null;
    if (csvRequest) csvRequest.catch(() => {});  // its error is met below, or with the state's
    state.sweep = await api(`/v1/sweeps/${id}`);
    if (first) {
      renderSummary();
      // Results asked for beside a live sweep's state may predate its counts: the next
      // look fetches them again. A finished sweep's are final.
      const c = state.sweep.counts;
      state.fetchedCounts = c.queued + c.running === 0 ? countsKey(c) : '';
      await fetchData(csvRequest);
      return;
    }
    renderSummary();
    const c = state.sweep.counts;
    const counts = countsKey(c);
    if (state.details) await state.details;  // one fetch at a time
    const due = performance.now() - state.lastFetch > Math.max(1000, 5 * state.fetchMs);
    const finished = c.queued + c.running === 0;
    if (counts !== state.fetchedCounts && (due || finished)) {
      state.fetchedCounts = counts;
      await fetchData();
    }
  }

  return { ready: refresh(), refresh, everyMs: 1000, dispose: () => chart && chart.dispose() };
}
