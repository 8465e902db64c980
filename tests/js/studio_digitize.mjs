// Digitizes in kinanim studio, in headless Chromium, as a user does:
//
//   node studio_digitize.mjs URL SCREENSHOT.png QUERY.json
//
// QUERY.json: { "clicks": [[u, v] per marker in order, frame pixels], "drag": [u, v] where
// the second marker is then dragged to, on the same frame } or, with "track": true, the
// markers tracked from the clicks (T) instead of the drag; then it prints { "placed",
// "samples", "frame_after_last", "errors", "foreign" }.
// Clicks each marker in turn on frame 0, steps back to frame 0 (the page moved on after the
// last marker), drags the second marker, undoes and redoes the drag, waits for the save, and
// reloads the page. Prints JSON: { "placed": [the page's own clicks], "dragged": the page's
// drag, "before": samples before reloading, "after": after, "frame_after_last": the frame
// shown after the last click, "errors", "foreign" }.
import { readFileSync } from 'node:fs';
import { guard, launch, trackWithT } from './browser.mjs';

const [url, shotPath, queryPath] = process.argv.slice(2);
if (!url || !shotPath || !queryPath) {
  console.error('usage: node studio_digitize.mjs URL SCREENSHOT.png QUERY.json');
  process.exit(2);
}
const query = JSON.parse(readFileSync(queryPath, 'utf8'));
const browser = await launch('studio_digitize');
try {
  const context = await browser.newContext({ viewport: { width: 1600, height: 1000 }, deviceScaleFactor: 1 });
  const page = await context.newPage();
  const origin = new URL(url).origin;
  const { foreign, errors, pending } = await guard(context, page, (u) => u.startsWith(origin + '/') || u.startsWith('data:') || u.startsWith('blob:'));
  await page.goto(url, { waitUntil: 'load' });
  const shownIs = (k) => page.waitForFunction((k) => window.kinanimStudio && window.kinanimStudio.shown() === k, k, { timeout: 60000 });
  await shownIs(0);
  // A frame pixel → the page's coordinates.
  const at = (u, v) =>
    page.evaluate(([u, v]) => {
      const s = window.kinanimStudio;
      const r = document.getElementById('frame-view').getBoundingClientRect();
      const [cx, cy] = s.toCanvas(u, v);
      return [r.left + cx * s.cssPerCanvas(), r.top + cy * s.cssPerCanvas()];
    }, [u, v]);
  const placed = [];
  for (const [u, v] of query.clicks) {
    const [x, y] = await at(u, v);
    await page.mouse.click(x, y);
    placed.push(await page.evaluate(() => window.kinanimStudio.lastClick()));
  }
  await shownIs(1);
  const frameAfterLast = await page.evaluate(() => window.kinanimStudio.shown());
  await page.keyboard.press('ArrowLeft');
  await shownIs(0);
  if (query.calibrate) {
    // The stick: C, its two ends, its length typed and set; the origin: O and a click.
    const [a, b, o] = query.calibrate.map((p) => p);
    await page.keyboard.press('c');
    const pa = await at(a[0], a[1]);
    await page.mouse.click(pa[0], pa[1]);
    const clickA = await page.evaluate(() => window.kinanimStudio.lastClick());
    const pb = await at(b[0], b[1]);
    await page.mouse.click(pb[0], pb[1]);
    const clickB = await page.evaluate(() => window.kinanimStudio.lastClick());
    await page.fill('#calib-length', String(query.length_m));
    await page.click('#calib-set');
    await page.keyboard.press('o');
    const po = await at(o[0], o[1]);
    await page.mouse.click(po[0], po[1]);
    const clickO = await page.evaluate(() => window.kinanimStudio.lastClick());
    await page.waitForFunction(() => window.kinanimStudio.calibration().report, null, { timeout: 60000 });
    const calibration = await page.evaluate(() => window.kinanimStudio.calibration());
    const label = await page.evaluate(() => document.getElementById('calib-label').textContent);
    await page.screenshot({ path: shotPath, fullPage: true });
    await page.reload({ waitUntil: 'load' });
    await shownIs(0);
    await page.waitForTimeout(300);
    const reloaded = await page.evaluate(() => window.kinanimStudio.calibration());
    console.log(JSON.stringify({ placed, clicks: [clickA, clickB, clickO], calibration, label, reloaded, errors, foreign }));
    process.exit(0);
  }
  if (query.track) {
    // Track from the clicks (T), wait for it and the save.
    const saves = await page.evaluate(() => window.kinanimStudio.saves());
    await trackWithT(page, pending);
    await page.waitForFunction((n) => window.kinanimStudio.saves() > n, saves, { timeout: 60000 });
    await page.waitForTimeout(400);
    const samples = await page.evaluate(() => window.kinanimStudio.samples());
    await page.keyboard.press('ArrowRight');
    await shownIs(1);
    await page.screenshot({ path: shotPath, fullPage: true });
    console.log(JSON.stringify({ placed, samples, frame_after_last: frameAfterLast, errors, foreign }));
    process.exit(0);
  }
  // Drag the second marker from where it was placed.
  const from = await at(query.clicks[1][0], query.clicks[1][1]);
  const to = await at(query.drag[0], query.drag[1]);
  await page.mouse.move(from[0], from[1]);
  await page.mouse.down();
  await page.mouse.move((from[0] + to[0]) / 2, (from[1] + to[1]) / 2, { steps: 4 });
  await page.mouse.move(to[0], to[1], { steps: 4 });
  await page.mouse.up();
  const dragged = await page.evaluate(() => window.kinanimStudio.lastClick());
  const savesBefore = await page.evaluate(() => window.kinanimStudio.saves());
  await page.keyboard.press('Control+z');
  const undone = await page.evaluate(() => window.kinanimStudio.samples());
  await page.keyboard.press('Control+Shift+z');
  await page.waitForFunction((n) => window.kinanimStudio.saves() > n, savesBefore, { timeout: 60000 });
  await page.waitForTimeout(400);
  const before = await page.evaluate(() => window.kinanimStudio.samples());
  await page.screenshot({ path: shotPath, fullPage: true });
  await page.reload({ waitUntil: 'load' });
  await shownIs(0);
  const after = await page.evaluate(() => window.kinanimStudio.samples());
  console.log(JSON.stringify({ placed, dragged, undone, before, after, frame_after_last: frameAfterLast, errors, foreign }));
} finally {
  await browser.close();
}
