// How long the dashboard takes to list and plot a sweep of 10,000 jobs (docs/dashboard.md):
// a real server runs a 100 x 100 grid of bare-link jobs, then chromium loads the sweep's
// page afresh N times; printed are the medians of the time from navigation to the first
// drawing (jobs table filled, 10,000 points plotted) and the same for the sweeps list, with
// the load average of the machine beside them (the figures depend on it).
// usage: tests/browser/run.sh --bench BINARY [N]
// GRANUDAMP_BENCH_STORE=FILE serves that store instead of a new one: a store that holds the
// sweep already (from an earlier run) resumes it at once instead of running 10,000 jobs.
import { cpus, loadavg } from 'node:os';
import { startServer, startBrowser, openPage, apiCall } from './harness.js';

const runs = Number(process.argv[2] || 5);
const median = (xs) => { const s = [...xs].sort((a, b) => a - b); return s[Math.floor(s.length / 2)]; };
const axis = (path, from, step) => ({ path, values: Array.from({ length: 100 }, (_, i) => from + step * i) });

const server = await startServer({ workers: 2, db: process.env.GRANUDAMP_BENCH_STORE });
const browser = await startBrowser();
try {
  const made = Date.now();
  const created = await apiCall(server.url, '/v1/sweeps', {
    method: 'POST',
    body: {
      name: 'ten-thousand',
      scene: { kind: 'damper', excitation: { frequency_Hz: 230, acceleration_m_s2: 1 }, granules: { count: 0, diameter_m: 0.006, restitution: 0.04 } },
      axes: [axis('excitation.frequency_Hz', 100, 2), axis('link.mass_kg', 5, 0.5)],
    },
  });
  if (created.status !== 201 && created.status !== 200) throw new Error(JSON.stringify(created.body));  // 200: resumed
  const id = created.body.id;
  for (;;) {
    const s = (await apiCall(server.url, `/v1/sweeps/${id}`)).body;
    if (s.counts.queued + s.counts.running === 0) break;
    await new Promise((r) => setTimeout(r, 500));
  }
  console.log(`a sweep of 10,000 jobs ${created.status === 201 ? "ran" : "was resumed from the store"} in ${((Date.now() - made) / 1000).toFixed(1)} s`);
  const page = await openPage(browser.context, server.url);
  const loads = [];
  const measure = async (hash, check, phases = null) => {
    const times = [];
    for (let i = 0; i < runs; i++) {
      await page.goto(`${server.url}/dashboard/${hash}`, { waitUntil: 'commit' });
      await page.waitForFunction((h) => window.dashboardReady && window.dashboardReady.hash === h, hash, { timeout: 60000 });
      const ready = await page.evaluate(() => window.dashboardReady);
      if (check) await check();
      times.push(ready.since_navigation_ms);
      loads.push(loadavg()[0]);
      if (phases) phases.push(await page.evaluate(() => window.dashboardTimings));
      await page.goto('about:blank');
    }
    return times;
  };
  const phases = [];  // where the sweep page's first drawing went (js/sweep.js)
  const sweep = await measure(`#/sweeps/${id}`, async () => {
    const points = await page.locator('#sweep-chart').getAttribute('data-points');
    const rows = await page.locator('section:has(#jobs-title) .table-info').innerText();
    if (points !== '10000' || !rows.includes('of 10000')) throw new Error(`drawn ${points} points, ${rows}`);
  }, phases);
  const list = await measure('#/sweeps');
  console.log(`| page | loads | median | fastest | slowest |`);
  console.log(`|---|---|---|---|---|`);
  for (const [name, times] of [[`one sweep of 10,000 jobs: table and plot`, sweep], ['the sweeps list', list]]) {
    console.log(`| ${name} | ${times.length} | ${median(times).toFixed(0)} ms | ${Math.min(...times).toFixed(0)} ms | ${Math.max(...times).toFixed(0)} ms |`);
  }
  console.log(`\nload average (1 min) while measuring: ${Math.min(...loads).toFixed(1)}-${Math.max(...loads).toFixed(1)} on ${cpus().length} cores`);
  console.log('\nthe sweep page\'s first drawing, medians:');
  for (const key of Object.keys(phases[0])) console.log(`  ${key}: ${median(phases.map((p) => p[key])).toFixed(0)} ms`);
  if (page.problems.length) throw new Error(page.problems.join('\n'));
} finally {
  await browser.close();
  await server.stop();
}
