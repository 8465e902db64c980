// Opens a kinanim HTML report in headless Chromium and prints what a reader sees, as JSON:
//
//   node page_text.mjs REPORT.html SCREENSHOT.png
//
// {"text": the page's visible text (document.body.innerText), "errors": [page errors],
//  "foreign": [requests other than the file], "kinds": {flexion|theta|alpha: the first angle
//  plot's title after choosing that kind in the "show" switch}}
// Chromium: $CHROMIUM, else `chromium` on PATH. Exits 2 on a usage error.
import { resolve } from 'node:path';
import { pathToFileURL } from 'node:url';
import { guard, launch } from './browser.mjs';

const [htmlPath, shotPath] = process.argv.slice(2);
if (!htmlPath || !shotPath) {
  console.error('usage: node page_text.mjs REPORT.html SCREENSHOT.png');
  process.exit(2);
}
const browser = await launch('page_text');
try {
  const context = await browser.newContext({ viewport: { width: 1360, height: 1000 } });
  const page = await context.newPage();
  const url = pathToFileURL(resolve(htmlPath)).href;
  const { foreign, errors } = await guard(context, page, (u) => u === url || u.startsWith('data:'));
  await page.goto(url, { waitUntil: 'load' });
  await page.waitForTimeout(300);
  const text = await page.evaluate(() => document.body.innerText);
  const kinds = {};
  for (const k of ['theta', 'alpha', 'flexion']) {
    await page.selectOption('#angle-kind', k);
    await page.waitForTimeout(100);
    kinds[k] = await page.evaluate(() => {
      const t = document.querySelector('#angle-plots .plot-title');
      return t ? t.textContent : null;
    });
  }
  await page.screenshot({ path: shotPath, fullPage: true });
  console.log(JSON.stringify({ text, errors, foreign, kinds }));
} finally {
  await browser.close();
}
