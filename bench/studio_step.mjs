// kinanim studio, stepping through frames: from the key press to the frame drawn on the page's
// canvas, and to the browser's next animation frame after it, in headless Chromium.
//
//   node bench/studio_step.mjs URL FRAMES
//
// Waits until the studio has decoded the video's last frame (so every step is "after the first
// decode"), then presses → through the frames the page has not yet loaded, then ← back
// through them (loaded: the page keeps them). Prints the median and worst of each.
import { guard, launch } from '../tests/js/browser.mjs';

const [url, framesArg] = process.argv.slice(2);
const frames = Number(framesArg);
if (!url || !(frames > 2)) {
  console.error('usage: node bench/studio_step.mjs URL FRAMES');
  process.exit(2);
}
const browser = await launch('studio_step');
try {
  const context = await browser.newContext({ viewport: { width: 1600, height: 1000 }, deviceScaleFactor: 1 });
  const page = await context.newPage();
  const origin = new URL(url).origin;
  const { errors } = await guard(context, page, (u) => u.startsWith(origin + '/') || u.startsWith('data:') || u.startsWith('blob:'));
  await page.goto(url, { waitUntil: 'load' });
  await page.waitForFunction(() => window.kinanimStudio && window.kinanimStudio.shown() === 0, null, { timeout: 120000 });
  const info = await page.evaluate(() => window.kinanimStudio.info());
  // The last frame answers once every frame is decoded.
  await page.evaluate(async (info) => {
    await fetch('/api/frame?path=' + encodeURIComponent(info.path) + '&index=' + (info.frames - 1));
  }, info);
  const step = (key, want) =>
    page.evaluate(
      ({ key, want }) =>
        new Promise((resolve) => {
          const t0 = performance.now();
          document.dispatchEvent(new KeyboardEvent('keydown', { key, bubbles: true }));
          const poll = () => {
            if (window.kinanimStudio.shown() === want) {
              const drawn = window.kinanimStudio.shownAt() - t0;
              requestAnimationFrame(() => resolve([drawn, performance.now() - t0]));
            } else setTimeout(poll, 0);
          };
          poll();
        }),
      { key, want }
    );
  const n = Math.min(frames, info.frames) - 1;
  const forward = [];
  for (let k = 1; k <= n; k++) forward.push(await step('ArrowRight', k));
  const back = [];
  for (let k = n - 1; k >= 0; k--) back.push(await step('ArrowLeft', k));
  const stats = (xs, i) => {
    const v = xs.map((x) => x[i]).sort((a, b) => a - b);
    return { median_ms: +v[Math.floor(v.length / 2)].toFixed(1), worst_ms: +v[v.length - 1].toFixed(1) };
  };
  console.log(JSON.stringify({
    video: info,
    steps: forward.length,
    forward_drawn: stats(forward, 0),
    forward_next_frame: stats(forward, 1),
    back_drawn: stats(back, 0),
    back_next_frame: stats(back, 1),
    errors,
  }));
} finally {
  await browser.close();
}
