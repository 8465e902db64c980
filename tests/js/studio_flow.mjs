// The studio's whole flow in headless Chromium, as a user does it with the mouse and keys:
//
//   node studio_flow.mjs URL SHOTS_DIR QUERY.json
//
// QUERY.json: { "clicks": [[u, v] per marker in order, frame pixels, on frame 0],
//   "drag": { "frame": F, "marker": k, "to": [u, v] }, "stick": [[u, v], [u, v]],
//   "length_m": L, "origin": [u, v] }.
// Clicks the five markers on frame 0; tracks (T); on frame F drags marker k to `to`;
// calibrates (C, the stick's two ends, the length typed, Enter; O, the origin); waits for the
// analysis; exports CSV (E), TRC, C3D and the report; shows the report (R); reloads the page;
// hides the dragged marker on frame F and undoes it (the analysis follows: `follows`, α per
// joint on frame F as shown, hidden, restored);
// then opens a second tab that hides a marker, and makes a change in the first, which is
// warned that it replaces the second tab's save. Screenshots in SHOTS_DIR. Prints JSON:
// { frame_per_css, placed, dragged, listed (each marker's provenance on frame F as the list
//   shows it), stick, origin, analysis (the page's), exports, before, after (samples),
//   calibration_before, calibration_after, second_tab, warning, final, errors, foreign }.
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { guard, launch, trackWithT } from './browser.mjs';

