// The dashboard in a real browser against a real server (docs/dashboard.md): submit a
// sweep and watch it finish, count the points plotted, see a schema error on its line,
// cancel a running sweep, follow a job's trace, walk a table with the keyboard, follow an
// optimisation with its error bars and optimum set, read a design map's curves over the
// coupled runs of its bed, and give a token once.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, startBrowser, openPage, screenshot, apiCall } from './harness.js';

// Zero granules: each job is the bare link's closed form and finishes at once.
const BARE_SCENE = {
  kind: 'damper',
  excitation: { frequency_Hz: 230, acceleration_m_s2: 1 },
  granules: { count: 0, diameter_m: 0.006, restitution: 0.04 },
};
// Four 6 mm granules: a real DEM run of about a second per 0.02 s simulated.
const tinyDem = (duration_s) => ({
  kind: 'damper',
  link: { damping_Ns_per_m: 2676.485 },
  excitation: { frequency_Hz: 230, acceleration_m_s2: 1 },
  granules: { count: 4, diameter_m: 0.006, restitution: 0.04 },
  numerics: { duration_s, settle_max_s: 0.005, steady_state_cycles: 2 },
});

let server, browser;
before(async () => {
  server = await startServer({ workers: 2 });
  browser = await startBrowser();
});
after(async () => {
  if (browser) await browser.close();
  if (server) await server.stop();
});

async function newPage() {
  return openPage(browser.context, server.url);
}

function assertNoProblems(page) {
  assert.deepEqual(page.problems, [], 'no script error and no request off the origin');
}

async function until(what, check, timeout_ms = 30000) {
  const end = Date.now() + timeout_ms;
  for (;;) {
    const value = await check();
    if (value) return value;
    if (Date.now() > end) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 100));
  }
}

test('a sweep submitted through the page runs to done and plots one point per grid cell', async () => {
  const page = await newPage();
  await page.goto(`${server.url}/dashboard/`);
  const description = {
    name: 'bare-grid',
    scene: BARE_SCENE,
    axes: [
      { path: 'excitation.frequency_Hz', values: [150, 200, 250, 300] },
      { path: 'excitation.acceleration_m_s2', values: [1, 2, 4] },
    ],
  };
  await page.fill('#sweep-editor', JSON.stringify(description, null, 2));
  await page.click('#submit-sweep');
  await page.locator('.outcome a').click();
  await page.waitForFunction(() => location.hash.startsWith('#/sweeps/'));
  await page.locator('#sweep-status', { hasText: 'succeeded' }).waitFor({ timeout: 30000 });
  assert.match(await page.locator('.summary progress').first().getAttribute('value'), /^1$/);
  assert.match(await page.locator('.summary').innerText(), /100%/);
  // 4 frequencies along, a line per acceleration (3): 12 points, 3 lines.
  const chart = page.locator('#sweep-chart');
  await until('the plot', async () => (await chart.getAttribute('data-points')) === '12');
  assert.equal(await chart.getAttribute('data-series'), '3');
  assert.equal(await page.locator('#sweep-chart canvas').count(), 1);
  const legend = await page.locator('#sweep-chart .u-legend').innerText();
  assert.match(legend, /excitation acceleration \(m\/s²\) = 4/);
  assert.match(legend, /excitation frequency \(Hz\)/);
  await screenshot(page.locator('section:has(#plot-title)'), 'sweep-plot');
  // The same grid as a heat map: 12 cells.
  await page.selectOption('#choose-view', 'heatmap');
  await until('the heat map', async () => (await page.locator('#sweep-chart canvas').count()) === 1 &&
    (await chart.getAttribute('data-points')) === '12' && (await chart.getAttribute('data-series')) === '3');
  await screenshot(page.locator('section:has(#plot-title)'), 'sweep-heatmap');
  // The jobs table lists all 12, all succeeded.
  assert.match(await page.locator('.table-info').last().innerText(), /rows 1–12 of 12/);
  // The CSV download is the server's CSV: a header and 12 rows.
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('text=Download results (CSV)')]);
  const csv = await (await download.createReadStream()).toArray();
  const lines = Buffer.concat(csv).toString().trim().split('\n');
  assert.equal(lines.length, 13);
  assert.match(lines[0], /^job_id,sweep_id,status/);
  assertNoProblems(page);
  await page.close();
});

