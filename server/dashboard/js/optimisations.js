// Optimisations: the list (live), and one optimisation: its objective per evaluation with
// its error bar (± 2u) and the best so far, its designs in the plane of two variables, the
// best design against the base scene, the optimum set (the designs within the noise of the
// best; docs/optimise.md "Noise and fidelity"), and cancel.
import { api, allPages, ApiError } from './api.js';
import { h, statusBadge, num, when, axisLabel, withErrorBar } from './format.js';
import { DataTable } from './table.js';
import { lineChart, parallelCoordinates } from './charts.js';

const isLive = (o) => o.status === 'queued' || o.status === 'running';

async function cancelOptimisation(o, onDone) {
  if (!window.confirm(`Cancel optimisation ${o.id} (${o.name})? Its history is kept.`)) return;
  try {
    await api(`/v1/optimisations/${o.id}/cancel`, { method: 'POST' });
  } catch (error) {
    if (!(error instanceof ApiError && error.status === 409)) throw error;
  }
  await onDone();
}

export function showOptimisations(main) {
  const table = new DataTable({
    caption: 'Optimisations, newest first',
    key: (o) => o.id,
    open: (o) => { location.hash = `#/optimisations/${o.id}`; },
    statusFilter: false,
    initialSort: { id: 'id', descending: true },
    columns: [
      { id: 'id', label: 'id', numeric: true, value: (o) => o.id, render: (o) => h('a', { href: `#/optimisations/${o.id}` }, String(o.id)) },
      { id: 'name', label: 'name', value: (o) => o.name },
      { id: 'status', label: 'status', value: (o) => o.status, render: (o) => statusBadge(o.status) },
      { id: 'evaluations', label: 'evaluations / budget', numeric: true, value: (o) => o.evaluations, render: (o) => `${o.evaluations} / ${o.max_evaluations}` },
      { id: 'goal', label: 'goal', value: (o) => `${o.goal} ${o.quantity}` },
      { id: 'best', label: 'best objective', numeric: true, value: (o) => (o.best ? o.best.objective : null), render: (o) => (o.best ? num(o.best.objective) : '–') },
      { id: 'created', label: 'created', value: (o) => o.created_unix_s, render: (o) => when(o.created_unix_s) },
      { id: 'action', label: 'action', value: () => '', render: (o) => (isLive(o)
        ? h('button', { type: 'button', class: 'danger', 'aria-label': `cancel optimisation ${o.id}`, onclick: () => cancelOptimisation(o, refresh) }, 'Cancel') : '') },
    ],
  });
  main.append(h('h2', {}, 'Optimisations'), table.element,
    h('p', { class: 'hint' }, 'Submit one with granudamp optimise FILE --server URL or POST /v1/optimisations (docs/optimise.md).'));
  async function refresh() { table.setRows(await allPages('/v1/optimisations', 'optimisations', 100)); }
  return { ready: refresh(), refresh, everyMs: 2000 };
}

