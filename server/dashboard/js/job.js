// One job: its state, its result's figures, the link's displacement and the contact
// forces over time (GET /v1/jobs/{id}/series), the energy balance and the scene it ran.
import { api, ApiError } from './api.js';
import { h, statusBadge, progressBar, num, when, axisLabel, uncertaintyOf, withErrorBar } from './format.js';
import { lineChart } from './charts.js';

const ENERGY_IN = [['work_by_link_J', 'work by the link'], ['work_by_gravity_J', 'work by gravity'],
  ['kinetic_initial_J', 'kinetic energy at the start'], ['elastic_initial_J', 'elastic energy at the start']];
const ENERGY_OUT = [['dissipated_normal_J', 'dissipated in normal contact'], ['dissipated_friction_J', 'dissipated by friction'],
  ['dissipated_rolling_J', 'dissipated by rolling resistance'], ['kinetic_final_J', 'kinetic energy at the end'],
  ['elastic_final_J', 'elastic energy at the end']];

function energyTable(energy) {
  const largest = Math.max(...[...ENERGY_IN, ...ENERGY_OUT].map(([k]) => Math.abs(energy[k] || 0)), 1e-300);
  const row = (key, label) => h('tr', {},
    h('th', { scope: 'row' }, label),
    h('td', { class: 'num' }, num(energy[key])),
    h('td', { class: 'bar-cell' }, h('span', { class: 'bar', style: `width:${(100 * Math.abs(energy[key] || 0)) / largest}%` })));
  return h('table', { class: 'data energy' },
    h('caption', {}, `Energy balance: relative error ${num(energy.relative_balance_error, 3)}`),
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'term'), h('th', { scope: 'col', class: 'num' }, 'energy (J)'), h('th', { scope: 'col' }, 'share of the largest'))),
    h('tbody', {}, h('tr', {}, h('th', { colspan: '3', class: 'group' }, 'in')), ...ENERGY_IN.map(([k, l]) => row(k, l)),
      h('tr', {}, h('th', { colspan: '3', class: 'group' }, 'out')), ...ENERGY_OUT.map(([k, l]) => row(k, l))));
}

const FIGURES = ['transmissibility_dB', 'bare_transmissibility_dB', 'damping_effect_dB', 'link_amplitude_m',
  'excitation_amplitude_m', 'frequency_Hz', 'granule_count', 'granule_mass_kg', 'apparent_mass_kg', 'measurement_window_s'];