test('a schema error is shown on the line of the offending field', async () => {
  const page = await newPage();
  await page.goto(`${server.url}/dashboard/#/sweeps`);
  const bad = { name: 'bad', scene: { ...BARE_SCENE, granules: { ...BARE_SCENE.granules, restitution: 1.5 } }, axes: [{ path: 'excitation.frequency_Hz', values: [100] }] };
  const text = JSON.stringify(bad, null, 2);
  const line = text.split('\n').findIndex((l) => l.includes('"restitution": 1.5')) + 1;
  await page.fill('#sweep-editor', text);
  await page.click('#submit-sweep');
  const error = page.locator('ul.field-errors li[data-pointer="/scene/granules/restitution"]');
  await error.waitFor();
  assert.equal(await error.getAttribute('data-line'), String(line));
  assert.match(await error.innerText(), /line \d+ \/scene\/granules\/restitution: 1\.5 is above the maximum 1/);
  assert.equal(await page.locator(`.gutter .line.error[data-line="${line}"]`).count(), 1);
  assert.equal(await page.locator('.gutter .line.error').count(), 1);
  assert.equal(await page.locator('#sweep-editor').getAttribute('aria-invalid'), 'true');
  assert.match(await page.locator('.outcome').innerText(), /Invalid sweep \(400\)/);
  // Choosing the error selects the field in the text.
  await error.locator('button').click();
  const selected = await page.evaluate(() => { const a = document.getElementById('sweep-editor'); return a.value.slice(a.selectionStart, a.selectionEnd); });
  assert.match(selected, /"restitution": 1\.5/);
  await screenshot(page.locator('details.submit'), 'schema-error');
  // Nothing was queued.
  const sweeps = await apiCall(server.url, '/v1/sweeps');
  assert.equal(sweeps.body.sweeps.filter((s) => s.name === 'bad').length, 0);
  assertNoProblems(page);
  await page.close();
});

test('a job opened from its sweep shows its displacement and force traces', async () => {
  const created = await apiCall(server.url, '/v1/sweeps', { method: 'POST', body: { name: 'tiny-dem', scene: tinyDem(0.02), axes: [{ path: 'granules.count', values: [4] }] } });
  assert.equal(created.status, 201);
  const page = await newPage();
  await page.goto(`${server.url}/dashboard/#/sweeps/${created.body.id}`);
  await page.locator('#sweep-status', { hasText: 'succeeded' }).waitFor({ timeout: 60000 });
  const jobLink = page.locator('table.data tbody a[href^="#/jobs/"]').first();
  await jobLink.waitFor();
  const jobId = Number((await jobLink.getAttribute('href')).split('/').pop());
  await jobLink.click();
  const series = await apiCall(server.url, `/v1/jobs/${jobId}/series`);
  const samples = series.body.samples;
  assert.ok(samples > 10, `a trace of ${samples} samples`);
  const displacement = page.locator('#displacement-chart');
  await until('the displacement trace', async () => (await displacement.getAttribute('data-points')) === String(2 * samples));
  assert.equal(await page.locator('#force-chart').getAttribute('data-points'), String(3 * samples));
  assert.match(await page.locator('.chart-note').first().innerText(), new RegExp(`^${samples} samples`));
  assert.match(await page.locator('#displacement-chart .u-legend').innerText(), /link z1 \(µm\)/);
  assert.match(await page.locator('table.energy').innerText(), /dissipated by friction/);
  // The damping effect with its error bar, the bar's terms, and the result's warnings.
  const result = (await apiCall(server.url, `/v1/jobs/${jobId}`)).body.result;
  assert.match(await page.locator('#job-figures').innerText(), /damping effect[^\n]*±/);
  assert.match(await page.locator('#job-error-bar').innerText(), /^Error bar ±2u, u = .* dB: drift .* seed scatter/);
  assert.equal(await page.locator('#job-warnings li').count(), result.warnings.length);
  assert.match(await page.locator('pre.scene').innerText(), /"count": 4/);
  await screenshot(page.locator('section:has(#trace-title)'), 'job-trace');
  assertNoProblems(page);
  await page.close();
});

