// The dashboard attached to a store that other processes are writing to (docs/dashboard.md
// "A store under load"): a real `granudamp serve` on the store, a real `granudamp sweep
// --workers 4` running tiny DEM jobs into the same file, a real `granudamp export` of the
// store again and again while they run, and a real headless chromium polling the sweep's
// page. SQLite answers "database is locked" (SQLITE_BUSY) to a connection that gives up
// waiting for another's lock; the Optuna dashboard failed exactly so on SQLite. Here no
// answer the page receives, no line of the page, and nothing the sweep or the exports
// print may say so, and every answer the page gets is below 500.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { BINARY, startServer, startBrowser, openPage } from './harness.js';

// Four 6 mm granules for 0.06 s (9 cycles at 150 Hz): a real DEM job,
// settle and excitation, of about a second; 120 of them keep four workers writing
// (claims, progress, leases, results) for ten seconds and more on two cores.
const tinyDem = {
  kind: 'damper',
  link: { damping_Ns_per_m: 2676.485 },
  excitation: { frequency_Hz: 230, acceleration_m_s2: 1 },
  granules: { count: 4, diameter_m: 0.006, restitution: 0.04 },
  numerics: { duration_s: 0.06, settle_max_s: 0.005, steady_state_cycles: 2 },
};

const LOCKED = /database is locked|SQLITE_BUSY/i;

// A child process and what it printed; `done` resolves to its exit code.
function run(args) {
  const child = spawn(BINARY, args, { stdio: ['ignore', 'pipe', 'pipe'] });
  let output = '';
  child.stdout.on('data', (d) => { output += d; });
  child.stderr.on('data', (d) => { output += d; });
  let exitCode = null;
  const done = new Promise((resolve) => child.on('exit', (code) => { exitCode = code; resolve(code); }));
  return { child, done, output: () => output, exited: () => exitCode !== null };
}

let server, browser;
after(async () => {
  if (browser) await browser.close();
  if (server) await server.stop();
});

test('the sweep page of a store four workers and an export are writing to and reading never sees "database is locked"', async () => {
  server = await startServer({ workers: 1 });
  browser = await startBrowser();
  const db = join(server.dir, 'store.sqlite');
  const sweepFile = join(server.dir, 'load.json');
  writeFileSync(sweepFile, JSON.stringify({
    name: 'under-load',
    scene: tinyDem,
    axes: [{ path: 'excitation.frequency_Hz', start: 150, stop: 300, num: 30 }],
    repeats: 4,
  }));
  // The same sweep alone first, into a store of its own: how long the workers take when
  // nothing else reads the file (a figure to state the share by, not an assertion).
  let started = Date.now();
  const alone = run(['sweep', sweepFile, '--db', join(server.dir, 'alone.sqlite'), '--workers', '4']);
  assert.equal(await alone.done, 0, `granudamp sweep alone: ${alone.output()}`);
  const alone_s = (Date.now() - started) / 1000;

  // The load: the sweep, then (on a machine fast enough that it ends before the page has
  // asked ten times) further rounds of new jobs into the same store, so that the page is
  // always read under the workers' writes and the count below does not hang on the
  // machine's speed. Each round shifts the frequencies, so no job is reused.
  const sweepFileOf = (round) => {
    if (round === 0) return sweepFile;
    const file = join(server.dir, `load-${round}.json`);
    writeFileSync(file, JSON.stringify({
      name: `under-load-${round}`,
      scene: tinyDem,
      axes: [{ path: 'excitation.frequency_Hz', start: 150 + round, stop: 300 + round, num: 30 }],
      repeats: 4,
    }));
    return file;
  };
  started = Date.now();
  let sweep = run(['sweep', sweepFile, '--db', db, '--workers', '4']);

  // The sweep as the server sees it, once the sweep command has queued it.
  let id;
  const end = Date.now() + 60000;
  while (!id) {
    const r = await fetch(`${server.url}/v1/sweeps`);
    const listed = (await r.json()).sweeps.find((s) => s.name === 'under-load');
    if (listed) id = listed.id;
    else if (sweep.exited() || Date.now() > end) throw new Error(`the sweep was not queued: ${sweep.output()}`);
    else await new Promise((r) => setTimeout(r, 100));
  }

  const page = await openPage(browser.context, server.url);
  const answers = [];  // every answer the page got: status, url, whether it said "locked"
  let loaded = true;   // whether workers were writing when the answer came
  page.on('response', async (response) => {
    const entry = { status: response.status(), url: response.url(), locked: false, loaded };
    answers.push(entry);
    try {
      entry.locked = LOCKED.test(await response.text());
    } catch {
      // a body the page dropped (a navigation away): its status is still counted
    }
  });
  await page.goto(`${server.url}/dashboard/#/sweeps/${id}`);

  // Exports of the whole store, one after another, for as long as the sweeps run.
  const exports = [];
  let running = true;
  const exporting = (async () => {
    for (let n = 0; running; ++n) {
      const e = run(['export', '--db', db, '--out', join(server.dir, `export-${n % 2}.jsonl`)]);
      exports.push({ code: await e.done, output: e.output() });
    }
  })();

  const polledUnderLoad = () => answers.filter((a) => a.loaded && a.url.includes('/v1/')).length;
  const sweeps = [];
  let sweepCode = await sweep.done;
  sweeps.push({ code: sweepCode, output: sweep.output() });
  const loaded_s = (Date.now() - started) / 1000;
  for (let round = 1; sweepCode === 0 && polledUnderLoad() < 10 && round < 8; ++round) {
    sweep = run(['sweep', sweepFileOf(round), '--db', db, '--workers', '4']);
    sweepCode = await sweep.done;
    sweeps.push({ code: sweepCode, output: sweep.output() });
  }
  loaded = false;
  running = false;
  await exporting;
  // The page sees the end: the status it polls for says succeeded.
  await page.locator('#sweep-status', { hasText: 'succeeded' }).waitFor({ timeout: 60000 });
  const pageText = await page.locator('body').innerText();
  await page.close();

  for (const s of sweeps) {
    assert.equal(s.code, 0, `granudamp sweep: ${s.output}`);
    assert.doesNotMatch(s.output, LOCKED);
  }
  assert.ok(exports.length >= 2, `only ${exports.length} exports ran while the sweeps ran`);
  for (const e of exports) {
    assert.equal(e.code, 0, `granudamp export: ${e.output}`);
    assert.doesNotMatch(e.output, LOCKED);
  }
  const polled = polledUnderLoad();
  assert.ok(polled >= 10, `the page asked the API only ${polled} times while workers wrote (${sweeps.length} sweeps)`);
  assert.deepEqual(answers.filter((a) => a.status >= 500 || a.locked), [],
    'no answer the page got was a 5xx or said the database was locked');
  assert.doesNotMatch(pageText, LOCKED);
  assert.deepEqual(page.problems, [], 'no script error and no request off the origin');
  console.log(`[ figures ] ${polled} API answers to the page under load, ${exports.length} exports, ` +
    `${sweeps.length} sweep(s); 4 workers ran the first 120 tiny DEM jobs in ${loaded_s.toFixed(1)} s (alone: ${alone_s.toFixed(1)} s, ` +
    `${(100 * (loaded_s / alone_s - 1)).toFixed(0)} % longer)`);
});
