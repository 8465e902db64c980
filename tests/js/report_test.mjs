// Drives kinanim's HTML report in headless Chromium and checks that it works.
//
//   node report_test.mjs REPORT.html SCREENSHOT.png [PROJECTIONS.json]
//
// PROJECTIONS.json (written by the Rust test from kinanim_render::scene::ViewAngle): a list of
// { yaw_deg, pitch_deg, p: [x, y, z], want: [right, up] }; the page's projection must give
// the program's to 1e-12 m.
//
// Chromium: $CHROMIUM, else `chromium` or `chromium-browser` on PATH. Nothing may be fetched:
// every request that is not the report's own file fails the test. Checks that playing advances
// the frame counter, the canvas and the plot cursors; that the keys and the slider move the
// frame; that the picker decides what is drawn; and that the page reports no error. Saves a
// full-page screenshot. Exits 1 with a message on a failed check, 2 on a usage error.
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { pathToFileURL } from 'node:url';
import { launch } from './browser.mjs';

const [htmlPath, shotPath, projectionsPath] = process.argv.slice(2);
if (!htmlPath || !shotPath) {
  console.error('usage: node report_test.mjs REPORT.html SCREENSHOT.png');
  process.exit(2);
}

const failures = [];
const check = (ok, what) => {
  if (ok) console.log('ok   ' + what);
  else {
    console.log('FAIL ' + what);
    failures.push(what);
  }
};
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
// The viewer's canvas saved beside the full-page screenshot, as NAME_WHAT.png.
async function shootViewer(page, what) {
  const path = shotPath.replace(/\.png$/i, '') + '_' + what + '.png';
  await page.locator('#viewer').screenshot({ path });
  console.log('screenshot: ' + path);
}

const browser = await launch('report_test');