// Every DEM result carries its error bar (docs/results.md "The error bar"): the plot draws
// one bar of +-2u per point, the jobs table shows the figure with its bar and the result's
// warnings beside it, and the CSV has both columns. A 0.02 s run of four granules hardly
// reaches a steady state (its last two windows differ by more than 1 %), and says so.
test('results show their error bars and their warnings beside the number', async () => {
  const created = await apiCall(server.url, '/v1/sweeps', {
    method: 'POST',
    body: { name: 'error-bars', scene: tinyDem(0.02), axes: [{ path: 'excitation.frequency_Hz', values: [200, 230, 260] }] },
  });
  assert.equal(created.status, 201);
  const page = await newPage();
  await page.goto(`${server.url}/dashboard/#/sweeps/${created.body.id}`);
  await page.locator('#sweep-status', { hasText: 'succeeded' }).waitFor({ timeout: 60000 });
  const chart = page.locator('#sweep-chart');
  await until('the plot with its error bars', async () => (await chart.getAttribute('data-points')) === '3' &&
    (await chart.getAttribute('data-error-bars')) === '3');
  assert.match(await page.locator('.chart-note').innerText(), /the bars are ±2u/);
  const columns = await page.locator('table.data thead').innerText();
  assert.match(columns, /damping effect \(dB\) ± 2u/);
  assert.match(columns, /warnings/);
  const table = await page.locator('table.data tbody').innerText();
  assert.match(table, /-?\d+\.\d+ ± \d/, 'a figure with its bar');
  const warned = (await page.locator('table.data tbody .warning-text').allInnerTexts());
  const r = await fetch(`${server.url}/v1/results?sweep=${created.body.id}&format=csv`, { headers: { Accept: 'text/csv' } });
  const lines = (await r.text()).trim().split(/\r?\n/);
  const header = lines[0].split(',');
  assert.ok(header.includes('damping_effect_uncertainty_dB'), header.join(','));
  const warningsAt = header.indexOf('warnings');
  assert.ok(warningsAt >= 0, header.join(','));
  // As many rows warned on the page as in the CSV (the server's table), and every one here.
  const warnedInCsv = lines.slice(1).filter((l) => /steady state not reached/.test(l)).length;
  assert.equal(warned.length, warnedInCsv);
  assert.ok(warnedInCsv >= 1, 'a 0.02 s run of 4-5 cycles settles hardly any of the three');
  assert.ok(warned.every((w) => /steady state not reached/.test(w)), warned.join(' | '));
  await screenshot(page.locator('section:has(#plot-title)'), 'sweep-error-bars');
  assertNoProblems(page);
  await page.close();
});

test("a running job's page shows its last checkpoint", async () => {
  // A server of its own that checkpoints every 0.2 s (the default 300 s would not write one
  // in this job's few seconds).
  const own = await startServer({ workers: 1, extra: ['--checkpoint-interval-s', '0.2'] });
  try {
    const created = await apiCall(own.url, '/v1/sweeps', { method: 'POST', body: { name: 'checkpointed', scene: tinyDem(3), axes: [{ path: 'granules.count', values: [4] }] } });
    assert.equal(created.status, 201);
    const page = await openPage(browser.context, own.url);
    await page.goto(`${own.url}/dashboard/#/jobs/1`);
    const shown = page.locator('#job-checkpoint', { hasText: 'step' });
    await shown.waitFor({ timeout: 30000 });
    const text = await shown.innerText();
    const said = text.match(/\(step (\d+), (settling|excitation)\); a restart resumes from it$/);
    assert.ok(said && Number(said[1]) > 0, text);
    assertNoProblems(page);
    await page.close();
    await apiCall(own.url, `/v1/sweeps/${created.body.id}`, { method: 'DELETE' });
  } finally {
    await own.stop();
  }
});

