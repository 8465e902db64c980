// Steps through a video in kinanim studio, in headless Chromium:
//
//   node studio_step.mjs URL SCREENSHOT.png
//
// Prints JSON: { "first": the frame shown after loading, "steps": [[key, frame shown] …],
// "back_ms": key press to frame shown, stepping back to a frame already seen,
// "info": the page's video info, "errors": [page errors], "foreign": [requests leaving the
// studio's own address] }. Chromium: $CHROMIUM, else `chromium` on PATH. Exits 2 on a usage
// error.
import { guard, launch } from './browser.mjs';

const [url, shotPath] = process.argv.slice(2);
if (!url || !shotPath) {
  console.error('usage: node studio_step.mjs URL SCREENSHOT.png');
  process.exit(2);
}
const browser = await launch('studio_step');
try {
  const context = await browser.newContext({ viewport: { width: 1360, height: 900 }, deviceScaleFactor: 1 });
  const page = await context.newPage();
  const origin = new URL(url).origin;
  const { foreign, errors } = await guard(context, page, (u) => u.startsWith(origin + '/') || u.startsWith('data:') || u.startsWith('blob:'));
  await page.goto(url, { waitUntil: 'load' });
  const shownIs = (k) => page.waitForFunction((k) => window.kinanimStudio && window.kinanimStudio.shown() === k, k, { timeout: 30000 });
  await shownIs(0);
  const first = await page.evaluate(() => window.kinanimStudio.shown());
  const steps = [];
  for (const [key, want] of [['ArrowRight', 1], ['ArrowRight', 2], ['ArrowRight', 3], ['ArrowLeft', 2], ['End', null], ['Home', 0]]) {
    await page.keyboard.press(key);
    if (want !== null) await shownIs(want).catch(() => {});
    else await page.waitForTimeout(1500);
    steps.push([key, await page.evaluate(() => window.kinanimStudio.shown())]);
  }
  // Stepping back to a frame already seen: key press to frame shown.
  await page.keyboard.press('ArrowRight');
  await shownIs(1);
  const t0 = await page.evaluate(() => performance.now());
  await page.keyboard.press('ArrowLeft');
  await shownIs(0);
  const back_ms = (await page.evaluate(() => window.kinanimStudio.shownAt())) - t0;
  const info = await page.evaluate(() => window.kinanimStudio.info());
  await page.screenshot({ path: shotPath, fullPage: true });
  console.log(JSON.stringify({ first, steps, back_ms, info, errors, foreign }));
} finally {
  await browser.close();
}
