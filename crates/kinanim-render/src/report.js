// kinanim's interactive report: the viewer, the trial picker, the angle and miss plots.
// Reads the JSON in #kinanim-data (see report.rs for its schema); needs no network and no
// library. Exposes window.kinanimViewer for tests and for the curious.
(function () {
  'use strict';

  const SVGNS = 'http://www.w3.org/2000/svg';
  const MINUS = '\u2212';
  const $ = (id) => document.getElementById(id);
  const clamp = (v, lo, hi) => Math.min(hi, Math.max(lo, v));
  const finite = (v) => typeof v === 'number' && Number.isFinite(v);

  let data;
  try {
    data = JSON.parse($('kinanim-data').textContent);
  } catch (e) {
    const p = document.createElement('p');
    p.className = 'error';
    p.textContent = 'The report\u2019s data cannot be read: ' + e;
    document.body.prepend(p);
    return;
  }
  const trials = Array.isArray(data.trials) ? data.trials : [];
  const target = data.target || { x_m: NaN, y_m: NaN, plane: 'vertical' };
  // The scene the program computed: the renderer's colours and the plots' axes and ticks.
  const scene = data.scene || {};
  const C = Object.assign(
    { sky: '#eef3f8', ground: '#e4dfd3', floor: '#554e44', wall: '#ccc5b8', wall_edge: '#7c7264', target: '#b01030', text: '#222222', marker: '#ffffff', ball: '#ff7f0e', ball_edge: '#9a4500' },
    scene.colours || {}
  );

  // A number with a real minus sign, and no sign on a rounded zero.
  function fmt(v, d) {
    if (!finite(v)) return '\u2013';
    const s = Math.abs(v).toFixed(d);
    return (v < 0 && Number(s) !== 0 ? MINUS : '') + s;
  }
  const safeId = (s) => String(s).replace(/[^A-Za-z0-9_-]/g, '_');

  // A session of throws (a target or a release) or of other movements: the words follow.
  const THROWS = !!data.target || trials.some((t) => t.release);
  const NOUN = THROWS ? 'throws' : 'trials';
  // Which angle the plots show: the clinical angle, the paper's θ or its α.
  const ANGLE_KINDS = { flexion: ['flexion_deg', 'flexion (\u00b0)'], theta: ['theta_deg', '\u03b8 (\u00b0)'], alpha: ['alpha_deg', '\u03b1 (\u00b0)'] };
  let angleKind = 'flexion';
  const series = (t, k) => ((t[ANGLE_KINDS[angleKind][0]] || [])[k] || []);

  // ---- The timeline: every trial aligned at its release frame (t = 0). ----
  const relIndex = (t) => (t.release && finite(t.release.index) ? t.release.index : 0);
  const rateOf = (t) => (finite(t.rate_hz) && t.rate_hz > 0 ? t.rate_hz : 30);
  const rate = trials.length ? Math.max(...trials.map(rateOf)) : 30;
  let tMin = 0;
  let tMax = 0;
  for (const t of trials) {
    const r = rateOf(t);
    tMin = Math.min(tMin, -relIndex(t) / r);
    tMax = Math.max(tMax, (Math.max(1, t.n_frames) - 1 - relIndex(t)) / r);
  }
  const kMin = Math.round(tMin * rate);
  const kMax = Math.round(tMax * rate);
  const N = Math.max(1, kMax - kMin + 1);
  const timeOf = (g) => (g + kMin) / rate;
  // The trial's frame at timeline frame g, and whether the trial holds a first or last frame.
  function frameIn(t, g) {
    const i = relIndex(t) + Math.round(timeOf(g) * rateOf(t));
    const n = Math.max(1, t.n_frames);
    return { i: clamp(i, 0, n - 1), held: i < 0 || i > n - 1 };
  }

  // ---- State ----
  const selected = new Set();
  let frame = 0;
  let playing = false;
  let speed = 1;

  // ---- The scene's extent, from every trial so that the view does not jump: the whole throw
  // (thrower, flight, target) or the thrower alone. ----
  function extent(withFlight) {
    let x0 = Infinity;
    let x1 = -Infinity;
    let y1 = -Infinity;
    const grow = (x, y) => {
      if (!finite(x) || !finite(y)) return;
      x0 = Math.min(x0, x);
      x1 = Math.max(x1, x);
      y1 = Math.max(y1, y);
    };
    const growFlat = (a) => {
      if (!Array.isArray(a)) return;
      for (let k = 0; k + 1 < a.length; k += 2) grow(a[k], a[k + 1]);
    };
    for (const t of trials) {
      (t.pose_m || []).forEach(growFlat);
      (t.markers_m || []).forEach(growFlat);
      if (withFlight) (t.ball_m || []).forEach(growFlat);
    }
    if (withFlight && finite(target.x_m) && finite(target.y_m)) {
      grow(target.x_m + (target.plane === 'horizontal' ? 0.3 : 0), target.y_m + 0.3);
      grow(target.x_m, 0);
    }
    if (!finite(x0)) {
      x0 = 0;
      x1 = 6;
      y1 = 2;
    }
    const pad = withFlight ? 0.35 : 0.12;
    return { x0: x0 - pad, x1: x1 + pad, y0: -0.05, y1: Math.max(y1, withFlight ? 1 : 0.5) + pad };
  }
  const scenes = { scene: extent(true), thrower: extent(false) };
  let world = scenes.scene;

  // ---- The viewer ----
  const canvas = $('viewer');
  const ctx = canvas && canvas.getContext ? canvas.getContext('2d') : null;
  const view = { w: 960, h: 420, dpr: 1, s: 100, ox: 0, oy: 0 };
  const X = (x) => view.ox + (x - world.x0) * view.s;
  const Y = (y) => view.oy - (y - world.y0) * view.s;
  const FONT = 'system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif';

  function layout() {
    if (!canvas) return;
    const w = Math.max(320, Math.round(canvas.clientWidth || 960));
    // The canvas keeps the whole throw's shape; a zoomed view is fitted into it.
    const whole = scenes.scene;
    const aspect = clamp((whole.y1 - whole.y0) / (whole.x1 - whole.x0), 0.32, 0.75);
    const m = { l: 16, r: 16, t: 40, b: 34 };
    const h = Math.round(w * aspect) + m.t + m.b;
    view.dpr = window.devicePixelRatio || 1;
    view.w = w;
    view.h = h;
    canvas.style.height = h + 'px';
    canvas.width = Math.round(w * view.dpr);
    canvas.height = Math.round(h * view.dpr);
    const iw = w - m.l - m.r;
    const ih = h - m.t - m.b;
    view.s = Math.min(iw / (world.x1 - world.x0), ih / (world.y1 - world.y0));
    // The whole throw is centred; the thrower stands at the left, the flight's start beside.
    const spare = iw - (world.x1 - world.x0) * view.s;
    view.ox = m.l + (world === scenes.thrower ? Math.min(spare, 0.6 * view.s) : spare / 2);
    view.oy = h - m.b;
  }

  function visible() {
    return trials.map((t, k) => k).filter((k) => selected.has(k));
  }

  function polyline(points) {
    // points: [x, y] pairs (null breaks the line).
    let pen = false;
    ctx.beginPath();
    for (const p of points) {
      if (!p || !finite(p[0]) || !finite(p[1])) {
        pen = false;
        continue;
      }
      if (pen) ctx.lineTo(X(p[0]), Y(p[1]));
      else ctx.moveTo(X(p[0]), Y(p[1]));
      pen = true;
    }
    ctx.stroke();
  }

  const pairs = (flat) => {
    const out = [];
    if (Array.isArray(flat)) for (let k = 0; k + 1 < flat.length; k += 2) out.push([flat[k], flat[k + 1]]);
    return out;
  };

  function drawFloorAndTarget() {
    const fy = Y(0);
    // The floor: a band below y = 0 and a line.
    ctx.fillStyle = C.ground;
    ctx.fillRect(0, fy, view.w, view.h - fy);
    ctx.strokeStyle = C.floor;
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.moveTo(0, fy);
    ctx.lineTo(view.w, fy);
    ctx.stroke();
    // Metre ticks along the floor.
    ctx.fillStyle = '#66707a';
    ctx.font = '11px ' + FONT;
    ctx.textAlign = 'center';
    ctx.textBaseline = 'top';
    ctx.lineWidth = 1;
    const step = [0.1, 0.25, 0.5, 1, 2, 5].find((d) => d * view.s >= 70) || 10;
    const left = world.x0 - view.ox / view.s; // what the canvas shows, beyond the fitted box
    const right = world.x0 + (view.w - view.ox) / view.s;
    const dd = step < 1 ? (step < 0.5 ? 2 : 1) : 0;
    for (let x = Math.ceil(left / step) * step; x <= right + 1e-9; x += step) {
      ctx.beginPath();
      ctx.moveTo(X(x), fy);
      ctx.lineTo(X(x), fy + 5);
      ctx.stroke();
      ctx.fillText(Math.abs(x) < 1e-9 ? '0' : fmt(x, dd) + ' m', X(x), fy + 8);
    }
    if (!finite(target.x_m) || !finite(target.y_m)) return;
    if (X(target.x_m) > view.w - 4) {
      // Zoomed in: say where the target is.
      ctx.fillStyle = C.target;
      ctx.textAlign = 'right';
      ctx.textBaseline = 'middle';
      ctx.font = '12px ' + FONT;
      ctx.fillText('target at x = ' + fmt(target.x_m, 2) + ' m \u2192', view.w - 10, clamp(Y(target.y_m), 50, fy - 14));
      return;
    }
    ctx.lineCap = 'round';
    if (target.plane === 'horizontal') {
      ctx.strokeStyle = C.target;
      ctx.lineWidth = 5;
      ctx.beginPath();
      ctx.moveTo(X(target.x_m - 0.1), Y(target.y_m));
      ctx.lineTo(X(target.x_m + 0.1), Y(target.y_m));
      ctx.stroke();
      ctx.fillStyle = C.target;
      ctx.textBaseline = 'bottom';
      ctx.fillText('target', X(target.x_m), Y(target.y_m) - 6);
    } else {
      // The wall, and the target on it.
      ctx.fillStyle = C.wall;
      ctx.fillRect(X(target.x_m), Y(world.y1), Math.max(4, 0.06 * view.s), fy - Y(world.y1));
      ctx.strokeStyle = C.wall_edge;
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      ctx.moveTo(X(target.x_m), fy);
      ctx.lineTo(X(target.x_m), Y(world.y1));
      ctx.stroke();
      ctx.strokeStyle = C.target;
      ctx.lineWidth = 5;
      ctx.beginPath();
      ctx.moveTo(X(target.x_m), Y(target.y_m - 0.1));
      ctx.lineTo(X(target.x_m), Y(target.y_m + 0.1));
      ctx.stroke();
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      ctx.moveTo(X(target.x_m) - 10, Y(target.y_m));
      ctx.lineTo(X(target.x_m), Y(target.y_m));
      ctx.stroke();
      ctx.fillStyle = C.target;
      ctx.textAlign = 'right';
      ctx.textBaseline = 'middle';
      ctx.fillText('target', X(target.x_m) - 14, Y(target.y_m));
    }
    ctx.lineCap = 'butt';
  }

  function drawTrial(t, g) {
    const { i, held } = frameIn(t, g);
    const c = t.colour || '#333';
    ctx.save();
    ctx.globalAlpha = held ? 0.35 : 1;
    // The ball's flight: from release on, dashed.
    if (Array.isArray(t.ball_m)) {
      const r = relIndex(t);
      ctx.strokeStyle = c;
      ctx.lineWidth = 1.4;
      ctx.setLineDash([5, 4]);
      ctx.globalAlpha = (held ? 0.25 : 0.7);
      polyline(t.ball_m.slice(t.release ? r : 0));
      ctx.setLineDash([]);
      ctx.globalAlpha = held ? 0.35 : 1;
    }
    // The silhouette the renderer draws (the program's radii), then the stick figure: the
    // skeleton's joints (mean segment lengths), and the markers.
    const whole = !(t.markers_m && t.markers_m[i] && t.markers_m[i].some((v) => !finite(v)));
    if (t.pose_m && t.pose_m[i] && whole) drawSkin(t, pairs(t.pose_m[i]), c, (held ? 0.35 : 1) * (visible().length > 1 ? 0.16 : 0.42));
    const pose = t.pose_m && t.pose_m[i] ? pairs(t.pose_m[i]) : pairs(t.markers_m && t.markers_m[i]);
    ctx.strokeStyle = c;
    ctx.lineWidth = 3.5;
    ctx.lineCap = 'round';
    ctx.lineJoin = 'round';
    polyline(pose);
    ctx.fillStyle = C.marker;
    ctx.lineWidth = 1.5;
    for (const p of pose) {
      if (!finite(p[0]) || !finite(p[1])) continue;
      ctx.beginPath();
      ctx.arc(X(p[0]), Y(p[1]), 3.6, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    }
    ctx.fillStyle = C.text;
    for (const p of pairs(t.markers_m && t.markers_m[i])) {
      if (!finite(p[0]) || !finite(p[1])) continue;
      ctx.beginPath();
      ctx.arc(X(p[0]), Y(p[1]), 1.8, 0, 2 * Math.PI);
      ctx.fill();
    }
    // The ball.
    const b = Array.isArray(t.ball_m) ? t.ball_m[i] : null;
    if (b && finite(b[0]) && finite(b[1])) {
      ctx.beginPath();
      ctx.arc(X(b[0]), Y(b[1]), Math.max(4.5, 0.04 * view.s), 0, 2 * Math.PI);
      // As the renderer: the ball orange, or its block's colour when trials are coloured by block.
      ctx.fillStyle = scene.colour_by === 'block' ? c : C.ball;
      ctx.fill();
      ctx.strokeStyle = C.ball_edge;
      ctx.lineWidth = 1;
      ctx.stroke();
    }
    ctx.restore();
  }

  // A capsule per segment (a circle at each end and the outer tangents between) and the head,
  // all wound one way and filled once with the non-zero rule, as raster/skin.rs draws them.
  function drawSkin(t, pose, colour, alpha) {
    const s = t.skin;
    if (!s || !Array.isArray(s.radii_m) || pose.length < 2) return;
    if (pose.some((p) => !finite(p[0]) || !finite(p[1]))) return;
    const k = view.s;
    const P = (p) => [X(p[0]), Y(p[1])];
    ctx.beginPath();
    const circle = (c, r) => {
      if (!(r > 0)) return;
      ctx.moveTo(c[0] + r, c[1]);
      ctx.arc(c[0], c[1], r, 0, 2 * Math.PI);
      ctx.closePath();
    };
    const polygon = (pts) => {
      let area = 0;
      for (let j = 0; j < pts.length; j++) {
        const a = pts[j];
        const b = pts[(j + 1) % pts.length];
        area += a[0] * b[1] - b[0] * a[1];
      }
      const q = area >= 0 ? pts : pts.slice().reverse();
      ctx.moveTo(q[0][0], q[0][1]);
      for (const p of q.slice(1)) ctx.lineTo(p[0], p[1]);
      ctx.closePath();
    };
    const capsule = (a, b, ra, rb) => {
      circle(a, ra);
      circle(b, rb);
      const dx = b[0] - a[0];
      const dy = b[1] - a[1];
      const l = Math.hypot(dx, dy);
      if (l <= Math.abs(ra - rb) || l < 1e-3) return;
      const d = [dx / l, dy / l];
      const n = [-dy / l, dx / l];
      const sin = (ra - rb) / l;
      const cos = Math.sqrt(Math.max(0, 1 - sin * sin));
      const u1 = [n[0] * cos - d[0] * sin, n[1] * cos - d[1] * sin];
      const u2 = [-n[0] * cos - d[0] * sin, -n[1] * cos - d[1] * sin];
      polygon([
        [a[0] + ra * u1[0], a[1] + ra * u1[1]],
        [b[0] + rb * u1[0], b[1] + rb * u1[1]],
        [b[0] + rb * u2[0], b[1] + rb * u2[1]],
        [a[0] + ra * u2[0], a[1] + ra * u2[1]],
      ]);
    };
    for (let j = 0; j + 1 < pose.length && j < s.radii_m.length; j++) {
      capsule(P(pose[j]), P(pose[j + 1]), s.radii_m[j][0] * k, s.radii_m[j][1] * k);
    }
    const h = s.head;
    if (h && pose[h.joint + 1]) {
      const a = pose[h.joint];
      const b = pose[h.joint + 1];
      const l = Math.hypot(b[0] - a[0], b[1] - a[1]);
      if (l > 1e-9) {
        const c = [b[0] + ((b[0] - a[0]) / l) * h.offset_m, b[1] + ((b[1] - a[1]) / l) * h.offset_m];
        capsule(P(b), P(c), h.neck_radii_m[0] * k, h.neck_radii_m[1] * k);
        circle(P(c), h.radius_m * k);
      }
    }
    ctx.save();
    ctx.globalAlpha = alpha;
    ctx.fillStyle = colour;
    ctx.fill('nonzero');
    ctx.restore();
  }

  function draw() {
    if (!ctx) return;
    ctx.setTransform(view.dpr, 0, 0, view.dpr, 0, 0);
    ctx.fillStyle = C.sky;
    ctx.fillRect(0, 0, view.w, view.h);
    drawFloorAndTarget();
    const vis = visible();
    for (const k of vis) drawTrial(trials[k], frame);
    // The frame and time, top left.
    ctx.fillStyle = '#1d2228';
    ctx.font = '600 14px ' + FONT;
    ctx.textAlign = 'left';
    ctx.textBaseline = 'top';
    ctx.fillText(frameText(), 12, 10);
    // Which throws, top right.
    ctx.font = '12px ' + FONT;
    ctx.textAlign = 'right';
    if (vis.length === 0) {
      ctx.fillStyle = '#66707a';
      ctx.fillText('no ' + NOUN.slice(0, -1) + ' selected: pick some on the right', view.w - 12, 11);
    } else {
      // As many names as fit beside the frame label, then "+k more".
      ctx.font = '600 14px ' + FONT;
      const room = view.w - 12 - (12 + ctx.measureText(frameText()).width + 30);
      ctx.font = '12px ' + FONT;
      const item = (k) => ctx.measureText(trials[k].name).width + 5 + 14 + 12;
      const moreW = (m) => (m > 0 ? ctx.measureText('+' + m + ' more').width + 14 : 0);
      let count = 0;
      let used = 0;
      while (count < Math.min(vis.length, 8) && used + item(vis[count]) + moreW(vis.length - count - 1) <= room) {
        used += item(vis[count]);
        count++;
      }
      const shown = vis.slice(0, count);
      let x = view.w - 12;
      const more = vis.length - shown.length;
      if (more > 0) {
        ctx.fillStyle = '#66707a';
        ctx.fillText((count ? '+' : '') + more + (count ? ' more' : ' ' + NOUN), x, 11);
        x -= ctx.measureText('+' + more + ' more').width + 14;
      }
      for (let k = shown.length - 1; k >= 0; k--) {
        const t = trials[shown[k]];
        ctx.fillStyle = '#1d2228';
        ctx.fillText(t.name, x, 11);
        x -= ctx.measureText(t.name).width + 5;
        ctx.fillStyle = t.colour;
        ctx.fillRect(x - 14, 16, 14, 4);
        x -= 14 + 12;
      }
    }
  }

  function frameText() {
    const t = timeOf(frame);
    return 'frame ' + (frame + 1) + ' / ' + N + ' \u00b7 t = ' + fmt(t, 3) + ' s';
  }

  // ---- SVG helpers ----
  function svg(tag, attrs, parent) {
    const e = document.createElementNS(SVGNS, tag);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    if (parent) parent.appendChild(e);
    return e;
  }
  function text(content, attrs, parent) {
    const e = svg('text', attrs, parent);
    e.textContent = content;
    return e;
  }

  // ---- The angle plots ----
  const angleNames = [];
  for (const t of trials) for (const a of t.angles || []) if (!angleNames.includes(a)) angleNames.push(a);
  const plots = [];
  const PW = 380;
  const PH = 230;
  const PM = { l: 46, r: 12, t: 28, b: 34 };

  function buildAnglePlots() {
    const host = $('angle-plots');
    if (!host) return;
    const tAxis = scene.time_s || { lo: tMin, hi: tMax, ticks: [], labels: [] };
    for (const name of angleNames) {
      // The axis the program computed for this angle and kind (its range and ticks).
      const ax = ((scene.angles || {})[name] || {})[ANGLE_KINDS[angleKind][0]] || { lo: -1, hi: 1, ticks: [], labels: [] };
      const lo = ax.lo;
      const hi = ax.hi;
      const px = (t) => PM.l + ((t - tAxis.lo) / (tAxis.hi - tAxis.lo || 1)) * (PW - PM.l - PM.r);
      const py = (v) => PH - PM.b - ((v - lo) / (hi - lo)) * (PH - PM.t - PM.b);
      const box = document.createElement('figure');
      box.className = 'plot';
      const root = svg('svg', { viewBox: '0 0 ' + PW + ' ' + PH, role: 'img', 'aria-label': name + ' angle against time', id: 'plot-' + safeId(name) });
      box.appendChild(root);
      host.appendChild(box);
      svg('rect', { x: PM.l, y: PM.t, width: PW - PM.l - PM.r, height: PH - PM.t - PM.b, class: 'plot-bg' }, root);
      ax.ticks.forEach((v, j) => {
        svg('line', { x1: PM.l, x2: PW - PM.r, y1: py(v), y2: py(v), class: 'grid' }, root);
        text(ax.labels[j], { x: PM.l - 6, y: py(v), class: 'tick', 'text-anchor': 'end', 'dominant-baseline': 'middle' }, root);
      });
      tAxis.ticks.forEach((v, j) => {
        svg('line', { x1: px(v), x2: px(v), y1: PM.t, y2: PH - PM.b, class: 'grid' }, root);
        text(tAxis.labels[j], { x: px(v), y: PH - PM.b + 14, class: 'tick', 'text-anchor': 'middle' }, root);
      });
      if (tAxis.lo <= 0 && tAxis.hi >= 0) svg('line', { x1: px(0), x2: px(0), y1: PM.t, y2: PH - PM.b, class: 'release-line' }, root);
      text(THROWS ? 't \u2212 t_release (s)' : 't (s)', { x: (PM.l + PW - PM.r) / 2, y: PH - 4, class: 'axis-label', 'text-anchor': 'middle' }, root);
      const title = text('', { x: PM.l, y: 17, class: 'plot-title' }, root);
      title.appendChild(document.createTextNode(name + ' '));
      const th = svg('tspan', { class: 'unit' }, title);
      th.textContent = ANGLE_KINDS[angleKind][1];
      const value = text('', { x: PW - PM.r, y: 17, class: 'plot-value', 'text-anchor': 'end' }, root);
      const lines = svg('g', { class: 'lines' }, root);
      const cursor = svg('line', { id: 'cursor-' + safeId(name), class: 'cursor', x1: px(0), x2: px(0), y1: PM.t - 4, y2: PH - PM.b }, root);
      root.addEventListener('click', (e) => {
        const r = root.getBoundingClientRect();
        const x = ((e.clientX - r.left) / r.width) * PW;
        const t = tAxis.lo + ((x - PM.l) / (PW - PM.l - PM.r)) * (tAxis.hi - tAxis.lo);
        pause();
        setFrame(Math.round(t * rate) - kMin);
      });
      plots.push({ name, px, py, lines, cursor, value });
    }
  }

  function updateAngleLines() {
    for (const p of plots) {
      while (p.lines.firstChild) p.lines.removeChild(p.lines.firstChild);
      for (const k of visible()) {
        const t = trials[k];
        const a = (t.angles || []).indexOf(p.name);
        if (a < 0) continue;
        const values = series(t, a);
        const r = relIndex(t);
        const rt = rateOf(t);
        let d = '';
        let pen = false;
        values.forEach((v, i) => {
          if (!finite(v)) {
            pen = false;
            return;
          }
          d += (pen ? 'L' : 'M') + p.px((i - r) / rt).toFixed(1) + ' ' + p.py(v).toFixed(1);
          pen = true;
        });
        if (d) svg('path', { d, stroke: t.colour, 'data-trial': t.name, class: 'trace' }, p.lines);
      }
    }
  }

  function updateCursors() {
    const t = timeOf(frame);
    const vis = visible();
    for (const p of plots) {
      const x = p.px(t).toFixed(1);
      p.cursor.setAttribute('x1', x);
      p.cursor.setAttribute('x2', x);
      if (vis.length === 1) {
        const tr = trials[vis[0]];
        const a = (tr.angles || []).indexOf(p.name);
        const v = a >= 0 ? series(tr, a)[frameIn(tr, frame).i] : NaN;
        p.value.textContent = finite(v) ? fmt(v, 1) + '\u00b0' : '';
      } else {
        p.value.textContent = vis.length ? vis.length + ' ' + NOUN : '';
      }
    }
  }

  // ---- The miss plot ----
  const missPlot = { points: [] };
  function buildMissPlot() {
    const host = $('miss-plot');
    if (!host) return;
    const W = 960;
    const H = 210;
    const M = { l: 56, r: 14, t: 14, b: 46 };
    const misses = trials.map((t) => (t.release ? t.release.miss_m : null));
    // The axis the program computed (zero, the target, always inside).
    const ax = scene.miss_m || { lo: -0.1, hi: 0.1, ticks: [], labels: [] };
    const lo = ax.lo;
    const hi = ax.hi;
    const n = Math.max(1, trials.length);
    const px = (k) => M.l + ((k + 0.5) / n) * (W - M.l - M.r);
    const py = (v) => H - M.b - ((v - lo) / (hi - lo)) * (H - M.t - M.b);
    const root = svg('svg', { viewBox: '0 0 ' + W + ' ' + H, role: 'img', 'aria-label': 'miss per trial' });
    host.appendChild(root);
    svg('rect', { x: M.l, y: M.t, width: W - M.l - M.r, height: H - M.t - M.b, class: 'plot-bg' }, root);
    ax.ticks.forEach((v, j) => {
      svg('line', { x1: M.l, x2: W - M.r, y1: py(v), y2: py(v), class: v === 0 ? 'zero' : 'grid' }, root);
      text(ax.labels[j], { x: M.l - 6, y: py(v), class: 'tick', 'text-anchor': 'end', 'dominant-baseline': 'middle' }, root);
    });
    text('miss (m)', { x: 14, y: (M.t + H - M.b) / 2, class: 'axis-label', 'text-anchor': 'middle', transform: 'rotate(-90 14 ' + (M.t + H - M.b) / 2 + ')' }, root);
    // Trial numbers, and the blocks: a boundary line and a label.
    const every = trials.length <= 40 ? 5 : trials.length <= 100 ? 10 : 25;
    for (let k = 0; k < trials.length; k++) {
      if (k !== 0 && (k + 1) % every !== 0) continue;
      svg('line', { x1: px(k), x2: px(k), y1: H - M.b, y2: H - M.b + 4, class: 'zero' }, root);
      text(String(k + 1), { x: px(k), y: H - M.b + 15, class: 'tick', 'text-anchor': 'middle' }, root);
    }
    text('trial', { x: M.l - 6, y: H - M.b + 15, class: 'axis-label', 'text-anchor': 'end' }, root);
    let start = 0;
    for (let k = 1; k <= trials.length; k++) {
      if (k === trials.length || trials[k].block !== trials[start].block) {
        if (start > 0) svg('line', { x1: px(start - 0.5), x2: px(start - 0.5), y1: M.t, y2: H - M.b + 36, class: 'block-line' }, root);
        text('block ' + trials[start].block, { x: (px(start) + px(k - 1)) / 2, y: H - M.b + 33, class: 'block-label', 'text-anchor': 'middle' }, root);
        start = k;
      }
    }
    const g = svg('g', { class: 'points' }, root);
    trials.forEach((t, k) => {
      const v = misses[k];
      if (!finite(v)) return;
      const c = svg('circle', { cx: px(k).toFixed(1), cy: py(v).toFixed(1), r: 3.2, 'data-index': k, class: 'miss-point' }, g);
      const tip = svg('title', {}, c);
      tip.textContent = t.name + ': miss ' + fmt(v, 3) + ' m';
      c.addEventListener('click', () => toggle(k));
      missPlot.points.push({ k, c });
    });
  }
  function updateMissPlot() {
    for (const { k, c } of missPlot.points) {
      const on = selected.has(k);
      c.setAttribute('r', on ? 5 : 3.2);
      c.setAttribute('fill', on ? trials[k].colour : '#b9c0c8');
      c.classList.toggle('on', on);
      if (on) c.parentNode.appendChild(c);
    }
  }

  // ---- The readout of the current frame ----
  function updateReadout() {
    const host = $('readout');
    if (!host) return;
    const vis = visible();
    host.textContent = '';
    if (!vis.length) return;
    const segs = [];
    for (const k of vis) for (const s of trials[k].segments || []) if (!segs.includes(s)) segs.push(s);
    const table = document.createElement('table');
    table.className = 'data readout-table';
    const head = table.createTHead().insertRow();
    const th = (s, sub) => {
      const c = document.createElement('th');
      c.textContent = s;
      if (sub) {
        c.appendChild(document.createElement('br'));
        const sm = document.createElement('small');
        sm.textContent = sub;
        c.appendChild(sm);
      }
      head.appendChild(c);
    };
    th('at this frame');
    th('frame');
    for (const a of angleNames) th(a, '\u03b8 \u00b0');
    for (const s of segs) th(s, 'length m');
    const body = table.createTBody();
    const shown = vis.slice(0, 8);
    for (const k of shown) {
      const t = trials[k];
      const { i, held } = frameIn(t, frame);
      const row = body.insertRow();
      row.style.setProperty('--c', t.colour);
      const name = row.insertCell();
      name.className = 'name';
      const sw = document.createElement('span');
      sw.className = 'swatch';
      name.appendChild(sw);
      name.appendChild(document.createTextNode(t.name));
      row.insertCell().textContent = i + 1 + (held ? ' (held)' : '');
      for (const a of angleNames) {
        const idx = (t.angles || []).indexOf(a);
        row.insertCell().textContent = idx >= 0 ? fmt((t.theta_deg[idx] || [])[i], 1) : '\u2013';
      }
      for (const s of segs) {
        const idx = (t.segments || []).indexOf(s);
        row.insertCell().textContent = idx >= 0 ? fmt((t.segment_lengths_m[idx] || [])[i], 3) : '\u2013';
      }
    }
    host.appendChild(table);
    if (vis.length > shown.length) {
      const p = document.createElement('p');
      p.className = 'note';
      p.textContent = '\u2026 and ' + (vis.length - shown.length) + ' more ' + NOUN;
      host.appendChild(p);
    }
  }

  // ---- Selection ----
  const boxes = Array.from(document.querySelectorAll('#picker input[type=checkbox][data-index]'));
  const rows = Array.from(document.querySelectorAll('#release-table tbody tr[data-index]'));

  function setSelection(indices) {
    selected.clear();
    for (const k of indices) if (k >= 0 && k < trials.length) selected.add(k);
    for (const b of boxes) b.checked = selected.has(Number(b.dataset.index));
    for (const r of rows) r.classList.toggle('sel', selected.has(Number(r.dataset.index)));
    const count = $('pick-count');
    if (count) count.textContent = selected.size + ' of ' + trials.length + ' shown';
    updateAngleLines();
    updateMissPlot();
    updateCursors();
    updateReadout();
    draw();
  }
  function toggle(k) {
    const next = new Set(selected);
    if (next.has(k)) next.delete(k);
    else next.add(k);
    setSelection(next);
  }
  const blockOf = (b) => trials.map((t, k) => k).filter((k) => trials[k].block === b);
  const blocks = trials.map((t) => t.block);
  for (const b of boxes) b.addEventListener('change', () => toggle(Number(b.dataset.index)));
  for (const r of rows) r.addEventListener('click', () => toggle(Number(r.dataset.index)));
  for (const btn of document.querySelectorAll('#picker [data-pick]')) {
    btn.addEventListener('click', () => {
      const what = btn.dataset.pick;
      if (what === 'none') setSelection([]);
      else if (what === 'all') setSelection(trials.map((t, k) => k));
      else if (what === 'first-block') setSelection(blockOf(Math.min(...blocks)));
      else if (what === 'last-block') setSelection(blockOf(Math.max(...blocks)));
    });
  }
  for (const btn of document.querySelectorAll('#picker [data-block]')) {
    btn.addEventListener('click', () => setSelection(blockOf(Number(btn.dataset.block))));
  }

  // ---- Frames and playing ----
  const slider = $('frame');
  const label = $('frame-label');
  const playBtn = $('play');
  const speedSel = $('speed');
  if (slider) {
    slider.max = String(N - 1);
    slider.addEventListener('input', () => {
      pause();
      setFrame(Number(slider.value));
    });
  }

  function setFrame(g) {
    frame = clamp(Math.round(finite(g) ? g : 0), 0, N - 1);
    if (slider) slider.value = String(frame);
    if (label) label.textContent = frameText();
    updateCursors();
    updateReadout();
    draw();
  }

  let last = null;
  let acc = 0;
  function tick(ts) {
    if (!playing) return;
    if (last !== null) {
      acc += ((ts - last) / 1000) * rate * speed;
      const steps = Math.floor(acc);
      if (steps > 0) {
        acc -= steps;
        setFrame((frame + steps) % N);
      }
    }
    last = ts;
    requestAnimationFrame(tick);
  }
  function play() {
    if (playing) return;
    if (frame >= N - 1) setFrame(0);
    playing = true;
    last = null;
    acc = 0;
    if (playBtn) {
      playBtn.textContent = '\u275a\u275a pause';
      playBtn.classList.add('on');
    }
    requestAnimationFrame(tick);
  }
  function pause() {
    playing = false;
    if (playBtn) {
      playBtn.textContent = '\u25b6 play';
      playBtn.classList.remove('on');
    }
  }
  if (playBtn) playBtn.addEventListener('click', () => (playing ? pause() : play()));
  if (speedSel) {
    speed = Number(speedSel.value) || 1;
    speedSel.addEventListener('change', () => {
      speed = Number(speedSel.value) || 1;
    });
  }

  const zoomSel = $('zoom');
  if (zoomSel) {
    zoomSel.addEventListener('change', () => {
      world = scenes[zoomSel.value] || scenes.scene;
      layout();
      draw();
    });
  }

  document.addEventListener('keydown', (e) => {
    if (e.altKey || e.ctrlKey || e.metaKey) return;
    const el = e.target || {};
    const tag = el.tagName;
    if (tag === 'SELECT' || tag === 'TEXTAREA' || (tag === 'INPUT' && el.type !== 'checkbox' && el.type !== 'range')) return;
    if (e.key === 'ArrowRight' || e.key === 'ArrowLeft') {
      if (el === slider) {
        pause();
        return; // the slider steps itself and says so with an input event
      }
      e.preventDefault();
      pause();
      setFrame(frame + (e.key === 'ArrowRight' ? 1 : -1));
    } else if (e.key === 'Home' || e.key === 'End') {
      if (el === slider) return;
      e.preventDefault();
      pause();
      setFrame(e.key === 'Home' ? 0 : N - 1);
    } else if (e.key === ' ' || e.code === 'Space') {
      if (tag === 'BUTTON' || (tag === 'INPUT' && el.type === 'checkbox')) return; // they click themselves
      e.preventDefault();
      if (playing) pause();
      else play();
    }
  });

  let resizing = false;
  window.addEventListener('resize', () => {
    if (resizing) return;
    resizing = true;
    requestAnimationFrame(() => {
      resizing = false;
      layout();
      draw();
    });
  });

  // ---- Start: the first and the last throw, at the first frame. ----
  buildAnglePlots();
  buildMissPlot();
  const kindSelect = $('angle-kind');
  if (kindSelect) {
    kindSelect.addEventListener('change', () => {
      angleKind = ANGLE_KINDS[kindSelect.value] ? kindSelect.value : 'flexion';
      const host = $('angle-plots');
      while (host.firstChild) host.removeChild(host.firstChild);
      plots.length = 0;
      buildAnglePlots();
      updateAngleLines();
      updateCursors();
    });
  }
  layout();
  setFrame(0);
  setSelection(trials.length <= 2 ? trials.map((t, k) => k) : [0, trials.length - 1]);

  window.kinanimViewer = {
    nFrames: () => N,
    frame: () => frame,
    time: () => timeOf(frame),
    setFrame,
    play,
    pause,
    isPlaying: () => playing,
    visibleTrials: () => visible().map((k) => trials[k].name),
    select: (names) => setSelection(trials.map((t, k) => k).filter((k) => names.includes(trials[k].name))),
  };
})();