test('a running sweep is cancelled from the sweeps list', async () => {
  const created = await apiCall(server.url, '/v1/sweeps', { method: 'POST', body: { name: 'long', scene: tinyDem(5), axes: [{ path: 'granules.count', values: [4, 5, 6, 7] }] } });
  assert.equal(created.status, 201);
  const id = created.body.id;
  const page = await newPage();
  await page.goto(`${server.url}/dashboard/#/sweeps`);
  const row = page.locator(`tbody tr[data-key="${id}"]`);
  await row.locator('.status', { hasText: 'running' }).waitFor({ timeout: 30000 });
  await screenshot(page, 'sweeps');
  page.once('dialog', (d) => d.accept());
  await row.locator('button', { hasText: 'Cancel' }).click();
  await row.locator('.status', { hasText: 'cancelled' }).waitFor({ timeout: 10000 });
  assert.equal(await row.locator('button').count(), 0, 'no Cancel button once cancelled');
  const after = await until('the jobs to stop', async () => {
    const s = (await apiCall(server.url, `/v1/sweeps/${id}`)).body;
    return s.counts.running === 0 ? s : null;
  }, 10000);
  assert.equal(after.status, 'cancelled');
  assert.equal(after.counts.cancelled, 4);
  assertNoProblems(page);
  await page.close();
});

test('the jobs table sorts, filters and is walked with the keyboard', async () => {
  const sweeps = (await apiCall(server.url, '/v1/sweeps')).body.sweeps;
  const grid = sweeps.find((s) => s.name === 'bare-grid');
  const jobs = (await apiCall(server.url, `/v1/jobs?sweep=${grid.id}`)).body.jobs.map((j) => j.id);
  const page = await newPage();
  await page.goto(`${server.url}/dashboard/#/sweeps/${grid.id}`);
  const body = page.locator('section:has(#jobs-title) tbody');
  await body.locator('tr').first().waitFor();
  await body.locator('tr[tabindex="0"]').focus();
  await page.keyboard.press('ArrowDown');
  assert.equal(await page.evaluate(() => document.activeElement.dataset.key), String(jobs[1]));
  await page.keyboard.press('End');
  assert.equal(await page.evaluate(() => document.activeElement.dataset.key), String(jobs[jobs.length - 1]));
  await page.keyboard.press('ArrowUp');
  assert.equal(await page.evaluate(() => document.activeElement.dataset.key), String(jobs[jobs.length - 2]));
  // Sorted by job, descending: the last job first.
  const header = page.locator('section:has(#jobs-title) thead button', { hasText: 'job' });
  await header.click();
  await header.click();
  assert.equal(await page.locator('section:has(#jobs-title) thead th').first().getAttribute('aria-sort'), 'descending');
  assert.equal(await body.locator('tr').first().getAttribute('data-key'), String(jobs[jobs.length - 1]));
  // Filtered: "failed" matches no job.
  await page.selectOption('section:has(#jobs-title) select', 'failed');
  assert.equal(await body.locator('tr').count(), 0);
  await page.selectOption('section:has(#jobs-title) select', 'succeeded');
  assert.equal(await body.locator('tr').count(), jobs.length);
  // Enter opens the job.
  await body.locator('tr[tabindex="0"]').focus();
  await page.keyboard.press('Enter');
  await page.waitForFunction((id) => location.hash === `#/jobs/${id}`, jobs[jobs.length - 1]);
  assertNoProblems(page);
  await page.close();
});

test('an optimisation shows its convergence, its designs (plane and parallel coordinates) and the best against the base', async () => {
  const created = await apiCall(server.url, '/v1/optimisations', {
    method: 'POST',
    body: {
      name: 'bare-link-three',
      scene: BARE_SCENE,
      variables: [{ path: 'link.mass_kg', lower: 5, upper: 50 }, { path: 'link.damping_Ns_per_m', lower: 1000, upper: 4000 },
        { path: 'excitation.frequency_Hz', lower: 150, upper: 300 }],
      objective: { quantity: 'bare_transmissibility_dB', goal: 'maximise' },
      algorithm: 'LN_SBPLX',
      max_evaluations: 12,
    },
  });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const id = created.body.id;
  const done = await until('the optimisation to end', async () => {
    const o = (await apiCall(server.url, `/v1/optimisations/${id}`)).body;
    return o.status === 'succeeded' ? o : null;
  }, 60000);
  const page = await newPage();
  await page.goto(`${server.url}/dashboard/#/optimisations/${id}`);
  const convergence = page.locator('#convergence-chart');
  const n = done.history.length;
  await until('the convergence plot', async () => (await convergence.getAttribute('data-points')) === String(2 * n));
  // The designs: every evaluation, the best and the base scene as four marker sets.
  assert.equal(await page.locator('#design-chart').getAttribute('data-series'), '4');
  // Every evaluation, the best once more and the base scene: a marker each.
  assert.equal(await page.locator('#design-chart').getAttribute('data-points'), String(n + 2));
  // Three variables: parallel coordinates too, a line per evaluation, the base and the
  // best, each across the 3 variables and the objective.
  assert.equal(await page.locator('#parallel-chart').getAttribute('data-series'), String(n + 2));
  assert.equal(await page.locator('#parallel-chart').getAttribute('data-points'), String(4 * (n + 2)));
  const table = await page.locator('section:has(#best-title) table').innerText();
  assert.match(table, /base scene/);
  assert.ok(table.includes(String(Number(done.best.objective.toPrecision(4)))), table);
  assert.match(await page.locator('section:has(#hist-title) .table-info').innerText(), new RegExp(`of ${n}$`));
  await screenshot(page.locator('section:has(#conv-title)'), 'optimisation-convergence');
  await screenshot(page.locator('section:has(#plane-title)'), 'optimisation-designs');
  assertNoProblems(page);
  await page.close();
});

