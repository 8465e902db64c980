// What the Chromium test scripts share: finding Chromium, launching it headless and offline,
// and failing any request that leaves what the page may load.
import { existsSync } from 'node:fs';
import { delimiter, join } from 'node:path';
import { chromium } from 'playwright-core';

// $CHROMIUM, else `chromium` or `chromium-browser` on PATH, else null.
export function findChromium() {
  if (process.env.CHROMIUM) return process.env.CHROMIUM;
  for (const dir of (process.env.PATH || '').split(delimiter)) {
    for (const name of ['chromium', 'chromium-browser']) {
      const p = join(dir, name);
      if (existsSync(p)) return p;
    }
  }
  return null;
}

// Headless Chromium with nothing of its own on the network; exits 2 (a usage error) without it.
export async function launch(script) {
  const executablePath = findChromium();
  if (!executablePath) {
    console.error(script + ': no chromium on PATH (set CHROMIUM)');
    process.exit(2);
  }
  return chromium.launch({
    executablePath,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
      '--disable-sync', '--no-first-run', '--disable-default-apps', '--disable-extensions',
      '--metrics-recording-only', '--no-default-browser-check'],
  });
}

// Every request of `context` that `allowed(url)` refuses fails and is listed in the array
// returned; the page's errors and console errors are listed in `errors`.
export async function guard(context, page, allowed) {
  const foreign = [];
  const errors = [];
  // Requests sent and not yet answered, with when they were sent: what a hang waits for.
  const pending = new Map();
  page.on('request', (r) => pending.set(r, Date.now()));
  page.on('requestfinished', (r) => pending.delete(r));
  page.on('requestfailed', (r) => pending.delete(r));
  page.on('pageerror', (e) => errors.push('page error: ' + e.message));
  page.on('console', (m) => { if (m.type() === 'error') errors.push('console error: ' + m.text()); });
  await context.route('**/*', (route) => {
    const u = route.request().url();
    if (allowed(u)) return route.continue();
    foreign.push(u);
    return route.abort();
  });
  return { foreign, errors, pending };
}

// Presses T and waits until the page has tracked; fails with the page's own words, or, when
// nothing answers, with the requests still waiting (method, path, seconds).
export async function trackWithT(page, pending) {
  await page.keyboard.press('t');
  try {
    await page.waitForFunction(() => window.kinanimStudio.tracks() > 0 || /^(not tracked|click every)/.test(document.getElementById('status').textContent), null, { timeout: 300000 });
  } catch (e) {
    const now = Date.now();
    const waiting = [...pending].map(([r, t]) => r.method() + ' ' + new URL(r.url()).pathname + new URL(r.url()).search + ' ' + ((now - t) / 1000).toFixed(0) + ' s');
    throw new Error('no track after 300 s; the page says ' + JSON.stringify(await page.evaluate(() => document.getElementById('status').textContent)) + '; waiting: ' + waiting.join('; '));
  }
  if (!(await page.evaluate(() => window.kinanimStudio.tracks() > 0))) {
    throw new Error('the page did not track: ' + (await page.evaluate(() => document.getElementById('status').textContent)));
  }
}