export function showJob(main, [id]) {
  const title = h('h2', {}, `Job ${id}`);
  const facts = h('div', { class: 'summary', 'aria-live': 'polite' });
  const figures = h('div');
  const displacement = h('div', { class: 'chart', id: 'displacement-chart' });
  const forces = h('div', { class: 'chart', id: 'force-chart' });
  const traceNote = h('p', { class: 'chart-note' });
  const energy = h('div');
  const scene = h('pre', { class: 'scene', tabindex: '0' });
  main.append(title, facts,
    h('section', { 'aria-labelledby': 'fig-title' }, h('h3', { id: 'fig-title' }, 'Result'), figures),
    h('section', { 'aria-labelledby': 'trace-title' }, h('h3', { id: 'trace-title' }, 'Over time'), traceNote, displacement, forces),
    h('section', { 'aria-labelledby': 'energy-title' }, h('h3', { id: 'energy-title' }, 'Energy'), energy),
    h('section', { 'aria-labelledby': 'scene-title' }, h('h3', { id: 'scene-title' }, 'Scene'), scene));
  const charts = [];
  let drawnStatus = null;

  async function drawTrace() {
    let series;
    try {
      series = (await api(`/v1/jobs/${id}/series`)).series;
    } catch (error) {
      if (!(error instanceof ApiError && error.status === 404)) throw error;
      traceNote.textContent = error.message;
      return;
    }
    const t = series.t_s;
    traceNote.textContent = `${t.length} samples from ${num(t[0])} s to ${num(t[t.length - 1])} s.`;
    const micrometres = (values) => values.map((v) => v * 1e6);
    charts.push(lineChart(displacement, {
      xName: 't_s', yLabel: 'displacement (µm)', xs: t, title: 'Displacement: the link (z1) and the base (z2)',
      series: [{ label: 'link z1 (µm)', values: micrometres(series.z1_m) }, { label: 'base z2 (µm)', values: micrometres(series.z2_m) }],
    }));
    charts.push(lineChart(forces, {
      xName: 't_s', yName: 'force_N', xs: t, title: 'Contact forces of the granules on the link',
      series: [['floor_force_N', 'floor (N)'], ['ceiling_force_N', 'ceiling (N)'], ['wall_force_N', 'wall (N)']]
        .map(([k, label]) => ({ label, values: series[k] })),
    }));
  }

  async function refresh() {
    const job = await api(`/v1/jobs/${id}`);
    title.replaceChildren(`Job ${job.id} of `, h('a', { href: `#/sweeps/${job.sweep_id}` }, `sweep ${job.sweep_id}`));
    facts.replaceChildren(h('dl', { class: 'facts' },
      h('dt', {}, 'status'), h('dd', { id: 'job-status' }, statusBadge(job.status)),
      h('dt', {}, 'progress'), h('dd', {}, progressBar(job.progress, 'progress of the job')),
      h('dt', {}, 'point, repeat'), h('dd', {}, `${job.index}, ${job.repeat}`),
      h('dt', {}, 'attempts'), h('dd', {}, String(job.attempts)),
      h('dt', {}, 'last checkpoint'), h('dd', { id: 'job-checkpoint' }, job.checkpoint
        ? `${when(job.checkpoint.written_unix_s)} (step ${job.checkpoint.step}, ${job.checkpoint.phase === 'settle' ? 'settling' : 'excitation'}); a restart resumes from it`
        : 'none'),
      h('dt', {}, 'reused'), h('dd', {}, job.reused ? h('a', { href: `#/jobs/${job.reused_from}` }, `yes, the result of job ${job.reused_from}`) : 'no'),
      h('dt', {}, 'wall time'), h('dd', {}, job.wall_time_s === null ? '–' : `${num(job.wall_time_s, 3)} s`),
      h('dt', {}, 'queued, started, finished'), h('dd', {}, `${when(job.queued_unix_s)}; ${when(job.started_unix_s)}; ${when(job.finished_unix_s)}`),
      job.error ? [h('dt', {}, 'error'), h('dd', { class: 'error-text' }, job.error)] : null));
    if (drawnStatus === job.status) return;
    drawnStatus = job.status;
    // A finished job changes no more: look again now and then only.
    if (['succeeded', 'failed', 'cancelled'].includes(job.status)) page.everyMs = 10000;
    scene.textContent = JSON.stringify(job.scene, null, 2);
    const r = job.result;
    if (!r) {
      figures.replaceChildren(h('p', {}, job.status === 'failed' ? 'The job failed: no result.' : 'No result yet.'));
      return;
    }
    // A figure with an uncertainty is shown with its error bar, 2u (docs/results.md "The
    // error bar"); the bar's terms and the result's warnings follow the table.
    const withBar = (k) => withErrorBar(r[k], uncertaintyOf(k) ? r[uncertaintyOf(k)] : undefined, 4, 3);
    const terms = r.uncertainty;
    const warnings = r.warnings || [];
    figures.replaceChildren(h('table', { class: 'data', id: 'job-figures' }, h('caption', {}, 'Figures of the result'),
      h('tbody', {}, FIGURES.filter((k) => typeof r[k] === 'number').map((k) =>
        h('tr', {}, h('th', { scope: 'row' }, axisLabel(k)), h('td', { class: 'num' }, withBar(k)))))),
    terms ? h('p', { class: 'error-bar-note', id: 'job-error-bar' },
      `Error bar ±2u, u = ${num(r.damping_effect_uncertainty_dB, 3)} dB: drift ${terms.drift_dB === null ? 'not measured' : `${num(terms.drift_dB, 3)} dB`}` +
      `${terms.drift_over_halves ? ' (over the two halves of the excitation)' : ''}, setting ${terms.setting_dB === null ? 'none measured' : `${num(terms.setting_dB, 3)} dB (${terms.setting})`}, ` +
      `seed scatter ${num(terms.seed_scatter_dB, 3)} dB (${terms.seed_scatter_source}).`) : null,
    warnings.length ? h('ul', { class: 'warnings', id: 'job-warnings' }, warnings.map((w) => h('li', { class: 'warning-text', role: 'note' }, `⚠ ${w}`))) : null);
    if (r.energy) energy.replaceChildren(energyTable(r.energy));
    await drawTrace();
  }

  const page = {
    refresh, everyMs: 1000,
    dispose: () => { for (const c of charts) c.dispose(); },
  };
  page.ready = refresh();
  return page;
}