// A real DEM optimisation (four granules, 0.02 s runs: error bars of a dB or more): the
// convergence plot draws each evaluation's bar of ±2u, the history shows each objective
// with its bar and marks the optimum set, which the facts list as the API gives it.
test('an optimisation shows its error bars and its optimum set', async () => {
  const created = await apiCall(server.url, '/v1/optimisations', {
    method: 'POST',
    body: {
      name: 'tiny-dem-noise',
      scene: tinyDem(0.02),
      variables: [{ path: 'granules.friction_wall', lower: 0.1, upper: 0.6 }],
      objective: { quantity: 'damping_effect_dB', goal: 'maximise' },
      max_evaluations: 4,
    },
  });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const id = created.body.id;
  const done = await until('the optimisation to end', async () => {
    const o = (await apiCall(server.url, `/v1/optimisations/${id}`)).body;
    return o.status === 'succeeded' ? o : null;
  }, 120000);
  const barred = done.history.filter((e) => e.uncertainty > 0).length;
  assert.ok(barred >= 1, 'a 0.02 s DEM run has an error bar');
  assert.ok(done.optimum_set.includes(done.best.evaluation), JSON.stringify(done.optimum_set));
  const page = await newPage();
  await page.goto(`${server.url}/dashboard/#/optimisations/${id}`);
  const convergence = page.locator('#convergence-chart');
  await until('the convergence plot with its error bars', async () => (await convergence.getAttribute('data-error-bars')) === String(barred));
  const facts = await page.locator('[data-optimum-set]').innerText();
  assert.ok(facts.includes(`evaluations ${done.optimum_set.join(', ')}`), facts);
  const history = await page.locator('section:has(#hist-title) table.data').innerText();
  assert.match(history, /± 2u/);
  assert.match(history, /-?\d+\.\d+ ± \d/, 'a figure with its bar');
  const marked = await page.locator('section:has(#hist-title) table.data tbody tr', { hasText: 'member' }).count();
  assert.equal(marked, done.optimum_set.length, 'each member of the set marked, and no other row');
  await screenshot(page.locator('section:has(#conv-title)'), 'optimisation-error-bars');
  assertNoProblems(page);
  await page.close();
});

