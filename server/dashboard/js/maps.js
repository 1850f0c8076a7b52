// Design maps (docs/design-curves.md): the list, and one map: its two curves (the mass
// moving in phase with the link and the dissipative mass, against frequency, one line per
// link acceleration, each point with its error bar ± 2u), and the map against the coupled
// DEM runs of its bed in the store (GET /v1/maps/{id}/validation): the predicted damping
// effect over the coupled runs' own, per link and excitation level, and the table of runs.
import { api, allPages } from './api.js';
import { h, num, when } from './format.js';
import { DataTable } from './table.js';
import { lineChart } from './charts.js';

export function showMaps(main) {
  const table = new DataTable({
    caption: 'Design maps, newest first',
    key: (m) => m.id,
    open: (m) => { location.hash = `#/maps/${m.id}`; },
    initialSort: { id: 'id', descending: true },
    columns: [
      { id: 'id', label: 'id', numeric: true, value: (m) => m.id, render: (m) => h('a', { href: `#/maps/${m.id}` }, String(m.id)) },
      { id: 'granules', label: 'granules', numeric: true, value: (m) => m.granule_count },
      { id: 'mass', label: 'granule mass (kg)', numeric: true, value: (m) => m.granule_mass_kg, render: (m) => num(m.granule_mass_kg) },
      { id: 'f', label: 'frequencies (Hz)', value: (m) => m.frequencies_Hz.map(num).join(', ') },
      { id: 'a', label: 'link accelerations (m/s²)', value: (m) => m.accelerations_m_s2.map(num).join(', ') },
      { id: 'points', label: 'points', numeric: true, value: (m) => m.points },
      { id: 'wall', label: 'wall time (s)', numeric: true, value: (m) => m.wall_time_s, render: (m) => num(m.wall_time_s) },
      { id: 'created', label: 'created', value: (m) => m.created_unix_s, render: (m) => when(m.created_unix_s) },
    ],
  });
  main.append(h('h2', {}, 'Design maps'), table.element,
    h('p', { class: 'hint' }, 'Characterise a bed with granudamp characterise SCENE --db FILE or POST /v1/maps (docs/design-curves.md).'));
  async function refresh() { table.setRows(await allPages('/v1/maps', 'maps', 100)); }
  return { ready: refresh(), refresh, everyMs: 5000 };
}

// The map's points as one line per acceleration over the frequencies, for `part`
// ('in_phase_kg' or 'dissipative_kg'), with 2u error bars.
function curves(doc, part) {
  return doc.accelerations_m_s2.map((a) => {
    const at = doc.frequencies_Hz.map((f) => doc.points.find((p) => p.frequency_Hz === f && p.acceleration_m_s2 === a));
    return {
      label: `${num(a)} m/s²`,
      values: at.map((p) => (p ? p[part] : null)),
      errors: at.map((p) => (p ? 2 * p.uncertainty_kg : null)),
    };
  });
}

// The validation's runs grouped by link and excitation level: the groups with runs at two
// or more frequencies, each a chart of the coupled runs (markers, every seed) and the map's
// prediction (a line through the predicted points).
function groups(validation) {
  const byKey = new Map();
  for (const p of validation.points) {
    const key = `${p.link_model} ${num(p.link_mass_kg)} kg, ${num(p.acceleration_m_s2)} m/s²`;
    if (!byKey.has(key)) byKey.set(key, []);
    byKey.get(key).push(p);
  }
  return [...byKey.entries()].filter(([, ps]) => new Set(ps.map((p) => p.frequency_Hz)).size >= 2);
}