export function showOptimisation(main, [id]) {
  const title = h('h2', {}, `Optimisation ${id}`);
  const facts = h('div', { class: 'summary', 'aria-live': 'polite' });
  const cancelButton = h('button', { type: 'button', class: 'danger' }, 'Cancel optimisation');
  const convergence = h('div', { class: 'chart', id: 'convergence-chart' });
  const planeControls = h('div', { class: 'plot-controls' });
  const plane = h('div', { class: 'chart', id: 'design-chart' });
  const planeNote = h('p', { class: 'chart-note' });
  const parallel = h('div', { class: 'chart', id: 'parallel-chart' });
  const parallelNote = h('p', { class: 'chart-note' });
  const comparison = h('div');
  const history = new DataTable({ caption: 'Evaluations', key: (e) => e.evaluation, columns: [] });
  main.append(title, facts, h('p', { class: 'actions' }, cancelButton),
    h('section', { 'aria-labelledby': 'conv-title' }, h('h3', { id: 'conv-title' }, 'Convergence'), convergence),
    h('section', { 'aria-labelledby': 'plane-title' }, h('h3', { id: 'plane-title' }, 'Designs'), planeControls, plane, planeNote, parallel, parallelNote),
    h('section', { 'aria-labelledby': 'best-title' }, h('h3', { id: 'best-title' }, 'Best design against the base scene'), comparison),
    h('section', { 'aria-labelledby': 'hist-title' }, h('h3', { id: 'hist-title' }, 'History'), history.element));
  const charts = [];
  const choice = { x: null, y: null };
  let doc = null, drawn = '', planeChart = null, parallelChart = null;

  function drawPlane() {
    if (planeChart) planeChart.dispose();
    const paths = doc.variables.map((v) => v.path);
    if (!paths.includes(choice.x)) choice.x = paths[0];
    if (!paths.includes(choice.y)) choice.y = paths[1] || paths[0];
    const pick = (key, label) => {
      const element = h('select', { id: `plane-${key}`, onchange: () => { choice[key] = element.value; drawPlane(); } },
        paths.map((p) => h('option', { value: p, selected: p === choice[key] }, axisLabel(p))));
      return h('span', { class: 'control' }, h('label', { for: `plane-${key}` }, label), ' ', element);
    };
    planeControls.replaceChildren(pick('x', 'Across'), paths.length > 1 ? pick('y', 'Up') : null);
    const evaluations = doc.history.filter((e) => e.design && e.design[choice.x] !== undefined);
    // uPlot wants x ascending: the designs sorted by their first coordinate, each set a
    // series of markers (feasible, infeasible, best, base).
    const groups = [
      ['feasible designs', evaluations.filter((e) => e.feasible !== false), 7],
      ['infeasible designs', evaluations.filter((e) => e.feasible === false), 7],
      ['best design', doc.best ? [doc.best] : [], 14],
      ['base scene', doc.base && doc.base.design && doc.base.design[choice.x] !== undefined ? [doc.base] : [], 12],
    ];
    // One x per design, sorted (equal x allowed); each marker set has its y at its own
    // designs and null elsewhere.
    const entries = groups.flatMap(([, list], g) => list.map((e) => ({ g, x: e.design[choice.x], y: e.design[choice.y] })))
      .sort((a, b) => a.x - b.x);
    const xs = entries.map((e) => e.x);
    const yOf = (g) => entries.map((e) => (e.g === g ? e.y : null));
    planeChart = (lineChart(plane, {
      xName: choice.x, yName: choice.y, xs,
      series: groups.map(([label, , size], g) => ({ label, values: yOf(g), points: true, size })),
    }));
    planeNote.textContent = `${evaluations.length} designs; the best is the largest marker.`;
  }

  // More than two variables: every design across all of them and its objective.
  function drawParallel() {
    if (doc.variables.length <= 2) { parallel.replaceChildren(); parallelNote.textContent = ''; return; }
    const objectives = doc.history.map((e) => e.objective).filter((v) => typeof v === 'number');
    // A variable's axis spans its bounds, and the base scene's value where that lies outside.
    const baseValue = (p) => (doc.base && doc.base.design && typeof doc.base.design[p] === 'number' ? doc.base.design[p] : null);
    const axes = [...doc.variables.map((v) => {
      const b = baseValue(v.path);
      return { name: v.path, lower: b === null ? v.lower : Math.min(v.lower, b), upper: b === null ? v.upper : Math.max(v.upper, b) };
    }),
      { name: doc.quantity, lower: Math.min(...objectives), upper: Math.max(...objectives) }];
    const lineOf = (e, style) => ({ style, values: [...doc.variables.map((v) => e.design[v.path]), e.objective] });
    const lines = doc.history.filter((e) => e.design && typeof e.objective === 'number').map((e) => lineOf(e, null));
    if (doc.base && doc.base.design && typeof doc.base.objective === 'number') lines.push(lineOf(doc.base, 'base'));
    if (doc.best) lines.push(lineOf(doc.best, 'best'));
    if (parallelChart) parallelChart.dispose();
    parallelChart = parallelCoordinates(parallel, { axes, lines });
    parallelNote.textContent = `Parallel coordinates: each design is a line across the ${doc.variables.length} variables (their bounds, widened to the base scene's value) and ${axisLabel(doc.quantity)}; the best is thick and solid, the base scene thick and dashed.`;
  }

  function draw() {
    for (const c of charts.splice(0)) c.dispose();
    const evaluations = doc.history.map((e) => e.evaluation);
    charts.push(lineChart(convergence, {
      xName: 'evaluation', xLabel: 'evaluation (count)', yName: doc.quantity, xs: evaluations, integerX: true,
      series: [
        {
          label: `${axisLabel(doc.quantity)} of the evaluation ± 2u`,
          values: doc.history.map((e) => (typeof e.objective === 'number' ? e.objective : null)),
          errors: doc.history.map((e) => (typeof e.uncertainty === 'number' ? 2 * e.uncertainty : 0)),
          points: true,
        },
        { label: 'best so far', stepped: true, values: doc.history.map((e) => (typeof e.best_so_far === 'number' ? e.best_so_far : null)) },
      ],
    }));
    drawPlane();
    drawParallel();
    const variables = doc.variables.map((v) => v.path);
    const row = (label, of) => h('tr', {}, h('th', { scope: 'row' }, label), h('td', { class: 'num' }, of(doc.base)), h('td', { class: 'num' }, of(doc.best)));
    comparison.replaceChildren(h('table', { class: 'data' },
      h('caption', {}, doc.best ? `Best: evaluation ${doc.best.evaluation}` : 'No feasible design yet'),
      h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, ''), h('th', { scope: 'col', class: 'num' }, 'base scene'), h('th', { scope: 'col', class: 'num' }, 'best design'))),
      h('tbody', {},
        ...variables.map((p) => row(axisLabel(p), (d) => (d && d.design ? num(d.design[p]) : '–'))),
        row(`${axisLabel(doc.quantity)} ± 2u, ${doc.goal}`, (d) => (d ? withErrorBar(d.objective, d.uncertainty) : '–')))));
    const inSet = new Set(doc.optimum_set || []);
    const ladder = (doc.rungs || []).length > 1;
    history.columns = [
      { id: 'evaluation', label: 'evaluation', numeric: true, value: (e) => e.evaluation },
      ...variables.map((p) => ({ id: p, label: axisLabel(p), numeric: true, value: (e) => (e.design ? e.design[p] : null), render: (e) => num(e.design ? e.design[p] : null) })),
      { id: 'objective', label: `${axisLabel(doc.quantity)} ± 2u`, numeric: true, value: (e) => e.objective, render: (e) => withErrorBar(e.objective, e.uncertainty) },
      { id: 'set', label: 'optimum set', value: (e) => (inSet.has(e.evaluation) ? 'member' : '') },
      { id: 'stage', label: 'stage', value: (e) => e.stage || '' },
      ...(ladder ? [{ id: 'fidelity', label: 'fidelity', value: (e) => doc.rungs[e.fidelity].name }] : []),
      { id: 'repeats', label: 'runs', numeric: true, value: (e) => e.repeats },
      { id: 'best', label: 'best so far', numeric: true, value: (e) => e.best_so_far, render: (e) => num(e.best_so_far) },
      { id: 'feasible', label: 'feasible', value: (e) => (e.feasible === false ? 'no' : 'yes') },
      { id: 'sweep', label: 'sweep', numeric: true, value: (e) => e.sweep_id, render: (e) => (e.sweep_id ? h('a', { href: `#/sweeps/${e.sweep_id}` }, String(e.sweep_id)) : '') },
      { id: 'error', label: 'error', value: (e) => e.error || '' },
    ];
    history.renderHead();
    history.setRows(doc.history);
  }

  cancelButton.addEventListener('click', () => cancelOptimisation(doc, refresh));

  async function refresh() {
    doc = await api(`/v1/optimisations/${id}`);
    title.textContent = `Optimisation ${doc.id}: ${doc.name}`;
    facts.replaceChildren(h('dl', { class: 'facts' },
      h('dt', {}, 'status'), h('dd', {}, statusBadge(doc.status)),
      h('dt', {}, 'goal'), h('dd', {}, `${doc.goal} ${axisLabel(doc.quantity)}`),
      h('dt', {}, 'evaluations'), h('dd', {}, `${doc.evaluations} of ${doc.max_evaluations}`),
      h('dt', {}, 'algorithm'), h('dd', {}, doc.algorithm),
      h('dt', {}, 'optimum set'), h('dd', { 'data-optimum-set': '' }, (doc.optimum_set || []).length
        ? `evaluations ${doc.optimum_set.join(', ')}: the data cannot tell them from the best (within 2 combined u)`
        : '–'),
      (doc.rungs || []).length > 1 ? [h('dt', {}, 'fidelities'), h('dd', {}, doc.rungs.map((r) => `${r.name}: ${r.evaluations} evaluations`).join('; '))] : null,
      h('dt', {}, 'predicted CPU time'), h('dd', {}, `${num((doc.planned_cpu_s || 0) / 3600)} CPU-hours of the jobs that ran`),
      h('dt', {}, 'created, finished'), h('dd', {}, `${when(doc.created_unix_s)}; ${when(doc.finished_unix_s)}`),
      doc.error ? [h('dt', {}, 'error'), h('dd', { class: 'error-text' }, doc.error)] : null));
    cancelButton.hidden = !isLive(doc);
    const key = `${doc.status}/${doc.history.length}`;
    if (key !== drawn) { drawn = key; draw(); }
  }
  return { ready: refresh(), refresh, everyMs: 2000, dispose: () => { for (const c of [...charts, planeChart, parallelChart]) if (c) c.dispose(); } };
}
