// kinanim studio's page: the folder's videos, a video's frames one by one (fetched from the
// studio, which decodes each once, in order), play, step, jump, zoom and pan. Needs nothing
// but the studio that serves it. Exposes window.kinanimStudio for tests.
(function () {
  'use strict';
  const $ = (id) => document.getElementById(id);
  const canvas = $('frame-view');
  const ctx = canvas.getContext('2d');
  const status = $('status');
  const label = $('frame-label');
  const numberBox = $('frame-number');
  const playBtn = $('play');
  const state = { path: null, info: null, frame: 0, playing: false, shown: -1, shownAt: 0, shownImg: null };
  // The digitized markers: per name, frame → [u, v, provenance]; u right, v down, the
  // top-left pixel's centre at (0, 0), the video's own pixels.
  const digi = { model: null, markers: [], current: 0, samples: {}, undo: [], redo: [], saves: 0, tracks: 0, lastClick: null };
  // The calibration: a stick's two ends and its length, the origin, +x to the right; `mode`
  // what the next click on the frame sets ('a', 'b', 'origin' or null).
  const calib = { a: null, b: null, length_m: null, origin: null, mode: null, report: null };
  // Frames kept as decoded images: stepping back is instant.
  const images = new Map();
  // The view: frame pixels to canvas pixels, scale and offset.
  const view = { s: 1, ox: 0, oy: 0, fitted: true };

  async function getJson(url) {
    const r = await fetch(url);
    if (!r.ok) throw new Error(url + ': ' + r.status + ' ' + (await r.text()).trim());
    return r.json();
  }

  function frameImage(k) {
    let p = images.get(k);
    if (!p) {
      p = new Promise((resolve, reject) => {
        const img = new Image();
        img.onload = () => resolve(img);
        img.onerror = () => reject(new Error('frame ' + k + ' could not be loaded'));
        img.src = '/api/frame?path=' + encodeURIComponent(state.path) + '&index=' + k;
      });
      images.set(k, p);
    }
    return p;
  }

  function fit() {
    if (!state.info) return;
    const s = Math.min(canvas.width / state.info.width, canvas.height / state.info.height);
    Object.assign(view, { s, ox: (canvas.width - s * state.info.width) / 2, oy: (canvas.height - s * state.info.height) / 2, fitted: true });
  }

  // A frame pixel's centre on the canvas (canvas pixels): pixel i covers [i − ½, i + ½).
  const toCanvas = (u, v) => [view.ox + view.s * (u + 0.5), view.oy + view.s * (v + 0.5)];
  const toFrame = (cx, cy) => [(cx - view.ox) / view.s - 0.5, (cy - view.oy) / view.s - 0.5];

  function paint(img) {
    state.shownImg = img;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = '#222';
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    ctx.imageSmoothingEnabled = view.s < 4;
    ctx.setTransform(view.s, 0, 0, view.s, view.ox, view.oy);
    ctx.drawImage(img, 0, 0);
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    // The frame's markers: a ring and the name, the current marker's in amber.
    ctx.font = '13px system-ui, sans-serif';
    digi.markers.forEach((name, k) => {
      const p = (digi.samples[name] || {})[state.frame];
      if (!p) return;
      const [x, y] = toCanvas(p[0], p[1]);
      ctx.strokeStyle = k === digi.current ? '#ffb000' : p[2] === 'manual' ? '#4aa3ff' : '#3fd26b';
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.arc(x, y, 6, 0, 2 * Math.PI);
      ctx.moveTo(x - 9, y);
      ctx.lineTo(x + 9, y);
      ctx.moveTo(x, y - 9);
      ctx.lineTo(x, y + 9);
      ctx.stroke();
      ctx.fillStyle = '#fff';
      ctx.fillText(name, x + 9, y - 8);
    });
    paintCalibration();
  }
  const repaint = () => { if (state.shownImg) paint(state.shownImg); };

  // ---- Digitizing ----
  function markerList() {
    const list = $('marker-list');
    while (list.firstChild) list.removeChild(list.firstChild);
    digi.markers.forEach((name, k) => {
      const li = document.createElement('li');
      li.textContent = name;
      li.className = k === digi.current ? 'current' : '';
      const n = Object.keys(digi.samples[name] || {}).length;
      const c = document.createElement('span');
      c.className = 'count';
      c.textContent = n + (n === 1 ? ' frame' : ' frames');
      li.appendChild(c);
      li.addEventListener('click', () => { digi.current = k; markerList(); repaint(); });
      list.appendChild(li);
    });
  }
  const snapshot = () => JSON.stringify(digi.samples);
  function change(mutate) {
    digi.undo.push(snapshot());
    digi.redo.length = 0;
    mutate();
    markerList();
    repaint();
    save();
  }
  function restore(from, to) {
    if (!from.length) return;
    to.push(snapshot());
    digi.samples = JSON.parse(from.pop());
    markerList();
    repaint();
    save();
  }
  let saveTimer = null;
  function save() {
    clearTimeout(saveTimer);
    $('save-state').textContent = 'saving…';
    saveTimer = setTimeout(async () => {
      const samples = {};
      for (const name of digi.markers) {
        const per = digi.samples[name] || {};
        const rows = Object.keys(per).map(Number).sort((a, b) => a - b).map((f) => [f, per[f][0], per[f][1], per[f][2]]);
        if (rows.length) samples[name] = rows;
      }
      const project = { kinanim_project: 1, video: state.path.split('/').pop(), model: digi.model, markers: digi.markers, samples };
      const plane = planeFile();
      if (plane) project.calibration = plane;
      try {
        const r = await fetch('/api/project?path=' + encodeURIComponent(state.path), { method: 'PUT', body: JSON.stringify(project) });
        if (!r.ok) throw new Error((await r.text()).trim());
        const reply = await r.json();
        calib.report = reply.calibration;
        calibLabel();
        digi.saves += 1;
        $('save-state').textContent = 'saved';
      } catch (e) {
        $('save-state').textContent = 'not saved: ' + (e.message || e);
      }
    }, 150);
  }
  async function loadProject(path) {
    digi.model = 'arm5';
    digi.samples = {};
    digi.undo.length = 0;
    digi.redo.length = 0;
    digi.current = 0;
    // The saved project, or null: none yet.
    const project = await getJson('/api/project?path=' + encodeURIComponent(path));
    if (project && project.model) digi.model = project.model;
    const model = await getJson('/api/model?name=' + encodeURIComponent(digi.model));
    digi.markers = model.markers;
    $('model-name').textContent = digi.model;
    Object.assign(calib, { a: null, b: null, length_m: null, origin: null, mode: null, report: null });
    if (project && project.calibration) {
      const c = project.calibration;
      if (c.stick) Object.assign(calib, { a: c.stick.a_px, b: c.stick.b_px, length_m: c.stick.length_m });
      if (c.origin_px) calib.origin = c.origin_px;
    }
    calibLabel();
    if (project) {
      for (const [name, rows] of Object.entries(project.samples || {})) {
        digi.samples[name] = {};
        for (const [f, u, v, src] of rows) digi.samples[name][f] = [u, v, src];
      }
      $('save-state').textContent = 'loaded ' + path + '.kinanim.json';
    }
    markerList();
  }
  function place(u, v) {
    const name = digi.markers[digi.current];
    if (!name) return;
    change(() => {
      (digi.samples[name] = digi.samples[name] || {})[state.frame] = [u, v, 'manual'];
    });
    // The paper's way: every marker on a frame, then the next frame.
    if (digi.current + 1 < digi.markers.length) {
      digi.current += 1;
      markerList();
      repaint();
    } else {
      digi.current = 0;
      markerList();
      show(state.frame + 1);
    }
  }
  // ---- Calibration: the stick and its length, the origin (+x to the right, y up) ----
  function planeFile() {
    if (!calib.a || !calib.b || !(calib.length_m > 0) || !calib.origin) return null;
    return { kinanim_plane: 1, stick: { a_px: calib.a, b_px: calib.b, length_m: calib.length_m }, origin_px: calib.origin, x_axis_px: [1, 0] };
  }
  function calibLabel() {
    const l = $('calib-label');
    if (calib.mode === 'a') l.textContent = 'click one end of the stick';
    else if (calib.mode === 'b') l.textContent = 'click its other end';
    else if (calib.mode === 'origin') l.textContent = 'click the origin';
    else if (calib.report) l.textContent = calib.report.px_per_m.toFixed(2) + ' px/m' + (calib.report.px_per_m_sd ? ' \u00b1 ' + calib.report.px_per_m_sd.toFixed(2) : '');
    else if (calib.a && calib.b && !(calib.length_m > 0)) l.textContent = 'type the stick\u2019s length';
    else if (calib.a && calib.b && !calib.origin) l.textContent = 'click the origin (O)';
    else l.textContent = 'not calibrated';
  }
  function calibrate(mutate) {
    mutate();
    calibLabel();
    repaint();
    save();
  }
  function calibClick(u, v) {
    if (calib.mode === 'a') {
      calib.a = [u, v];
      calib.b = null;
      calib.mode = 'b';
      calibLabel();
      repaint();
    } else if (calib.mode === 'b') {
      calib.mode = null;
      calibrate(() => { calib.b = [u, v]; });
    } else if (calib.mode === 'origin') {
      calib.mode = null;
      calibrate(() => { calib.origin = [u, v]; });
    }
  }
  function setLength() {
    const m = Number($('calib-length').value);
    if (m > 0) calibrate(() => { calib.length_m = m; });
  }
  $('calib-stick').addEventListener('click', () => { calib.mode = 'a'; calibLabel(); });
  $('calib-origin').addEventListener('click', () => { calib.mode = 'origin'; calibLabel(); });
  $('calib-set').addEventListener('click', setLength);
  $('calib-length').addEventListener('keydown', (e) => { if (e.key === 'Enter') { setLength(); e.preventDefault(); } });
  function paintCalibration() {
    ctx.strokeStyle = '#ffd400';
    ctx.fillStyle = '#ffd400';
    ctx.lineWidth = 2;
    if (calib.a) {
      const a = toCanvas(calib.a[0], calib.a[1]);
      ctx.beginPath();
      ctx.arc(a[0], a[1], 4, 0, 2 * Math.PI);
      if (calib.b) {
        const b = toCanvas(calib.b[0], calib.b[1]);
        ctx.moveTo(a[0], a[1]);
        ctx.lineTo(b[0], b[1]);
        ctx.moveTo(b[0] + 4, b[1]);
        ctx.arc(b[0], b[1], 4, 0, 2 * Math.PI);
        if (calib.report) ctx.fillText(calib.report.px_per_m.toFixed(1) + ' px/m', (a[0] + b[0]) / 2 + 6, (a[1] + b[1]) / 2 - 6);
      }
      ctx.stroke();
    }
    if (calib.origin) {
      const o = toCanvas(calib.origin[0], calib.origin[1]);
      ctx.beginPath();
      ctx.moveTo(o[0], o[1]);
      ctx.lineTo(o[0] + 40, o[1]);
      ctx.moveTo(o[0], o[1]);
      ctx.lineTo(o[0], o[1] - 40);
      ctx.stroke();
      ctx.fillText('x', o[0] + 44, o[1] + 4);
      ctx.fillText('y', o[0] - 3, o[1] - 44);
    }
  }

  // Follow the markers clicked on this frame through the video (the studio runs `track`):
  // tracked samples fill every frame where no sample was placed by hand.
  async function track() {
    const clicks = [];
    for (const name of digi.markers) {
      const p = (digi.samples[name] || {})[state.frame];
      if (p) clicks.push([name, state.frame, p[0], p[1]]);
    }
    if (clicks.length !== digi.markers.length) {
      status.textContent = 'click every marker on this frame first (' + clicks.length + ' of ' + digi.markers.length + ')';
      return;
    }
    status.textContent = 'tracking…';
    try {
      const r = await fetch('/api/track?path=' + encodeURIComponent(state.path), { method: 'POST', body: JSON.stringify({ markers: digi.markers, clicks }) });
      if (!r.ok) throw new Error((await r.text()).trim());
      const tracked = (await r.json()).markers;
      change(() => {
        for (const [name, rows] of Object.entries(tracked)) {
          const per = (digi.samples[name] = digi.samples[name] || {});
          for (const [f, u, v] of rows) if (!(per[f] && per[f][2] === 'manual')) per[f] = [u, v, 'tracked'];
        }
      });
      digi.tracks += 1;
      status.textContent = 'tracked ' + Object.keys(tracked).length + ' markers';
    } catch (e) {
      status.textContent = 'not tracked: ' + (e.message || e);
    }
  }
  $('track').addEventListener('click', () => track());

  function nearest(cx, cy) {
    let best = null;
    for (const name of digi.markers) {
      const p = (digi.samples[name] || {})[state.frame];
      if (!p) continue;
      const [x, y] = toCanvas(p[0], p[1]);
      const d = Math.hypot(x - cx, y - cy);
      if (d <= 8 && (!best || d < best.d)) best = { name, d };
    }
    return best && best.name;
  }

  function labelText() {
    const n = state.info ? state.info.frames : null;
    const t = state.info ? state.frame / state.info.rate_hz : 0;
    return 'frame ' + state.frame + (n ? ' / ' + (n - 1) : '') + ' \u00b7 t = ' + t.toFixed(3) + ' s';
  }

  async function show(k) {
    if (!state.info) return;
    const last = state.info.frames ? state.info.frames - 1 : Infinity;
    k = Math.max(0, Math.min(last, Math.round(Number.isFinite(k) ? k : 0)));
    state.frame = k;
    numberBox.value = String(k);
    label.textContent = labelText();
    try {
      const img = await frameImage(k);
      if (state.frame !== k) return;
      paint(img);
      state.shown = k;
      state.shownAt = performance.now();
      status.textContent = state.path;
      // The next frames on their way.
      for (let j = k + 1; j <= Math.min(last, k + 3); j++) frameImage(j).catch(() => {});
    } catch (e) {
      images.delete(k);
      status.textContent = String(e.message || e);
    }
  }

  async function open(path) {
    status.textContent = 'opening ' + path + '…';
    images.clear();
    state.path = path;
    state.info = await getJson('/api/video?path=' + encodeURIComponent(path));
    canvas.width = Math.min(1600, state.info.width);
    canvas.height = Math.round((canvas.width * state.info.height) / state.info.width);
    numberBox.max = String(Math.max(0, (state.info.frames || 1) - 1));
    for (const b of document.querySelectorAll('#video-list button')) b.classList.toggle('on', b.dataset.path === path);
    fit();
    await loadProject(path);
    await show(0);
  }

  let timer = null;
  function play() {
    if (state.playing || !state.info) return;
    state.playing = true;
    playBtn.textContent = '\u275a\u275a pause';
    const step = async () => {
      if (!state.playing) return;
      const last = state.info.frames ? state.info.frames - 1 : Infinity;
      await show(state.frame >= last ? 0 : state.frame + 1);
      timer = setTimeout(step, 1000 / (state.info.rate_hz || 30));
    };
    step();
  }
  function pause() {
    state.playing = false;
    clearTimeout(timer);
    playBtn.textContent = '\u25b6 play';
  }

  playBtn.addEventListener('click', () => (state.playing ? pause() : play()));
  $('prev').addEventListener('click', () => { pause(); show(state.frame - 1); });
  $('next').addEventListener('click', () => { pause(); show(state.frame + 1); });
  $('zoom-reset').addEventListener('click', () => { fit(); show(state.frame); });
  numberBox.addEventListener('change', () => { pause(); show(Number(numberBox.value)); });
  document.addEventListener('keydown', (e) => {
    // Typing in a box (the frame number, the stick's length) is not a shortcut.
    if (e.target instanceof HTMLInputElement) return;
    if ((e.ctrlKey || e.metaKey) && (e.key === 'z' || e.key === 'Z')) {
      if (e.shiftKey) restore(digi.redo, digi.undo);
      else restore(digi.undo, digi.redo);
      e.preventDefault();
      return;
    }
    if (/^[1-9]$/.test(e.key) && Number(e.key) <= digi.markers.length) {
      digi.current = Number(e.key) - 1;
      markerList();
      repaint();
      e.preventDefault();
      return;
    }
    if (e.key === 'c' || e.key === 'C') {
      calib.mode = 'a';
      calibLabel();
      e.preventDefault();
      return;
    }
    if (e.key === 'o' || e.key === 'O') {
      calib.mode = 'origin';
      calibLabel();
      e.preventDefault();
      return;
    }
    if (e.key === 't' || e.key === 'T') {
      track();
      e.preventDefault();
      return;
    }
    if (e.key === 'h' || e.key === 'H') {
      const name = digi.markers[digi.current];
      if (name && digi.samples[name] && digi.samples[name][state.frame]) change(() => { delete digi.samples[name][state.frame]; });
      e.preventDefault();
      return;
    }
    const steps = { ArrowRight: 1, ArrowLeft: -1, PageDown: 10, PageUp: -10 };
    if (e.key in steps) {
      pause();
      show(state.frame + steps[e.key]);
    } else if (e.key === 'Home') {
      pause();
      show(0);
    } else if (e.key === 'End' && state.info && state.info.frames) {
      pause();
      show(state.info.frames - 1);
    } else if (e.key === ' ') {
      state.playing ? pause() : play();
    } else if (e.key === '0') {
      fit();
      show(state.frame);
    } else return;
    e.preventDefault();
  });
  // Zoom at the pointer, pan by dragging.
  const toCanvas_ = (e) => {
    const r = canvas.getBoundingClientRect();
    return [((e.clientX - r.left) * canvas.width) / r.width, ((e.clientY - r.top) * canvas.height) / r.height];
  };
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    const [cx, cy] = toCanvas_(e);
    const k = Math.exp(-e.deltaY * 0.002);
    const s = Math.max(0.05, Math.min(64, view.s * k));
    view.ox = cx - ((cx - view.ox) * s) / view.s;
    view.oy = cy - ((cy - view.oy) * s) / view.s;
    view.s = s;
    view.fitted = false;
    show(state.frame);
  }, { passive: false });
  // A press on a marker drags it; elsewhere a press pans, and one that does not move places
  // the current marker.
  let drag = null;
  canvas.addEventListener('mousedown', (e) => {
    const p = toCanvas_(e);
    const name = nearest(p[0], p[1]);
    drag = { start: p, last: p, moved: false, marker: name, before: name ? snapshot() : null };
  });
  window.addEventListener('mousemove', (e) => {
    if (!drag) return;
    const p = toCanvas_(e);
    if (Math.hypot(p[0] - drag.start[0], p[1] - drag.start[1]) > 3) drag.moved = true;
    if (drag.marker) {
      const [u, v] = toFrame(p[0], p[1]);
      digi.samples[drag.marker][state.frame] = [u, v, 'manual'];
      repaint();
    } else if (drag.moved) {
      view.ox += p[0] - drag.last[0];
      view.oy += p[1] - drag.last[1];
      view.fitted = false;
      repaint();
    }
    drag.last = p;
  });
  window.addEventListener('mouseup', (e) => {
    if (!drag) return;
    const d = drag;
    drag = null;
    const p = toCanvas_(e);
    const [u, v] = toFrame(p[0], p[1]);
    if (d.marker && d.moved) {
      digi.undo.push(d.before);
      digi.redo.length = 0;
      digi.samples[d.marker][state.frame] = [u, v, 'manual'];
      digi.lastClick = { marker: d.marker, u, v };
      markerList();
      repaint();
      save();
    } else if (!d.moved && e.target === canvas && calib.mode) {
      digi.lastClick = { calibration: calib.mode, u, v };
      calibClick(u, v);
    } else if (!d.moved && e.target === canvas) {
      digi.lastClick = { marker: digi.markers[digi.current], u, v };
      place(u, v);
    }
  });

  (async () => {
    try {
      const listing = await getJson('/api/files');
      const list = $('video-list');
      const videos = listing.files.filter((f) => f.kind === 'video');
      for (const f of videos) {
        const li = document.createElement('li');
        const b = document.createElement('button');
        b.type = 'button';
        b.textContent = f.path;
        b.dataset.path = f.path;
        b.addEventListener('click', () => { pause(); open(f.path); });
        li.appendChild(b);
        list.appendChild(li);
      }
      const first = listing.open || (videos[0] && videos[0].path);
      if (first) await open(first);
      else status.textContent = 'no video in ' + listing.root;
    } catch (e) {
      status.textContent = String(e.message || e);
    }
  })();

  window.kinanimStudio = {
    frame: () => state.frame,
    shown: () => state.shown,
    shownAt: () => state.shownAt,
    info: () => state.info,
    show,
    open,
    // A frame pixel's centre on the canvas (canvas pixels).
    toCanvas,
    // The canvas's size on the page, CSS pixels per canvas pixel.
    cssPerCanvas: () => canvas.getBoundingClientRect().width / canvas.width,
    samples: () => JSON.parse(snapshot()),
    current: () => digi.markers[digi.current],
    saves: () => digi.saves,
    tracks: () => digi.tracks,
    calibration: () => ({ plane: planeFile(), report: calib.report }),
    lastClick: () => digi.lastClick,
  };
})();