let exitCode = 0;
try {
  const context = await browser.newContext({ viewport: { width: 1360, height: 1000 }, deviceScaleFactor: 1 });
  const page = await context.newPage();
  const errors = [];
  const foreign = [];
  page.on('pageerror', (e) => errors.push('page error: ' + e.message));
  page.on('console', (m) => {
    if (m.type() === 'error') errors.push('console error: ' + m.text());
  });
  const url = pathToFileURL(resolve(htmlPath)).href;
  // Nothing but the report itself may load.
  await context.route('**/*', (route) => {
    const u = route.request().url();
    if (u === url || u.startsWith('data:')) return route.continue();
    foreign.push(u);
    return route.abort();
  });
  await page.goto(url, { waitUntil: 'load' });

  const state = () =>
    page.evaluate(() => {
      const canvas = document.getElementById('viewer');
      const cursor = document.querySelector('.cursor');
      return {
        label: document.getElementById('frame-label').textContent,
        frame: window.kinanimViewer.frame(),
        n: window.kinanimViewer.nFrames(),
        playing: window.kinanimViewer.isPlaying(),
        pixels: canvas.toDataURL(),
        cursor: cursor ? Number(cursor.getAttribute('x1')) : NaN,
        visible: window.kinanimViewer.visibleTrials(),
        traces: document.querySelectorAll('#angle-plots .trace').length,
        plots: document.querySelectorAll('#angle-plots svg').length,
      };
    });

  check(await page.evaluate(() => typeof window.kinanimViewer === 'object'), 'the viewer starts (window.kinanimViewer)');
  const s0 = await state();
  check(/^frame 1 \/ \d+ · t = [−-]?\d+\.\d{3} s$/.test(s0.label), `the frame counter reads "${s0.label}"`);
  check(s0.n > 10, `the timeline has ${s0.n} frames`);
  check(s0.plots >= 1, `${s0.plots} angle plots`);
  check(s0.visible.length >= 1, `throws shown at start: ${s0.visible.join(', ')}`);
  check(s0.traces === s0.plots * s0.visible.length, `one trace per shown throw per plot (${s0.traces})`);
  const rows = await page.locator('#release-table tbody tr').count();
  const boxes = await page.locator('#picker input[type=checkbox][data-trial]').count();
  check(rows === 30 && boxes === 30, `30 rows in the release table (${rows}) and 30 checkboxes (${boxes})`);

  // Play, wait, pause: the frame, the picture and the cursors move.
  await page.click('#play');
  await sleep(900);
  const s1 = await state();
  check(s1.playing, 'playing after pressing play');
  check(s1.frame > s0.frame, `the frame advances while playing (${s0.frame} → ${s1.frame})`);
  check(s1.label !== s0.label, `the frame counter changes ("${s1.label}")`);
  check(s1.pixels !== s0.pixels, 'the canvas changes while playing');
  check(s1.cursor !== s0.cursor && Number.isFinite(s1.cursor), `the plot cursor moves (${s0.cursor} → ${s1.cursor})`);
  await page.click('#play');
  const s2 = await state();
  await sleep(300);
  const s3 = await state();
  check(!s3.playing && s3.frame === s2.frame, 'pause stops the frame');

  // Speed: at 2× the frame advances about twice as fast as at 0.5×.
  const rateAt = async (value) => {
    await page.selectOption('#speed', value);
    await page.evaluate(() => window.kinanimViewer.setFrame(0));
    await page.click('#play');
    await sleep(600);
    const f = await page.evaluate(() => window.kinanimViewer.frame());
    await page.click('#play');
    return f;
  };
  const slow = await rateAt('0.5');
  const fast = await rateAt('2');
  check(fast > slow * 2, `2× plays faster than 0.5× (${fast} vs ${slow} frames in 0.6 s)`);
  await page.selectOption('#speed', '1');

  // Keys: → and ← step, space plays and pauses.
  await page.evaluate(() => window.kinanimViewer.setFrame(10));
  await page.locator('body').click({ position: { x: 5, y: 5 } });
  await page.keyboard.press('ArrowRight');
  await page.keyboard.press('ArrowRight');
  await page.keyboard.press('ArrowLeft');
  check((await page.evaluate(() => window.kinanimViewer.frame())) === 11, '→ → ← steps to frame 11');
  await page.keyboard.press(' ');
  check(await page.evaluate(() => window.kinanimViewer.isPlaying()), 'space plays');
  await page.keyboard.press(' ');
  check(!(await page.evaluate(() => window.kinanimViewer.isPlaying())), 'space pauses');

  // The slider sets the frame.
  await page.locator('#frame').fill('20');
  check((await page.evaluate(() => window.kinanimViewer.frame())) === 20, 'the slider sets frame 20');

  // The picker: none, then one throw, then the first block.
  await page.evaluate(() => window.kinanimViewer.setFrame(30));
  await page.click('#pick-none');
  const empty = await state();
  check(empty.visible.length === 0 && empty.traces === 0, 'after "none" no throw is shown or plotted');
  await page.check('#picker input[data-trial="trial_005"]');
  const one = await state();
  check(one.visible.length === 1 && one.visible[0] === 'trial_005', `checking trial_005 shows it (${one.visible})`);
  check(one.pixels !== empty.pixels, 'the picked throw appears in the drawing');
  check(one.traces === one.plots, 'and in every angle plot');
  await page.check('#picker input[data-trial="trial_012"]');
  const two = await state();
  check(two.visible.length === 2 && two.pixels !== one.pixels, 'a second throw is overlaid');
  await page.uncheck('#picker input[data-trial="trial_005"]');
  check((await state()).visible.join() === 'trial_012', 'unchecking removes a throw');
  await page.click('#pick-first-block');
  const block = await state();
  check(block.visible.length === 30, `"first block" shows its 30 throws (${block.visible.length})`);
  await page.click('#release-table tbody tr[data-trial="trial_003"]');
  check((await state()).visible.length === 29, 'clicking a table row toggles its throw');

  // A view worth looking at: two early and two late throws just after release.
  await page.evaluate(() => {
    window.kinanimViewer.select(['trial_001', 'trial_002', 'trial_029', 'trial_030']);
    for (let g = 0; g < window.kinanimViewer.nFrames(); g++) {
      window.kinanimViewer.setFrame(g);
      if (window.kinanimViewer.time() >= 0.2) break;
    }
  });
  await page.screenshot({ path: shotPath, fullPage: true });
  console.log('screenshot: ' + shotPath);

  // The thrower's view zooms in.
  const whole = await state();
  await page.selectOption('#zoom', 'thrower');
  const near = await state();
  check(near.pixels !== whole.pixels, 'the "thrower" view zooms the drawing');
  await shootViewer(page, 'thrower');
  await page.selectOption('#zoom', 'scene');

  // The view rotation is a view parameter: the page projects the program's points as the
  // program does.
  if (projectionsPath) {
    const cases = JSON.parse(readFileSync(projectionsPath, 'utf8'));
    const worst = await page.evaluate((cases) => {
      let worst = 0;
      for (const c of cases) {
        window.kinanimViewer.setViewAngle(c.yaw_deg, c.pitch_deg);
        const q = window.kinanimViewer.project(c.p);
        worst = Math.max(worst, Math.abs(q[0] - c.want[0]), Math.abs(q[1] - c.want[1]));
      }
      return worst;
    }, cases);
    // 1e-12 m: the same formula in two languages, a few roundings of 1e-16 each on metres.
    check(cases.length > 0 && worst <= 1e-12, `the page projects ${cases.length} points as the program does (worst ${worst} m)`);
  }
  await page.selectOption('#view-angle', 'behind');
  const oblique = await state();
  check(oblique.pixels !== whole.pixels, 'the view from behind and above redraws the scene');
  await shootViewer(page, 'oblique');
  await page.selectOption('#view-angle', 'side');
  check((await state()).pixels === whole.pixels, 'back to the side view, the same picture');

  // Dragging turns the view: 40 px right and 20 px down from the side view is yaw −20°,
  // pitch +10° (half a degree per CSS pixel).
  const box = await page.locator('#viewer').boundingBox();
  const [cx, cy] = [box.x + box.width / 2, box.y + box.height / 2];
  await page.mouse.move(cx, cy);
  await page.mouse.down();
  await page.mouse.move(cx + 20, cy + 10, { steps: 3 });
  await page.mouse.move(cx + 40, cy + 20, { steps: 3 });
  await page.mouse.up();
  const dragged = await page.evaluate(() => window.kinanimViewer.viewAngle());
  const said = await page.evaluate(() => document.getElementById('view-angle').value);
  check(Math.abs(dragged.yaw_deg + 20) < 1e-9 && Math.abs(dragged.pitch_deg - 10) < 1e-9 && said === 'dragged',
    `dragging turns the view (yaw ${dragged.yaw_deg}°, pitch ${dragged.pitch_deg}°, the select says ${said})`);
  const turned = await state();
  check(turned.pixels !== whole.pixels, 'the dragged view redraws the scene');
  await shootViewer(page, 'dragged');
  await page.selectOption('#view-angle', 'side');
  check((await state()).pixels === whole.pixels, 'a preset after a drag: the side view again');

  check(errors.length === 0, 'no errors on the page' + (errors.length ? ': ' + errors.join('; ') : ''));
  check(foreign.length === 0, 'nothing fetched' + (foreign.length ? ': ' + foreign.join(', ') : ''));
} catch (e) {
  console.error('report_test: ' + (e && e.stack ? e.stack : e));
  exitCode = 1;
} finally {
  await browser.close();
}

if (failures.length) {
  console.error(`report_test: ${failures.length} check(s) failed: ${failures.join('; ')}`);
  exitCode = 1;
}
process.exit(exitCode);
