// The dashboard: a page per hash route, each redrawn by polling /v1 while it is shown.
import { showSweeps } from './sweeps.js';
import { showSweep } from './sweep.js';
import { showJob } from './job.js';
import { showOptimisations, showOptimisation } from './optimisations.js';
import { showMaps, showMap } from './maps.js';
import { showHealth } from './health.js';
import { h } from './format.js';
import { ApiError } from './api.js';

const ROUTES = [
  [/^#\/sweeps\/(\d+)$/, showSweep, 'sweeps'],
  [/^#\/sweeps$/, showSweeps, 'sweeps'],
  [/^#\/jobs\/(\d+)$/, showJob, 'sweeps'],
  [/^#\/optimisations\/(\d+)$/, showOptimisation, 'optimisations'],
  [/^#\/optimisations$/, showOptimisations, 'optimisations'],
  [/^#\/maps\/(\d+)$/, showMap, 'maps'],
  [/^#\/maps$/, showMaps, 'maps'],
  [/^#\/health$/, showHealth, 'health'],
];

// The page shown now: its refresh is polled every `every_ms` until another page replaces it.
let current = null;

export function errorText(error) {
  if (error instanceof ApiError) return `${error.problem.title || 'Error'} (${error.status}): ${error.message}`;
  return `The server did not answer: ${error.message}`;
}

async function poll(page) {
  while (current === page) {
    await new Promise((resolve) => setTimeout(resolve, page.everyMs));
    if (current !== page) return;
    try {
      await page.refresh();
      setConnection('');
    } catch (error) {
      if (current !== page) return;
      setConnection(errorText(error));
    }
  }
}

function setConnection(text) {
  const element = document.getElementById('connection');
  if (element.textContent !== text) element.textContent = text;
}

async function route() {
  const hash = location.hash || '#/sweeps';
  const main = document.getElementById('main');
  if (current && current.dispose) current.dispose();
  current = null;
  for (const [pattern, show, nav] of ROUTES) {
    const m = pattern.exec(hash);
    if (!m) continue;
    for (const a of document.querySelectorAll('[data-nav]')) {
      if (a.dataset.nav === nav) a.setAttribute('aria-current', 'page'); else a.removeAttribute('aria-current');
    }
    main.replaceChildren();
    const started = performance.now();
    const page = show(main, m.slice(1).map(Number));
    current = page;
    try {
      await page.ready;  // the first drawing, whose time the benchmark reads
    } catch (error) {
      if (current === page) main.append(h('p', { class: 'error', role: 'alert' }, errorText(error)));
    }
    if (current === page) {
      // For the benchmark (tests/browser/bench.js): when the page was first drawn.
      window.dashboardReady = { hash, route_ms: performance.now() - started, since_navigation_ms: performance.now() };
      document.body.dataset.ready = hash;
      if (page.everyMs) poll(page);
    }
    return;
  }
  location.hash = '#/sweeps';
}

window.addEventListener('hashchange', route);
route();
