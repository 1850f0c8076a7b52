// A real granudamp serve on 127.0.0.1 (a free port, a fresh database) and Debian's
// chromium driven by playwright-core, for the dashboard's browser tests.
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync, mkdirSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';

export const BINARY = process.env.GRANUDAMP_BINARY;
export const CHROMIUM = process.env.GRANUDAMP_CHROMIUM || '/usr/bin/chromium';
// Where the tests leave their screenshots (docs/dashboard.md shows them).
export const SCREENSHOTS = process.env.GRANUDAMP_SCREENSHOTS || '';

// Starts `granudamp serve --port 0` and answers {url, stop()} once it prints its address.
// db: an existing store to serve (default: a new one in a fresh directory); extra: more
// arguments of serve.
export async function startServer({ token, workers = 2, db, extra = [] } = {}) {
  if (!BINARY) throw new Error('GRANUDAMP_BINARY must name the granudamp binary');
  const dir = mkdtempSync(join(tmpdir(), 'granudamp-dash-'));
  const args = ['serve', '--db', db || join(dir, 'store.sqlite'), '--host', '127.0.0.1', '--port', '0', '--workers', String(workers)];
  if (token) args.push('--token', token);
  args.push(...extra);
  const child = spawn(BINARY, args, { stdio: ['ignore', 'pipe', 'pipe'] });
  let stderr = '';
  child.stderr.on('data', (d) => { stderr += d; });
  const url = await new Promise((resolve, reject) => {
    let out = '';
    const timer = setTimeout(() => reject(new Error(`the server printed no address in 20 s: ${stderr}`)), 20000);
    child.stdout.on('data', (d) => {
      out += d;
      const m = /serving (http:\/\/[^\s]+)/.exec(out);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    });
    child.on('exit', (code) => { clearTimeout(timer); reject(new Error(`the server exited ${code}: ${stderr}`)); });
  });
  return {
    url,
    dir,
    async stop() {
      if (child.exitCode === null) {
        const exited = new Promise((resolve) => child.on('exit', resolve));
        child.kill('SIGTERM');
        await exited;
      }
      rmSync(dir, { recursive: true, force: true });
    },
  };
}

// A browser with a fresh profile and the flags that keep it off the network, and a page
// at a laptop's size.
export async function startBrowser() {
  const profile = mkdtempSync(join(tmpdir(), 'granudamp-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width: 1280, height: 800 },
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  return {
    context,
    async close() {
      await context.close();
      rmSync(profile, { recursive: true, force: true });
    },
  };
}

// A page that fails the test on any script error or a request to another origin.
export async function openPage(context, origin) {
  const page = await context.newPage();
  page.problems = [];
  page.on('pageerror', (e) => page.problems.push(`page error: ${e.message}`));
  // A refused request (a 400 the test provokes, a 404 for a job without series) is logged by
  // the browser as a console error: those are the API's answers, not the page's faults.
  page.on('console', (m) => { if (m.type() === 'error' && !m.text().startsWith('Failed to load resource')) page.problems.push(`console: ${m.text()}`); });
  page.on('request', (r) => { if (!r.url().startsWith(origin) && !r.url().startsWith('blob:') && !r.url().startsWith('data:')) page.problems.push(`request off the origin: ${r.url()}`); });
  return page;
}

// A PNG of `what` (a page: its viewport; a locator: that element) as SCREENSHOTS/name.png.
export async function screenshot(what, name) {
  if (!SCREENSHOTS) return;
  mkdirSync(SCREENSHOTS, { recursive: true });
  await what.screenshot({ path: join(SCREENSHOTS, `${name}.png`) });
}

// A request to the API from the test (not through the page).
export async function apiCall(base, path, { method = 'GET', body, token } = {}) {
  const headers = { 'Content-Type': 'application/json' };
  if (token) headers.Authorization = `Bearer ${token}`;
  const r = await fetch(base + path, { method, headers, body: method === 'POST' ? JSON.stringify(body ?? {}) : undefined });
  const text = await r.text();
  return { status: r.status, body: text ? JSON.parse(text) : null };
}
