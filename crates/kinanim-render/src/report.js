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

  // ---- The view: the program's scene (scene.stage, each trial's figure_m, markers_m, ball_m,
  // lab metres in 3-D) seen from a direction. Nothing is laid out here: the page projects the
  // points orthographically, as kinanim_render::scene::ViewAngle::project does, and paints. ----
  const stage = scene.stage || {};
  const views = stage.views || {};
  const fallbackView = { extent: { min_m: [-0.4, -0.05, -0.4], max_m: [6.4, 2.4, 0.4] }, floor_ticks: [] };
  let viewName = 'scene';
  const currentView = () => views[viewName] || views.scene || fallbackView;
  // Preset directions, degrees: yaw about the vertical (0 = the side view, from +z; negative
  // behind the thrower, facing the target), pitch above the horizontal. The page paints in a
  // fixed order without depth sorting, so the presets look at the wall's face, not its back.
  const VIEW_ANGLES = { side: [0, 0], behind: [-35, 20], above: [0, 90] };
  const angle = { yaw: 0, pitch: 0, right: [1, 0, 0], up: [0, 1, 0], toward: [0, 0, 1] };
  function setViewAngle(yawDeg, pitchDeg) {
    const yaw = (Number(yawDeg) * Math.PI) / 180;
    const pitch = (clamp(Number(pitchDeg), -90, 90) * Math.PI) / 180;
    if (!finite(yaw) || !finite(pitch)) return;
    const sy = Math.sin(yaw);
    const cy = Math.cos(yaw);
    const sp = Math.sin(pitch);
    const cp = Math.cos(pitch);
    Object.assign(angle, { yaw, pitch, right: [cy, 0, -sy], up: [-sp * sy, cp, -sp * cy], toward: [cp * sy, sp, cp * cy] });
  }
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  // A lab point in the picture: (right, up), metres.
  const project = (p) => [dot(angle.right, p), dot(angle.up, p)];
  const triples = (flat) => {
    const out = [];
    if (Array.isArray(flat)) for (let k = 0; k + 2 < flat.length; k += 3) out.push([flat[k], flat[k + 1], flat[k + 2]]);
    return out;
  };
  const present = (p) => !!p && finite(p[0]) && finite(p[1]) && finite(p[2]);
  const corners = (b) => {
    const out = [];
    for (const x of [b.min_m[0], b.max_m[0]]) for (const y of [b.min_m[1], b.max_m[1]]) for (const z of [b.min_m[2], b.max_m[2]]) out.push([x, y, z]);
    return out;
  };
  function projectedBounds(b) {
    let u0 = Infinity;
    let u1 = -Infinity;
    let v0 = Infinity;
    let v1 = -Infinity;
    for (const c of corners(b)) {
      const q = project(c);
      u0 = Math.min(u0, q[0]);
      u1 = Math.max(u1, q[0]);
      v0 = Math.min(v0, q[1]);
      v1 = Math.max(v1, q[1]);
    }
    return { u0, u1, v0, v1 };
  }

  // ---- The viewer ----
  const canvas = $('viewer');
  const ctx = canvas && canvas.getContext ? canvas.getContext('2d') : null;
  const view = { w: 960, h: 420, dpr: 1, s: 100, ox: 0, oy: 0, u0: 0, v0: 0 };
  // Lab point → canvas pixel.
  const P = (p) => {
    const q = project(p);
    return [view.ox + (q[0] - view.u0) * view.s, view.oy - (q[1] - view.v0) * view.s];
  };
  const FONT = 'system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif';

  function layout() {
    if (!canvas) return;
    const w = Math.max(320, Math.round(canvas.clientWidth || 960));
    // The canvas keeps the side view of the whole throw's shape; other views are fitted into it.
    const whole = (views.scene || fallbackView).extent;
    const aspect = clamp((whole.max_m[1] - whole.min_m[1]) / (whole.max_m[0] - whole.min_m[0]), 0.32, 0.75);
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
    const b = projectedBounds(currentView().extent);
    view.s = Math.min(iw / Math.max(1e-6, b.u1 - b.u0), ih / Math.max(1e-6, b.v1 - b.v0));
    view.u0 = b.u0;
    view.v0 = b.v0;
    // Centred; the thrower alone stands at the left, the flight's start beside.
    const spare = iw - (b.u1 - b.u0) * view.s;
    view.ox = m.l + (viewName === 'thrower' ? Math.min(spare, 0.6 * view.s) : spare / 2);
    view.oy = h - m.b - (ih - (b.v1 - b.v0) * view.s) / 2;
  }

  function visible() {
    return trials.map((t, k) => k).filter((k) => selected.has(k));
  }

  function polyline(points) {
    // points: lab [x, y, z] (a missing one breaks the line).
    let pen = false;
    ctx.beginPath();
    for (const p of points) {
      if (!present(p)) {
        pen = false;
        continue;
      }
      const q = P(p);
      if (pen) ctx.lineTo(q[0], q[1]);
      else ctx.moveTo(q[0], q[1]);
      pen = true;
    }
    ctx.stroke();
  }

  // The faces of a box that face the viewer, filled; `outline` strokes the face whose outward
  // normal is `outline.normal` whether it faces the viewer or not (seen edge-on it is a line).
  function drawBox(b, fill, outline) {
    if (!b || !b.min_m || !b.max_m) return;
    const [x0, y0, z0] = b.min_m;
    const [x1, y1, z1] = b.max_m;
    const faces = [
      [[-1, 0, 0], [[x0, y0, z0], [x0, y1, z0], [x0, y1, z1], [x0, y0, z1]]],
      [[1, 0, 0], [[x1, y0, z0], [x1, y1, z0], [x1, y1, z1], [x1, y0, z1]]],
      [[0, -1, 0], [[x0, y0, z0], [x1, y0, z0], [x1, y0, z1], [x0, y0, z1]]],
      [[0, 1, 0], [[x0, y1, z0], [x1, y1, z0], [x1, y1, z1], [x0, y1, z1]]],
      [[0, 0, -1], [[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0]]],
      [[0, 0, 1], [[x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]]],
    ];
    const path = (pts) => {
      ctx.beginPath();
      pts.forEach((p, j) => {
        const q = P(p);
        if (j) ctx.lineTo(q[0], q[1]);
        else ctx.moveTo(q[0], q[1]);
      });
      ctx.closePath();
    };
    ctx.fillStyle = fill;
    for (const [n, pts] of faces) {
      if (dot(n, angle.toward) <= 1e-9) continue;
      path(pts);
      ctx.fill();
    }
    if (outline) {
      for (const [n, pts] of faces) {
        if (n[0] !== outline.normal[0] || n[1] !== outline.normal[1] || n[2] !== outline.normal[2]) continue;
        ctx.strokeStyle = outline.colour;
        ctx.lineWidth = outline.width;
        path(pts);
        ctx.stroke();
      }
    }
  }

  function drawFloorAndTarget() {
    // The ground, its top edge nearest the viewer the floor line.
    const g = stage.ground;
    drawBox(g, C.ground, null);
    if (g) {
      ctx.strokeStyle = C.floor;
      ctx.lineWidth = 1.5;
      const zNear = angle.toward[2] >= 0 ? g.max_m[2] : g.min_m[2];
      polyline([[g.min_m[0], 0, zNear], [g.max_m[0], 0, zNear]]);
    }
    // The floor's ticks (the program's), along the plane of motion; labels that would touch
    // the previous one are left out.
    ctx.fillStyle = '#66707a';
    ctx.strokeStyle = '#66707a';
    ctx.font = '11px ' + FONT;
    ctx.textAlign = 'center';
    ctx.textBaseline = 'top';
    ctx.lineWidth = 1;
    let lastLabel = -Infinity;
    for (const tick of currentView().floor_ticks || []) {
      const q = P([tick.x_m, 0, 0]);
      if (q[0] < 0 || q[0] > view.w) continue;
      ctx.beginPath();
      ctx.moveTo(q[0], q[1]);
      ctx.lineTo(q[0], q[1] + 5);
      ctx.stroke();
      const wText = ctx.measureText(tick.label).width;
      if (q[0] - wText / 2 > lastLabel + 6) {
        ctx.fillText(tick.label, q[0], q[1] + 8);
        lastLabel = q[0] + wText / 2;
      }
    }
    const t = stage.target;
    if (!t) return;
    const c = P(t.centre_m);
    if (c[0] > view.w - 4) {
      // Zoomed in: say where the target is.
      ctx.fillStyle = C.target;
      ctx.textAlign = 'right';
      ctx.textBaseline = 'middle';
      ctx.font = '12px ' + FONT;
      ctx.fillText('target at x = ' + fmt(t.centre_m[0], 2) + ' m \u2192', view.w - 10, clamp(c[1], 50, P([0, 0, 0])[1] - 14));
      return;
    }
    if (stage.wall) drawBox(stage.wall, C.wall, { normal: [-1, 0, 0], colour: C.wall_edge, width: 1.5 });
    const end = (sgn) => t.centre_m.map((v, k) => v + sgn * t.half_m * t.along[k]);
    ctx.lineCap = 'round';
    ctx.strokeStyle = C.target;
    ctx.lineWidth = Math.max(4, t.bar_m * view.s);
    polyline([end(-1), end(1)]);
    ctx.fillStyle = C.target;
    ctx.font = '12px ' + FONT;
    if (t.vertical) {
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      ctx.moveTo(c[0] - 10, c[1]);
      ctx.lineTo(c[0], c[1]);
      ctx.stroke();
      ctx.textAlign = 'right';
      ctx.textBaseline = 'middle';
      ctx.fillText('target', c[0] - 14, c[1]);
    } else {
      ctx.textAlign = 'center';
      ctx.textBaseline = 'bottom';
      ctx.fillText('target', c[0], c[1] - 6);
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
      ctx.globalAlpha = held ? 0.25 : 0.7;
      polyline(t.ball_m.slice(t.release ? r : 0));
      ctx.setLineDash([]);
      ctx.globalAlpha = held ? 0.35 : 1;
    }
    // The program's figure for this frame (the pose, or over a gap the markers there are), its
    // silhouette where the program draws one, and the markers.
    const figure = triples(t.figure_m && t.figure_m[i]);
    if (t.skin_frames && t.skin_frames[i]) drawSkin(t, figure, c, (held ? 0.35 : 1) * (visible().length > 1 ? 0.16 : 0.42));
    ctx.strokeStyle = c;
    ctx.lineWidth = 3.5;
    ctx.lineCap = 'round';
    ctx.lineJoin = 'round';
    polyline(figure);
    ctx.fillStyle = C.marker;
    ctx.lineWidth = 1.5;
    for (const p of figure) {
      if (!present(p)) continue;
      const q = P(p);
      ctx.beginPath();
      ctx.arc(q[0], q[1], 3.6, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    }
    ctx.fillStyle = C.text;
    for (const p of triples(t.markers_m && t.markers_m[i])) {
      if (!present(p)) continue;
      const q = P(p);
      ctx.beginPath();
      ctx.arc(q[0], q[1], 1.8, 0, 2 * Math.PI);
      ctx.fill();
    }
    // The ball.
    const b = Array.isArray(t.ball_m) ? t.ball_m[i] : null;
    if (present(b)) {
      const q = P(b);
      ctx.beginPath();
      ctx.arc(q[0], q[1], Math.max(4.5, (stage.ball_radius_m || 0.035) * view.s), 0, 2 * Math.PI);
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
  // `figure`: the figure's lab points (an orthographic view keeps the radii's scale).
  function drawSkin(t, figure, colour, alpha) {
    const s = t.skin;
    if (!s || !Array.isArray(s.radii_m) || figure.length < 2 || !figure.every(present)) return;
    const pose = figure.map(P);
    const k = view.s;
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
      capsule(pose[j], pose[j + 1], s.radii_m[j][0] * k, s.radii_m[j][1] * k);
    }
    // The head: beyond the trunk's far joint along the trunk, in the lab, then projected.
    const h = s.head;
    if (h && figure[h.joint + 1]) {
      const a = figure[h.joint];
      const b = figure[h.joint + 1];
      const d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
      const l = Math.hypot(d[0], d[1], d[2]);
      if (l > 1e-9) {
        const c = P(b.map((v, q) => v + (d[q] / l) * h.offset_m));
        capsule(pose[h.joint + 1], c, h.neck_radii_m[0] * k, h.neck_radii_m[1] * k);
        circle(c, h.radius_m * k);
      }
    }
    ctx.save();
    ctx.globalAlpha = alpha;
    ctx.fillStyle = colour;
    ctx.fill('nonzero');
    ctx.restore();
  }

  // ---- The trials' own video frames, under everything else: each frame an image lying in the
  // picture plane (z = 0), top left at (min_m[0], max_m[1]); an orthographic view maps that
  // plane to the canvas affinely, so any view direction draws it with one transform. ----
  const videoToggle = $('show-video');
  const videoFrames = new Map();
  function videoImage(t, i) {
    const v = t.video;
    const uri = v && Array.isArray(v.frames) ? v.frames[i] : null;
    if (typeof uri !== 'string') return null;
    let img = videoFrames.get(uri);
    if (!img) {
      img = new Image();
      img.onload = () => draw();
      img.src = uri;
      videoFrames.set(uri, img);
    }
    return img.complete && img.naturalWidth > 0 ? img : null;
  }
  function drawVideo(t, g) {
    const v = t.video;
    if (!v || !Array.isArray(v.min_m) || !Array.isArray(v.max_m)) return;
    const img = videoImage(t, frameIn(t, g).i);
    if (!img) return;
    const [x0, y0] = v.min_m;
    const [x1, y1] = v.max_m;
    const o = P([x0, y1, 0]);
    const ex = P([x1, y1, 0]);
    const ey = P([x0, y0, 0]);
    const d = view.dpr;
    ctx.save();
    // Image pixel (a, b) → o + a/W·(ex − o) + b/H·(ey − o), in CSS pixels, then the device's.
    const W = img.naturalWidth;
    const H = img.naturalHeight;
    ctx.setTransform((d * (ex[0] - o[0])) / W, (d * (ex[1] - o[1])) / W, (d * (ey[0] - o[0])) / H, (d * (ey[1] - o[1])) / H, d * o[0], d * o[1]);
    ctx.imageSmoothingEnabled = true;
    ctx.drawImage(img, 0, 0);
    ctx.restore();
  }
  const showVideo = () => !videoToggle || videoToggle.checked;

  function draw() {
    if (!ctx) return;
    ctx.setTransform(view.dpr, 0, 0, view.dpr, 0, 0);
    ctx.fillStyle = C.sky;
    ctx.fillRect(0, 0, view.w, view.h);
    const vis = visible();
    if (showVideo()) for (const k of vis) drawVideo(trials[k], frame);
    drawFloorAndTarget();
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
      viewName = views[zoomSel.value] ? zoomSel.value : 'scene';
      layout();
      draw();
    });
  }

  const angleSel = $('view-angle');
  if (angleSel) {
    angleSel.addEventListener('change', () => {
      const a = VIEW_ANGLES[angleSel.value] || VIEW_ANGLES.side;
      setViewAngle(a[0], a[1]);
      layout();
      draw();
    });
  }

  // Drag on the viewer to turn the view: across turns it about the vertical (yaw), up and
  // down tilts it (pitch, within ±90°); half a degree per CSS pixel. The select then says
  // "dragged" until a preset is chosen again.
  if (canvas && canvas.addEventListener) {
    let grab = null;
    canvas.addEventListener('pointerdown', (e) => {
      grab = { x: e.clientX, y: e.clientY, yaw: (angle.yaw * 180) / Math.PI, pitch: (angle.pitch * 180) / Math.PI };
      if (canvas.setPointerCapture) canvas.setPointerCapture(e.pointerId);
      e.preventDefault();
    });
    canvas.addEventListener('pointermove', (e) => {
      if (!grab) return;
      setViewAngle(grab.yaw - 0.5 * (e.clientX - grab.x), clamp(grab.pitch + 0.5 * (e.clientY - grab.y), -90, 90));
      if (angleSel) angleSel.value = 'dragged';
      layout();
      draw();
    });
    const release = () => {
      grab = null;
    };
    canvas.addEventListener('pointerup', release);
    canvas.addEventListener('pointercancel', release);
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
  if (videoToggle) videoToggle.addEventListener('change', () => draw());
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
    // The view direction (degrees) and the projection the viewer draws with: lab metres to the
    // picture's (right, up), metres.
    setViewAngle: (yawDeg, pitchDeg) => {
      setViewAngle(yawDeg, pitchDeg);
      layout();
      draw();
    },
    viewAngle: () => ({ yaw_deg: (angle.yaw * 180) / Math.PI, pitch_deg: (angle.pitch * 180) / Math.PI }),
    project: (p) => project(p),
    // A lab point's place on the canvas, CSS pixels from its top left corner.
    canvasPoint: (p) => P(p),
    // Trial `name`'s own frame index (0-based) at the viewer's frame.
    trialFrame: (name) => {
      const t = trials.find((x) => x.name === name);
      return t ? frameIn(t, frame).i : null;
    },
    select: (names) => setSelection(trials.map((t, k) => k).filter((k) => names.includes(trials[k].name))),
  };
})();
