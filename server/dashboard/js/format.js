// Labels, units and numbers as the pages show them, and a small element builder.

// h('td', {class: 'num'}, 'text', childNode, ...): an element; null children are skipped.
export function h(tag, attributes = {}, ...children) {
  const element = document.createElement(tag);
  for (const [name, value] of Object.entries(attributes)) {
    if (value === null || value === undefined || value === false) continue;
    if (name.startsWith('on')) element.addEventListener(name.slice(2), value);
    else if (name === 'dataset') Object.assign(element.dataset, value);
    else element.setAttribute(name, value === true ? '' : value);
  }
  for (const child of children.flat()) {
    if (child === null || child === undefined || child === false) continue;
    element.append(child instanceof Node ? child : String(child));
  }
  return element;
}

// The unit a name carries by the project's naming (transmissibility_dB, link_length_m,
// excitation_acceleration_m_s2), as written on an axis; '1' for a dimensionless number.
const UNITS = [
  ['_m_s2', 'm/s²'], ['_N_per_m', 'N/m'], ['_Ns_per_m', 'N·s/m'], ['_dB', 'dB'], ['_Hz', 'Hz'],
  ['_kg', 'kg'], ['_J', 'J'], ['_W', 'W'], ['_N', 'N'], ['_Pa', 'Pa'], ['_m', 'm'], ['_s', 's'],
];
export function unitOf(name) {
  for (const [suffix, unit] of UNITS) if (name.endsWith(suffix)) return unit;
  if (/(^|[._])count$/.test(name) || name === 'steps' || name.endsWith('_steps')) return 'count';
  return '1';
}

// "damping effect (dB)" for damping_effect_dB; "granules count (count)" for granules.count.
export function axisLabel(name) {
  let base = name;
  for (const [suffix] of UNITS) {
    if (base.endsWith(suffix)) { base = base.slice(0, -suffix.length); break; }
  }
  return `${base.replace(/[._]/g, ' ')} (${unitOf(name)})`;
}

// A number with 4 significant digits (integers whole); '' for null.
export function num(value, digits = 4) {
  if (value === null || value === undefined || value === '') return '';
  const x = Number(value);
  if (!Number.isFinite(x)) return String(value);
  if (Number.isInteger(x) && Math.abs(x) < 1e9) return String(x);
  const a = Math.abs(x);
  if (a !== 0 && (a < 1e-3 || a >= 1e6)) return x.toExponential(digits - 1);
  return String(Number(x.toPrecision(digits)));
}

export function duration(seconds) {
  if (seconds === null || seconds === undefined) return '–';
  const s = Math.max(0, Math.round(seconds));
  if (s < 60) return `${s} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${s % 60} s`;
  return `${Math.floor(s / 3600)} h ${Math.floor((s % 3600) / 60)} min`;
}

export function when(unixSeconds) {
  if (!unixSeconds) return '–';
  return new Date(unixSeconds * 1000).toISOString().replace('T', ' ').slice(0, 19) + ' UTC';
}

export function bytes(n) {
  if (n < 1024) return `${n} B`;
  const units = ['KiB', 'MiB', 'GiB', 'TiB'];
  let value = n / 1024, i = 0;
  while (value >= 1024 && i < units.length - 1) { value /= 1024; i++; }
  return `${value.toFixed(1)} ${units[i]}`;
}

// A status as a word with a symbol, so that it reads without colour.
const SYMBOLS = { queued: '○', running: '◐', succeeded: '✓', failed: '✗', cancelled: '⊘', stopped: '■' };
export function statusBadge(status) {
  return h('span', { class: `status status-${status}` }, h('span', { 'aria-hidden': 'true' }, SYMBOLS[status] || '•'), ` ${status}`);
}

export function progressBar(fraction, label) {
  const percent = Math.round(fraction * 1000) / 10;
  return h('span', { class: 'progress' },
    h('progress', { max: '1', value: String(fraction), 'aria-label': label }), ` ${percent}%`);
}

// The uncertainty of a quantity that has one (docs/results.md "The error bar"):
// X_dB -> X_uncertainty_dB; null for a quantity that is itself one or has no unit of dB.
export const uncertaintyOf = (name) => (name.endsWith('_dB') && !name.endsWith('_uncertainty_dB') ? name.replace(/_dB$/, '_uncertainty_dB') : null);

// "0.912 ± 0.084": a figure and its error bar (2u, `barDigits` digits), or the figure alone.
export function withErrorBar(value, u, digits = 4, barDigits = digits) {
  if (value === null || value === undefined) return '';
  return u === null || u === undefined ? num(value, digits) : `${num(value, digits)} ± ${num(2 * u, barDigits)}`;
}