export function showMap(main, [id]) {
  const facts = h('div', { class: 'summary' });
  const inPhase = h('div', { class: 'chart', id: 'in-phase-chart' });
  const dissipative = h('div', { class: 'chart', id: 'dissipative-chart' });
  const overlays = h('div', { id: 'overlays' });
  const summary = h('p', { id: 'validation-summary', 'aria-live': 'polite' });
  const runs = new DataTable({
    caption: 'Coupled runs of this bed, predicted from the map',
    key: (p) => p.job_id,
    open: (p) => { location.hash = `#/jobs/${p.job_id}`; },
    columns: [
      { id: 'job', label: 'job', numeric: true, value: (p) => p.job_id, render: (p) => h('a', { href: `#/jobs/${p.job_id}` }, String(p.job_id)) },
      { id: 'link', label: 'link', value: (p) => `${p.link_model} ${num(p.link_mass_kg)} kg` },
      { id: 'f', label: 'frequency (Hz)', numeric: true, value: (p) => p.frequency_Hz },
      { id: 'a', label: 'base acceleration (m/s²)', numeric: true, value: (p) => p.acceleration_m_s2 },
      { id: 'coupled', label: 'coupled D (dB)', numeric: true, value: (p) => p.coupled_damping_effect_dB, render: (p) => num(p.coupled_damping_effect_dB) },
      { id: 'predicted', label: 'predicted D (dB)', numeric: true, value: (p) => p.predicted_damping_effect_dB, render: (p) => (p.refused ? 'outside the map' : num(p.predicted_damping_effect_dB)) },
      { id: 'error', label: 'error (dB)', numeric: true, value: (p) => p.error_dB, render: (p) => num(p.error_dB, 3) },
    ],
  });
  main.append(h('h2', {}, `Design map ${id}`), facts,
    h('section', { 'aria-labelledby': 'curves-title' }, h('h3', { id: 'curves-title' }, 'Apparent mass'),
      h('p', { class: 'chart-note' }, 'The mass moving in phase with the link and the dissipative mass, against the drive frequency, one line per link acceleration; bars are ± 2u (the window-to-window spread).'),
      inPhase, dissipative),
    h('section', { 'aria-labelledby': 'valid-title' }, h('h3', { id: 'valid-title' }, 'Against the coupled runs'), summary, overlays, runs.element));
  const charts = [];

  async function draw() {
    const [doc, validation] = await Promise.all([api(`/v1/maps/${id}`), api(`/v1/maps/${id}/validation`)]);
    facts.replaceChildren(
      h('p', {}, `${doc.granule_count} granules (${num(doc.granule_mass_kg)} kg), ${doc.points.length} points in ${num(doc.wall_time_s)} s of wall time, by ${doc.engine_version}.`));
    for (const c of charts.splice(0)) c.dispose();
    charts.push(lineChart(inPhase, { xName: 'frequency_Hz', yName: 'in_phase_kg', title: 'In phase', xs: doc.frequencies_Hz, series: curves(doc, 'in_phase_kg') }));
    charts.push(lineChart(dissipative, { xName: 'frequency_Hz', yName: 'dissipative_kg', title: 'Dissipative', xs: doc.frequencies_Hz, series: curves(doc, 'dissipative_kg') }));
    summary.textContent = validation.compared
      ? `${validation.compared} of ${validation.runs} coupled runs inside the map: largest error ${num(validation.max_abs_error_dB, 3)} dB, RMS ${num(validation.rms_error_dB, 3)} dB (the runs took ${num(validation.coupled_wall_time_s)} s, the map ${num(validation.map_wall_time_s)} s).`
      : 'No coupled run of this bed in the store: the map is not measured yet.';
    overlays.replaceChildren();
    groups(validation).forEach(([key, ps], i) => {
      const xs = [...new Set(ps.map((p) => p.frequency_Hz))].sort((a, b) => a - b);
      const seeds = Math.max(...xs.map((f) => ps.filter((p) => p.frequency_Hz === f).length));
      const series = [];
      for (let s = 0; s < seeds; s++) {
        series.push({ label: s === 0 ? 'coupled (DEM)' : `coupled, run ${s + 1}`, points: true,
          values: xs.map((f) => { const at = ps.filter((p) => p.frequency_Hz === f)[s]; return at ? at.coupled_damping_effect_dB : null; }) });
      }
      series.push({ label: 'predicted from the map',
        values: xs.map((f) => { const at = ps.find((p) => p.frequency_Hz === f && !p.refused); return at ? at.predicted_damping_effect_dB : null; }) });
      const target = h('div', { class: 'chart overlay-chart', id: `overlay-${i}` });
      overlays.append(target);
      charts.push(lineChart(target, { xName: 'frequency_Hz', yName: 'damping_effect_dB', title: key, xs, series }));
    });
    runs.setRows(validation.points);
  }
  return { ready: draw(), dispose: () => { for (const c of charts) c.dispose(); } };
}