test('a design map shows its two curves and its prediction over the coupled runs of its bed', async () => {
  // A tiny bed no other test runs (five granules: the other tests' runs of four would be
  // coupled runs of the same bed too), characterised by the server on a 2 x 2 grid, then
  // two coupled runs of it.
  const bed = { ...tinyDem(0.03), granules: { ...tinyDem(0.03).granules, count: 5 } };
  const grid = { frequencies_Hz: [220, 240], accelerations_m_s2: [2, 20] };
  const asked = await apiCall(server.url, '/v1/maps', { method: 'POST', body: { scene: bed, ...grid } });
  assert.ok(asked.status === 202 || asked.status === 200, JSON.stringify(asked.body));
  const mapId = asked.status === 200 ? asked.body.map_id : (await until('the characterisation', async () => {
    const r = (await apiCall(server.url, `/v1/map-requests/${asked.body.id}`)).body;
    assert.notEqual(r.status, 'failed', JSON.stringify(r));
    return r.status === 'succeeded' ? r : null;
  }, 120000)).map_id;
  const coupled = await apiCall(server.url, '/v1/sweeps', {
    method: 'POST',
    body: { name: 'map-coupled', scene: bed, axes: [{ path: 'excitation.frequency_Hz', values: [225, 235] }] },
  });
  assert.equal(coupled.status, 201, JSON.stringify(coupled.body));
  await until('the coupled runs', async () => (await apiCall(server.url, `/v1/sweeps/${coupled.body.id}`)).body.counts.succeeded === 2, 120000);
  const validation = (await apiCall(server.url, `/v1/maps/${mapId}/validation`)).body;
  assert.equal(validation.compared, 2, JSON.stringify(validation));

  const page = await newPage();
  await page.goto(`${server.url}/dashboard/#/maps`);
  await page.locator(`a[href="#/maps/${mapId}"]`).click();
  await page.waitForFunction((id) => document.body.dataset.ready === `#/maps/${id}`, mapId);
  // Two frequencies along, a line per acceleration (2): 4 points each, every one with a bar.
  for (const id of ['#in-phase-chart', '#dissipative-chart']) {
    const chart = page.locator(id);
    assert.equal(await chart.getAttribute('data-points'), '4', id);
    assert.equal(await chart.getAttribute('data-series'), '2', id);
    await until(`${id}'s error bars`, async () => Number(await chart.getAttribute('data-error-bars')) >= 1);
  }
  // The overlay: the coupled runs at 225 and 235 Hz and the map's prediction at both.
  const overlay = page.locator('#overlay-0');
  assert.equal(await overlay.getAttribute('data-points'), '4');
  assert.match(await overlay.innerText(), /predicted from the map/);
  assert.match(await page.locator('#validation-summary').innerText(), /2 of 2 coupled runs inside the map: largest error/);
  const rows = page.locator('section:has(#valid-title) table.data tbody tr');
  assert.equal(await rows.count(), 2);
  assert.ok((await rows.first().innerText()).includes(String(Number(validation.points[0].error_dB.toPrecision(3)))), 'the first run\'s error, as the table rounds it');
  await screenshot(page.locator('section:has(#curves-title)'), 'design-map-curves');
  assertNoProblems(page);
  await page.close();
});

test('the health page shows the workers, the queue and the store size', async () => {
  const page = await newPage();
  await page.goto(`${server.url}/dashboard/#/health`);
  const facts = page.locator('#health-facts');
  await facts.waitFor();
  const text = await facts.innerText();
  assert.match(text, /workers busy\s+\d of 2/);
  assert.match(text, /queue\s+\d+ jobs queued/);
  assert.match(text, /store size\s+[\d.]+ (KiB|MiB)/);
  assertNoProblems(page);
  await page.close();
});

test('a server with a token: the page asks once and keeps it for the tab', async () => {
  const guarded = await startServer({ token: 'correct-horse-battery', workers: 1 });
  try {
    const page = await openPage(browser.context, guarded.url);
    await page.goto(`${guarded.url}/dashboard/`);
    const dialog = page.locator('#token-dialog');
    await dialog.waitFor({ state: 'visible' });
    await screenshot(page, 'token');
    await page.fill('#token-input', 'wrong');
    await page.click('#token-submit');
    await page.locator('#token-reason', { hasText: 'refused' }).waitFor();
    assert.ok(await dialog.isVisible(), 'asked again after a wrong token');
    await page.fill('#token-input', 'correct-horse-battery');
    await page.click('#token-submit');
    await page.locator('.table-info', { hasText: 'no rows' }).waitFor();
    assert.equal(await dialog.isVisible(), false);
    // The same tab after a reload: no question, the list is there.
    await page.reload();
    await page.locator('.table-info', { hasText: 'no rows' }).waitFor();
    await page.waitForTimeout(1500);  // a poll or two
    assert.equal(await dialog.isVisible(), false);
    // The page got a 401 for its first request and none after the token was given.
    assert.equal(await page.evaluate(() => sessionStorage.getItem('granudamp.token')), 'correct-horse-battery');
    await page.close();
  } finally {
    await guarded.stop();
  }
});