const [url, shots, queryPath] = process.argv.slice(2);
if (!url || !shots || !queryPath) {
  console.error('usage: node studio_flow.mjs URL SHOTS_DIR QUERY.json');
  process.exit(2);
}
const query = JSON.parse(readFileSync(queryPath, 'utf8'));
const browser = await launch('studio_flow');
try {
  const context = await browser.newContext({ viewport: { width: 1600, height: 1200 }, deviceScaleFactor: 1 });
  const page = await context.newPage();
  const origin = new URL(url).origin;
  const { foreign, errors, pending } = await guard(context, page, (u) => u.startsWith(origin + '/') || u.startsWith('data:') || u.startsWith('blob:'));
  await page.goto(url, { waitUntil: 'load' });
  const shownIs = (p, k) => p.waitForFunction((k) => window.kinanimStudio && window.kinanimStudio.shown() === k, k, { timeout: 60000 });
  const call = (p, name) => p.evaluate((name) => window.kinanimStudio[name](), name);
  const savedAfter = async (p, n) => {
    await p.waitForFunction((n) => window.kinanimStudio.saves() > n, n, { timeout: 30000 });
    await p.evaluate(() => window.kinanimStudio.flush());
  };
  // A frame pixel → the page's coordinates.
  const at = (p, u, v) =>
    p.evaluate(([u, v]) => {
      const s = window.kinanimStudio;
      const r = document.getElementById('frame-view').getBoundingClientRect();
      const [cx, cy] = s.toCanvas(u, v);
      return [r.left + cx * s.cssPerCanvas(), r.top + cy * s.cssPerCanvas()];
    }, [u, v]);
  const click = async (p, u, v) => {
    const [x, y] = await at(p, u, v);
    await p.mouse.click(x, y);
    return call(p, 'lastClick');
  };
  await shownIs(page, 0);

  // 1. The five markers on frame 0, then back to it and track.
  const framePerCss = await call(page, 'framePerCss');
  const placed = [];
  for (const [u, v] of query.clicks) placed.push(await click(page, u, v));
  await shownIs(page, 1);
  await page.keyboard.press('ArrowLeft');
  await shownIs(page, 0);
  let saves = await call(page, 'saves');
  await trackWithT(page, pending);
  await savedAfter(page, saves);

  // 2. On frame F, drag one marker where it belongs.
  await page.keyboard.press('g');
  await page.keyboard.type(String(query.drag.frame));
  await page.keyboard.press('Enter');
  await shownIs(page, query.drag.frame);
  const name = (await call(page, 'markers'))[query.drag.marker];
  const s = (await call(page, 'samples'))[name][String(query.drag.frame)];
  const from = await at(page, s[0], s[1]);
  const to = await at(page, query.drag.to[0], query.drag.to[1]);
  saves = await call(page, 'saves');
  await page.mouse.move(from[0], from[1]);
  await page.mouse.down();
  await page.mouse.move((from[0] + to[0]) / 2, (from[1] + to[1]) / 2, { steps: 3 });
  await page.mouse.move(to[0], to[1], { steps: 3 });
  await page.mouse.up();
  const dragged = await call(page, 'lastClick');
  await savedAfter(page, saves);
  // What the marker list says of each sample on this frame.
  const listed = await page.evaluate(() => Object.fromEntries([...document.querySelectorAll('#marker-list li, #ball-list li')].map((li) => [li.dataset.name, li.dataset.src])));
  await page.screenshot({ path: join(shots, 'corrected.png') });

  // 3. Calibrate: the stick's two ends and its length, then the origin.
  await page.keyboard.press('c');
  const stick = [await click(page, ...query.stick[0]), await click(page, ...query.stick[1])];
  await page.keyboard.press('l');
  await page.keyboard.press('Control+a');
  await page.keyboard.type(String(query.length_m));
  await page.keyboard.press('Enter');
  saves = await call(page, 'saves');
  await page.keyboard.press('o');
  const originClick = await click(page, ...query.origin);
  await savedAfter(page, saves);
  await page.waitForFunction(() => { const a = window.kinanimStudio.analysis(); return a && !a.error && a.release; }, null, { timeout: 30000 });
  const analysis = await call(page, 'analysis');
  await page.screenshot({ path: join(shots, 'analysed.png'), fullPage: true });

  // 4. Export: CSV by its key, the others by their buttons; the report shown in the app.
  // E: the CSV; the buttons: TRC and C3D; Shift+E: all four again.
  await page.keyboard.press('e');
  await page.waitForFunction(() => window.kinanimStudio.exports().length === 1, null, { timeout: 30000 });
  for (const [k, f] of [[2, 'trc'], [3, 'c3d']]) {
    await page.click('#export-' + f);
    await page.waitForFunction((k) => window.kinanimStudio.exports().length === k, k, { timeout: 60000 });
  }
  await page.keyboard.press('Shift+E');
  await page.waitForFunction(() => window.kinanimStudio.exports().length === 7, null, { timeout: 90000 });
  const exports = await call(page, 'exports');
  await page.keyboard.press('r');
  await page.waitForFunction(() => window.kinanimStudio.reports() > 0, null, { timeout: 60000 });
  const reportFrame = page.frame({ url: /\/api\/report/ });
  await reportFrame.waitForFunction(() => document.querySelector('canvas'), null, { timeout: 30000 });
  const reportText = await reportFrame.evaluate(() => document.body.innerText);
  await page.screenshot({ path: join(shots, 'report.png'), fullPage: true });
  await page.keyboard.press('?');
  const helpShown = await page.evaluate(() => !document.getElementById('help').hidden);
  await page.screenshot({ path: join(shots, 'shortcuts.png') });
  await page.keyboard.press('Escape');

  // 5. Reload: the same markers, calibration and analysis.
  const before = await call(page, 'samples');
  const calibrationBefore = await call(page, 'calibration');
  await page.reload({ waitUntil: 'load' });
  await shownIs(page, 0);
  const after = await call(page, 'samples');
  const calibrationAfter = await call(page, 'calibration');
  const analysisAfter = await call(page, 'analysis');

  // The analysis follows the markers: the elbow hidden on frame F takes its angles with it,
  // and undo brings them back.
  await page.keyboard.press('g');
  await page.keyboard.type(String(query.drag.frame));
  await page.keyboard.press('Enter');
  await shownIs(page, query.drag.frame);
  await page.keyboard.press(String(query.drag.marker + 1));
  saves = await call(page, 'saves');
  await page.keyboard.press('h');
  await savedAfter(page, saves);
  const hidden = await call(page, 'analysis');
  saves = await call(page, 'saves');
  await page.keyboard.press('Control+z');
  await savedAfter(page, saves);
  const restored = await call(page, 'analysis');
  const atFrame = (a) => a.alpha_deg.map((s) => s[query.drag.frame]);
  const follows = { shown: atFrame(analysisAfter), hidden: atFrame(hidden), restored: atFrame(restored) };
  await page.keyboard.press('Home');
  await shownIs(page, 0);

  // 6. Two tabs: the second hides the current marker on frame 0 and saves; the first then
  // moves on and places a marker: its save replaces the second's, with a warning.
  const second = await context.newPage();
  second.on('pageerror', (e) => errors.push('second tab: ' + e.message));
  await second.goto(url, { waitUntil: 'load' });
  await shownIs(second, 0);
  let saves2 = await call(second, 'saves');
  await second.keyboard.press('h');
  await savedAfter(second, saves2);
  const secondTab = { revision: await call(second, 'revision'), samples: await call(second, 'samples'), warning: await call(second, 'warning') };
  await page.bringToFront();
  saves = await call(page, 'saves');
  await page.keyboard.press('5');
  await page.keyboard.press('h');
  await savedAfter(page, saves);
  const warning = await call(page, 'warning');
  const warnText = await page.evaluate(() => document.getElementById('save-state').textContent);
  await page.screenshot({ path: join(shots, 'two_tabs.png') });
  const final = { revision: await call(page, 'revision'), samples: await call(page, 'samples') };
  console.log(JSON.stringify({
    frame_per_css: framePerCss, placed, dragged, listed, stick, origin: originClick, analysis, analysis_after: analysisAfter, exports,
    report_text: reportText.slice(0, 4000), follows, help_shown: helpShown,
    before, after, calibration_before: calibrationBefore, calibration_after: calibrationAfter,
    second_tab: secondTab, warning, warn_text: warnText, final, errors, foreign,
  }));
} finally {
  await browser.close();
}
