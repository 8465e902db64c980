// Reads what kinanim's report draws where a trial's video lies under its figure, in headless
// Chromium:
//
//   node video_backdrop.mjs REPORT.html SCREENSHOT.png QUERY.json
//
// QUERY.json: { "trial": name, "frame": the trial's own frame index to show,
//               "points": [[x, y, z], …] lab metres }.
// Prints JSON: { "toggle": whether the "video" switch is there, "frame": the trial frame shown,
//   "on": [[r, g, b] per point, the canvas with the video shown], "off": [… with it switched
//   off], "errors": [page errors], "foreign": [requests other than the file and data URIs] }.
// Saves the viewer's screenshot with the video on. Chromium: $CHROMIUM, else `chromium` on
// PATH. Exits 2 on a usage error.
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { pathToFileURL } from 'node:url';
import { guard, launch } from './browser.mjs';

const [htmlPath, shotPath, queryPath] = process.argv.slice(2);
if (!htmlPath || !shotPath || !queryPath) {
  console.error('usage: node video_backdrop.mjs REPORT.html SCREENSHOT.png QUERY.json');
  process.exit(2);
}
const query = JSON.parse(readFileSync(queryPath, 'utf8'));
const browser = await launch('video_backdrop');
try {
  const context = await browser.newContext({ viewport: { width: 1360, height: 1000 }, deviceScaleFactor: 1 });
  const page = await context.newPage();
  const url = pathToFileURL(resolve(htmlPath)).href;
  const { foreign, errors } = await guard(context, page, (u) => u === url || u.startsWith('data:'));
  await page.goto(url, { waitUntil: 'load' });
  const toggle = (await page.locator('#show-video').count()) === 1;
  const shown = await page.evaluate((q) => {
    const v = window.kinanimViewer;
    v.select([q.trial]);
    for (let g = 0; g < v.nFrames(); g++) {
      v.setFrame(g);
      if (v.trialFrame(q.trial) === q.frame) return q.frame;
    }
    return null;
  }, query);
  // The frame's image decodes asynchronously; the viewer redraws when it has.
  await page.waitForTimeout(500);
  const read = () =>
    page.evaluate((points) => {
      const canvas = document.getElementById('viewer');
      const ctx = canvas.getContext('2d');
      const k = canvas.width / canvas.getBoundingClientRect().width;
      return points.map((p) => {
        const [x, y] = window.kinanimViewer.canvasPoint(p);
        const d = ctx.getImageData(Math.floor(x * k), Math.floor(y * k), 1, 1).data;
        return [d[0], d[1], d[2]];
      });
    }, query.points);
  const on = await read();
  await page.locator('#viewer').screenshot({ path: shotPath });
  let off = [];
  if (toggle) {
    await page.uncheck('#show-video');
    off = await read();
  }
  console.log(JSON.stringify({ toggle, frame: shown, on, off, errors, foreign }));
} finally {
  await browser.close();
}
