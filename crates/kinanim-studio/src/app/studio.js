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
  const state = { path: null, info: null, frame: 0, playing: false, shown: -1, shownAt: 0 };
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

  function paint(img) {
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = '#222';
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    ctx.imageSmoothingEnabled = view.s < 4;
    ctx.setTransform(view.s, 0, 0, view.s, view.ox, view.oy);
    ctx.drawImage(img, 0, 0);
    ctx.setTransform(1, 0, 0, 1, 0, 0);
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
    if (e.target === numberBox) return;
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
  const toCanvas = (e) => {
    const r = canvas.getBoundingClientRect();
    return [((e.clientX - r.left) * canvas.width) / r.width, ((e.clientY - r.top) * canvas.height) / r.height];
  };
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    const [cx, cy] = toCanvas(e);
    const k = Math.exp(-e.deltaY * 0.002);
    const s = Math.max(0.05, Math.min(64, view.s * k));
    view.ox = cx - ((cx - view.ox) * s) / view.s;
    view.oy = cy - ((cy - view.oy) * s) / view.s;
    view.s = s;
    view.fitted = false;
    show(state.frame);
  }, { passive: false });
  let drag = null;
  canvas.addEventListener('mousedown', (e) => { drag = toCanvas(e); });
  window.addEventListener('mouseup', () => { drag = null; });
  window.addEventListener('mousemove', (e) => {
    if (!drag) return;
    const p = toCanvas(e);
    view.ox += p[0] - drag[0];
    view.oy += p[1] - drag[1];
    drag = p;
    view.fitted = false;
    show(state.frame);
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
    // A frame pixel's place on the canvas (canvas pixels), and back.
    toCanvas: (u, v) => [view.ox + view.s * u, view.oy + view.s * v],
  };
})();
