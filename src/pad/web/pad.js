// robodraw pad: the page. Served from the binary (src/pad/web/pad.js).
//
// The tab holds its whole state (settings, drawing, undo history) and
// sends it with every request, so the server keeps nothing per tab. Every
// change asks for a preview (`until: "map"`), then, when no newer change is
// waiting, for the plan behind it (`until: "check"`): the latest change
// wins and stale answers are dropped. Errors are shown as the CLI words
// them. `document.body.dataset` tells tests what the page has done.

import * as THREE from 'three';
import { OrbitControls } from '/vendor/OrbitControls.js';

const $ = (id) => document.getElementById(id);
const state = {
  settings: null,       // as the server's Settings (mm, deg, N)
  pattern: null,        // {page_mm, strokes: [{points, pressure}]}
  patternDirty: false,  // false: the job's own pattern file is used
  history: [], future: [],
  generation: 0,        // bumped by every change
  // One preview and one background check may be in flight at once: the
  // server stops the check within milliseconds when the preview comes.
  previewInFlight: false,
  checkInFlight: false,
  changedAt: 0,         // performance.now() of the newest change
  timings: [],          // change → preview drawn (its frame rasterised), ms
  renderMs: [],         // how long each render of the scene took, ms
  queuedMs: [],         // per timing: from the change to its request (behind one in flight), ms
  requestMs: [],        // per timing: the preview's round trip to the server, ms
  showMs: [],           // per timing: putting the preview into the page (lines, tables, render), ms
  frameWaitMs: [],      // per timing: from the preview put into the page to its frame drawn, ms
  segmentCached: [],    // per timing: whether that preview's `segment` was cached
};
window.padTimings = state.timings;
window.padSegmentCached = state.segmentCached;
window.padRenderMs = state.renderMs;
window.padQueuedMs = state.queuedMs;
window.padRequestMs = state.requestMs;
window.padShowMs = state.showMs;
window.padFrameWaitMs = state.frameWaitMs;

// ---------------------------------------------------------------- API

async function api(path, body) {
  const init = body === undefined ? {} : {
    method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(body),
  };
  const r = await fetch(path, init);
  let v;
  try { v = await r.json(); } catch { v = { error: `error: ${r.status} ${r.statusText}` }; }
  if (!r.ok) throw new Error(v.error || `error: ${r.status}`);
  return v;
}

function edit() {
  return { settings: state.settings, pattern: state.patternDirty ? state.pattern : null };
}

// ---------------------------------------------------------------- drawing canvas

const draw = $('draw');
const ctx = draw.getContext('2d');
let current = null; // stroke being drawn

function pageScale() {
  const [w, h] = state.pattern.page_mm;
  const s = Math.min(draw.width / w, draw.height / h);
  return { s, ox: (draw.width - w * s) / 2, oy: (draw.height - h * s) / 2 };
}

function redraw() {
  const r = draw.getBoundingClientRect();
  const dpr = window.devicePixelRatio || 1;
  if (draw.width !== Math.round(r.width * dpr)) {
    draw.width = Math.round(r.width * dpr);
    draw.height = Math.round(r.height * dpr);
  }
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.clearRect(0, 0, draw.width, draw.height);
  if (!state.pattern) return;
  const { s, ox, oy } = pageScale();
  const [w, h] = state.pattern.page_mm;
  ctx.strokeStyle = '#ccc';
  ctx.strokeRect(ox, oy, w * s, h * s);
  ctx.lineCap = 'round';
  ctx.lineJoin = 'round';
  ctx.strokeStyle = '#111';
  const strokes = current ? [...state.pattern.strokes, current] : state.pattern.strokes;
  for (const st of strokes) {
    // Line width follows the pen's pressure, as the saved pressures will.
    for (let i = 0; i < st.points.length; i++) {
      const a = st.points[Math.max(0, i - 1)], b = st.points[i];
      ctx.lineWidth = (1 + 4 * st.pressure[i]) * (window.devicePixelRatio || 1);
      ctx.beginPath();
      ctx.moveTo(ox + a[0] * s, oy + a[1] * s);
      ctx.lineTo(ox + b[0] * s + (i === 0 ? 0.01 : 0), oy + b[1] * s);
      ctx.stroke();
    }
  }
  $('page').textContent = `${round(w, 1)} × ${round(h, 1)} mm page, ${state.pattern.strokes.length} strokes`;
}

function toPage(e) {
  const r = draw.getBoundingClientRect();
  const dpr = draw.width / r.width;
  const { s, ox, oy } = pageScale();
  const [w, h] = state.pattern.page_mm;
  const x = ((e.clientX - r.left) * dpr - ox) / s, y = ((e.clientY - r.top) * dpr - oy) / s;
  return [clamp(round(x, 3), 0, w), clamp(round(y, 3), 0, h)];
}

// A mouse reports pressure 0.5 while a button is down; a pen and touch report their own.
const pressureOf = (e) => clamp(round(e.pressure || (e.buttons ? 0.5 : 0), 3), 0, 1);

function addPoint(e) {
  const p = toPage(e);
  const last = current.points[current.points.length - 1];
  if (last && Math.hypot(p[0] - last[0], p[1] - last[1]) < 0.2) return; // 0.2 mm: below the pen's width
  current.points.push(p);
  current.pressure.push(pressureOf(e));
}

draw.addEventListener('pointerdown', (e) => {
  if (!state.pattern || e.button !== 0) return;
  draw.setPointerCapture(e.pointerId);
  current = { points: [], pressure: [] };
  addPoint(e);
  redraw();
});
draw.addEventListener('pointermove', (e) => {
  if (!current) return;
  const events = e.getCoalescedEvents ? e.getCoalescedEvents() : [e];
  for (const c of (events.length ? events : [e])) addPoint(c);
  redraw();
});
const endStroke = () => {
  if (!current) return;
  const st = current;
  current = null;
  if (st.points.length) changePattern([...state.pattern.strokes, st]);
};
draw.addEventListener('pointerup', endStroke);
draw.addEventListener('pointercancel', endStroke);

function changePattern(strokes, page_mm) {
  state.history.push(state.pattern);
  state.future = [];
  state.pattern = { page_mm: page_mm || state.pattern.page_mm, strokes };
  state.patternDirty = true;
  redraw();
  changed();
}

$('undo').onclick = () => {
  if (!state.history.length) return;
  state.future.push(state.pattern);
  state.pattern = state.history.pop();
  state.patternDirty = true;
  redraw(); changed();
};
$('redo').onclick = () => {
  if (!state.future.length) return;
  state.history.push(state.pattern);
  state.pattern = state.future.pop();
  state.patternDirty = true;
  redraw(); changed();
};
$('clear').onclick = () => changePattern([]);
document.addEventListener('keydown', (e) => {
  if ((e.ctrlKey || e.metaKey) && e.key.toLowerCase() === 'z') {
    e.preventDefault();
    (e.shiftKey ? $('redo') : $('undo')).onclick();
  }
});
$('load').onchange = async (e) => {
  const f = e.target.files[0];
  if (!f) return;
  try {
    const p = await api('/api/import', { name: f.name, text: await f.text() });
    changePattern(p.strokes, p.page_mm);
    $('pattern-note').textContent = `loaded ${f.name}`;
  } catch (err) { showError(err.message); }
  e.target.value = '';
};

// ---------------------------------------------------------------- 3D view

const view = $('view');
const overlay = $('view-lines');
const octx = overlay.getContext('2d');

// The WebGL renderer's name. A software rasteriser (SwiftShader in headless
// Chromium or on a machine without a GPU, llvmpipe) draws every sample of a
// multisampled frame on the CPU: 4× the work per frame. So no
// multisampling there; a GPU keeps it.
function glRenderer() {
  try {
    const gl = document.createElement('canvas').getContext('webgl2');
    const info = gl.getExtension('WEBGL_debug_renderer_info');
    const name = gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER);
    const lose = gl.getExtension('WEBGL_lose_context');
    if (lose) lose.loseContext();
    return String(name);
  } catch (err) {
    return '';
  }
}
window.padGlRenderer = glRenderer();
const softwareGl = /swiftshader|llvmpipe|softpipe|software/i.test(window.padGlRenderer);
const renderer = new THREE.WebGLRenderer({ canvas: view, antialias: false, preserveDrawingBuffer: true });
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xe9ecef);
const camera = new THREE.PerspectiveCamera(35, 1, 0.1, 1e6);
camera.up.set(0, 0, 1);
const controls = new OrbitControls(camera, view);
scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
scene.add(sun);
let meshObject = null, anchorMarker = null, meshSize = 100;

// The 3D view is two canvases. The object (mesh, anchor marker,
// background) is drawn with WebGL only when it or the view changes; the
// lines (mapped pattern, pen path, lifts, ink) are drawn on a 2D canvas
// laid over it, so a preview redraws only them. Why: in software GL
// (SwiftShader in headless Chromium, the e2e test's browser) one WebGL
// frame of the Stanford bunny costs 130–260 ms on the project's 2-core VM,
// and even a frame that redraws only a 55×69 px rectangle of lines costs
// 6–106 ms (measured with a fence); 2D lines cost about a millisecond.
//
// Lines behind the object stay hidden as they were with WebGL's depth test:
// with each object frame its depth buffer is read back (asynchronously, a
// fence and a pixel-pack buffer), and a line's vertex is drawn only where it
// is not farther than the surface under it (the farthest of the 3×3 pixels
// around, plus 1 % of the object's size: the lines lie on the surface and
// are sampled about a millimetre apart). A segment is drawn when both its
// ends are visible. Until the depth of a new view has arrived (a frame or
// two on a GPU, one object frame in software GL) the visibility is that of
// the view before, so lines may show or hide wrongly for that long while the
// view is being turned; they are right when it stops.
const lines = { pattern: [], draw: [], lift: [], ink: [] };
const colours = { pattern: '#d62828', draw: '#1d4ed8', lift: '#f59e0b', ink: '#15803d' };
const objectView = makeObjectView();
let objectChanged = true;

function quad(fragmentShader, uniforms) {
  const m = new THREE.ShaderMaterial({
    uniforms,
    vertexShader: 'varying vec2 vUv;\nvoid main() { vUv = uv; gl_Position = vec4(position.xy, 0.0, 1.0); }',
    fragmentShader, depthTest: false, depthWrite: false,
  });
  const q = new THREE.Mesh(new THREE.PlaneGeometry(2, 2), m);
  q.frustumCulled = false;
  const s = new THREE.Scene();
  s.add(q);
  return s;
}

// The object drawn into a texture with its depth; copied to the canvas, and
// its depth packed into 24 bits of RGBA8 for the read-back.
function makeObjectView() {
  const target = new THREE.WebGLRenderTarget(1, 1, {
    depthTexture: new THREE.DepthTexture(1, 1), samples: softwareGl ? 0 : 4,
  });
  target.texture.colorSpace = THREE.SRGBColorSpace; // stored as shown: no banding in 8 bits
  const packed = new THREE.WebGLRenderTarget(1, 1);
  const copy = quad([
    'uniform sampler2D tColour;', 'varying vec2 vUv;',
    'void main() {', '  gl_FragColor = texture2D(tColour, vUv);', '  #include <colorspace_fragment>', '}',
  ].join('\n'), { tColour: { value: target.texture } });
  const pack = quad([
    'uniform sampler2D tDepth;', 'varying vec2 vUv;',
    'void main() {',
    '  float v = floor(texture2D(tDepth, vUv).r * 16777215.0 + 0.5);',
    '  float r = floor(v / 65536.0); v -= r * 65536.0;',
    '  float g = floor(v / 256.0);',
    '  gl_FragColor = vec4(r, g, v - g * 256.0, 255.0) / 255.0;',
    '}',
  ].join('\n'), { tDepth: { value: target.depthTexture } });
  // depth: the newest depth read back, with the camera it was drawn with.
  return { target, packed, copy, pack, depth: null, pending: null, asked: 0, unfenced: false };
}

// Call when the object or the view changes (not the lines).
function objectMoved() { objectChanged = true; }

function render() {
  const w = view.clientWidth, h = view.clientHeight;
  if (view.width !== Math.round(w * devicePixelRatio) || view.height !== Math.round(h * devicePixelRatio)) {
    renderer.setPixelRatio(devicePixelRatio);
    renderer.setSize(w, h, false);
    overlay.width = view.width;
    overlay.height = view.height;
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    objectChanged = true;
  }
  const t0 = performance.now();
  if (objectChanged) {
    drawObject(objectView);
    objectChanged = false;
  }
  drawLines();
  if (state.renderMs.length < 10000) state.renderMs.push(performance.now() - t0); // a diagnostic: bounded
}

function drawObject(o) {
  sun.position.copy(camera.position);
  camera.updateMatrixWorld();
  o.target.setSize(view.width, view.height);
  o.packed.setSize(view.width, view.height);
  renderer.setRenderTarget(o.target);
  renderer.render(scene, camera);
  renderer.setRenderTarget(null);
  renderer.render(o.copy, camera);
  renderer.setRenderTarget(o.packed);
  renderer.render(o.pack, camera);
  renderer.setRenderTarget(null);
  o.unfenced = true;
  document.body.dataset.view = 'drawing';
  const asked = ++o.asked;
  const seen = {
    w: view.width, h: view.height, near: camera.near, far: camera.far,
    viewMatrix: camera.matrixWorldInverse.clone(), projection: camera.projectionMatrix.clone(),
  };
  const buffer = new Uint8Array(view.width * view.height * 4);
  o.pending = renderer.readRenderTargetPixelsAsync(o.packed, 0, 0, seen.w, seen.h, buffer).then(() => {
    if (asked !== o.asked) return; // a newer view is on its way
    o.depth = { ...seen, buffer };
    o.pending = null;
    drawLines();
    document.body.dataset.view = 'drawn'; // the lines hidden by this view's depth
  });
}

// Whether `q` (object frame, mm) is not behind the object's surface in the
// view `d` (a depth read back) was drawn in.
const inView = new THREE.Vector3(), inClip = new THREE.Vector3();
function visibleIn(d, q, eps) {
  inView.set(q[0], q[1], q[2]).applyMatrix4(d.viewMatrix);
  inClip.copy(inView).applyMatrix4(d.projection);
  if (!(Math.abs(inClip.z) <= 1)) return false;
  const x = Math.floor((inClip.x + 1) / 2 * d.w), y = Math.floor((inClip.y + 1) / 2 * d.h);
  if (x < 0 || y < 0 || x >= d.w || y >= d.h) return true; // off the view: clipped by the canvas
  let far = 0;
  for (let j = Math.max(0, y - 1); j <= Math.min(d.h - 1, y + 1); j++) {
    for (let i = Math.max(0, x - 1); i <= Math.min(d.w - 1, x + 1); i++) {
      const k = 4 * (j * d.w + i), b = d.buffer;
      far = Math.max(far, (b[k] * 65536 + b[k + 1] * 256 + b[k + 2]) / 16777215);
    }
  }
  if (far >= 1) return true; // the background
  // Window depth to the distance along the view axis (perspective).
  const surface = (d.near * d.far) / (d.far - far * (d.far - d.near));
  return -inView.z <= surface + eps;
}

function drawLines() {
  octx.clearRect(0, 0, overlay.width, overlay.height);
  const d = objectView.depth;
  if (!d) return; // drawn when the depth arrives
  const eps = 0.01 * meshSize, W = overlay.width, H = overlay.height;
  const p = new THREE.Vector3();
  const toCanvas = (q) => {
    p.set(q[0], q[1], q[2]).project(camera);
    return [(p.x + 1) / 2 * W, (1 - p.y) / 2 * H, Math.abs(p.z) <= 1];
  };
  octx.lineWidth = 1.5 * devicePixelRatio;
  octx.lineJoin = 'round';
  for (const [name, polylines] of Object.entries(lines)) {
    octx.strokeStyle = colours[name];
    octx.beginPath();
    for (const l of polylines) {
      let joined = false; // whether the previous vertex was drawn
      for (const q of l) {
        const c = toCanvas(q);
        const shown = c[2] && visibleIn(d, q, eps);
        if (shown) joined ? octx.lineTo(c[0], c[1]) : octx.moveTo(c[0], c[1]);
        joined = shown;
      }
    }
    octx.stroke();
  }
}

controls.addEventListener('change', () => { objectMoved(); render(); });
window.addEventListener('resize', () => { render(); redraw(); });

async function loadMesh() {
  const m = await api('/api/mesh');
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(m.positions_mm, 3));
  g.setIndex(m.faces);
  g.computeVertexNormals();
  g.computeBoundingSphere();
  // Pushed back in depth so the lines drawn on the surface stay visible.
  const mat = new THREE.MeshLambertMaterial({ color: 0xd9cbb5, side: THREE.DoubleSide,
    polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1 });
  meshObject = new THREE.Mesh(g, mat);
  scene.add(meshObject);
  const { center, radius } = g.boundingSphere;
  meshSize = radius;
  controls.target.copy(center);
  camera.position.copy(center).add(new THREE.Vector3(-2.2 * radius, -2.6 * radius, 1.4 * radius));
  camera.near = radius / 100; camera.far = radius * 100;
  camera.updateProjectionMatrix();
  controls.update();
  const marker = new THREE.Mesh(new THREE.SphereGeometry(radius / 60, 16, 12),
    new THREE.MeshBasicMaterial({ color: 0x7c3aed }));
  anchorMarker = marker;
  scene.add(marker);
  showAnchor();
  objectMoved();
  render();
  document.body.dataset.mesh = 'ready';
}

// A layer's polylines (object frame, mm), drawn at the next render.
function setLines(name, polylines) {
  lines[name] = (polylines || []).filter((l) => l.length >= 2);
}
// A click (not a drag) on the surface sets the anchor.
let downAt = null;
view.addEventListener('pointerdown', (e) => { downAt = [e.clientX, e.clientY]; });
view.addEventListener('pointerup', (e) => {
  if (!downAt || !meshObject) return;
  const moved = Math.hypot(e.clientX - downAt[0], e.clientY - downAt[1]);
  downAt = null;
  if (moved > 4) return;
  const r = view.getBoundingClientRect();
  const ndc = new THREE.Vector2(((e.clientX - r.left) / r.width) * 2 - 1, -((e.clientY - r.top) / r.height) * 2 + 1);
  const ray = new THREE.Raycaster();
  ray.setFromCamera(ndc, camera);
  const hit = ray.intersectObject(meshObject)[0];
  if (!hit) return;
  state.settings.anchor_mm = hit.point.toArray().map((v) => round(v, 2));
  showAnchor();
  changed();
});

function showAnchor() {
  const a = state.settings && state.settings.anchor_mm;
  $('anchor').textContent = a ? `[${a.join(', ')}] mm` : "(largest chart's centre)";
  if (anchorMarker) {
    anchorMarker.visible = !!a;
    if (a) anchorMarker.position.set(...a);
    objectMoved();
    render();
  }
}

// ---------------------------------------------------------------- controls

const sliders = { size: 'size_mm', rotation: 'rotation_deg', speed: 'speed_mm_s', force: 'force_n' };

function showSettings() {
  const s = state.settings;
  for (const [id, key] of Object.entries(sliders)) {
    const v = s[key] ?? (id === 'size' ? null : 0);
    if (v !== null) $(id).value = v;
    $(`${id}-out`).textContent = v === null ? 'fit by gamma' : v;
  }
  $('up').value = s.up ? s.up.join(',') : '';
  $('clip').checked = s.clip;
}

for (const [id, key] of Object.entries(sliders)) {
  $(id).addEventListener('input', () => {
    state.settings[key] = Number($(id).value);
    $(`${id}-out`).textContent = $(id).value;
    changed();
  });
}
$('up').onchange = () => {
  const v = $('up').value;
  state.settings.up = v ? v.split(',').map(Number) : null;
  changed();
};
$('clip').onchange = () => { state.settings.clip = $('clip').checked; changed(); };

// ---------------------------------------------------------------- planning

function changed() {
  state.generation += 1;
  state.changedAt = performance.now();
  document.body.dataset.generation = state.generation;
  plan();
}

// The plan behind the preview waits this long after the last change, so a
// dragged slider's previews do not queue behind `check`.
const CHECK_DELAY_MS = 150;

async function plan() {
  if (state.previewInFlight) return; // the answer's handler asks again for the newest state
  state.previewInFlight = true;
  const gen = state.generation, started = state.changedAt;
  let ok = false;
  try {
    const asked = performance.now();
    const preview = await api('/api/plan', { ...edit(), until: 'map' });
    if (gen === state.generation) {
      const answered = performance.now();
      showPlan(preview, false); // renders
      const shown = performance.now();
      await drawn();
      const frame = performance.now();
      state.timings.push(performance.now() - started);
      state.queuedMs.push(asked - started);
      state.requestMs.push(answered - asked);
      state.showMs.push(shown - answered);
      state.frameWaitMs.push(frame - shown);
      state.segmentCached.push((preview.stages || []).some((s) => s.stage === 'segment' && s.status === 'cached'));
      document.body.dataset.preview = gen;
      ok = preview.ok;
    }
  } catch (err) {
    showError(err.message);
    document.body.dataset.preview = gen;
  } finally {
    state.previewInFlight = false;
  }
  if (gen !== state.generation) plan();
  else if (ok) setTimeout(() => planCheck(gen), CHECK_DELAY_MS);
}

// Resolves when the preview is on its way to the screen: the object's
// depth read back if a new view was drawn (the lines are drawn with it),
// that WebGL frame completed (a fence, polled between tasks: in software GL
// the next animation frame comes while a WebGL frame is still being
// rasterised), the 2D lines rasterised (reading a pixel back forces it),
// and then the next animation frame begun (the one that composites them).
// A preview that drew no WebGL (the usual case) waits for no fence: one
// would wait for whatever else the GPU process does (in headless Chromium
// it also composites and rasterises the page), which the animation frame
// already waits for when the page's frames are late.
async function drawn() {
  // A view drawn meanwhile replaces the read-back awaited: wait for the newest.
  while (objectView.pending) await objectView.pending;
  if (objectView.unfenced) {
    objectView.unfenced = false;
    await glFinished();
  }
  octx.getImageData(0, 0, 1, 1);
  await new Promise((resolve) => requestAnimationFrame(resolve));
}

function glFinished() {
  const gl = renderer.getContext();
  const sync = gl.fenceSync(gl.SYNC_GPU_COMMANDS_COMPLETE, 0);
  gl.flush();
  return new Promise((resolve) => {
    const poll = () => {
      if (gl.getSyncParameter(sync, gl.SYNC_STATUS) !== gl.SIGNALED) return setTimeout(poll, 2);
      gl.deleteSync(sync);
      resolve();
    };
    setTimeout(poll, 0);
  });
}

async function planCheck(gen) {
  // A preview in flight asks for its own check when it is shown.
  if (gen !== state.generation || state.checkInFlight || state.previewInFlight) return;
  state.checkInFlight = true;
  try {
    const full = await api('/api/plan', { ...edit(), until: 'check' });
    // A check stopped by a newer preview is that preview's to follow.
    if (gen === state.generation && !full.stopped) { showPlan(full, true); document.body.dataset.checked = gen; }
  } catch (err) {
    if (gen === state.generation) showError(err.message);
  } finally {
    state.checkInFlight = false;
  }
  // A preview that finished while this check ran asked for its own check
  // and was turned away: ask again for the newest state.
  if (gen !== state.generation && !state.previewInFlight) {
    const newest = state.generation;
    setTimeout(() => planCheck(newest), CHECK_DELAY_MS);
  }
}

function showPlan(p, full) {
  const rows = p.stages.map((s) => `<tr><td>${s.stage}</td><td class="${s.status}">${s.status}</td><td>${s.seconds.toFixed(3)}</td></tr>`);
  if (!full && p.ok) rows.push('<tr><td>spline … check</td><td class="pending">planning</td><td></td></tr>');
  $('stages').tBodies[0].innerHTML = rows.join('');
  showError(p.error);
  if (p.map) {
    setLines('pattern', p.map.strokes.map((s) => s.points_mm));
    $('distortion').tBodies[0].innerHTML = p.map.strokes.map((s, i) =>
      `<tr><td>${i} (pattern ${s.pattern_stroke})</td><td>${signed(s.length_error_pct)} %</td><td>${s.max_corner_angle_error_deg.toFixed(2)}°</td></tr>`).join('');
  } else if (!p.ok) {
    setLines('pattern', []);
    $('distortion').tBodies[0].innerHTML = '';
  }
  if (full || !p.ok) {
    setLines('draw', p.path ? p.path.draw_mm : []);
    setLines('lift', p.path ? p.path.lift_mm : []);
  }
  const c = p.check;
  $('check').innerHTML = !c ? '' : c.feasible
    ? `<p class="ok">check: ${escape(c.message)}</p>`
    : `<p class="refused">check: refused (see the error above)</p>`;
  render();
}

function showError(message) {
  $('error').hidden = !message;
  $('error').textContent = message || '';
}

// ---------------------------------------------------------------- save, simulate

$('save').onclick = async () => {
  $('save-note').textContent = 'saving…';
  try {
    const r = await api('/api/save', { ...edit(), pattern_file: state.patternDirty ? $('save-name').value : null });
    state.patternDirty = false;
    $('save-note').textContent = `saved ${r.job}${r.changed ? '' : ' (no change)'}; pattern ${r.pattern_file}`;
    document.body.dataset.saved = (Number(document.body.dataset.saved || 0) + 1).toString();
  } catch (err) {
    $('save-note').textContent = 'not saved';
    showError(err.message);
  }
};

$('simulate').onclick = async () => {
  $('metrics').innerHTML = '<p>simulating…</p>';
  try {
    const r = await api('/api/simulate', edit());
    showPlan(r, true);
    if (r.execute) {
      setLines('ink', r.execute.ink_mm);
      const m = r.execute.metrics;
      $('metrics').innerHTML = `<h3>Simulation (${escape(r.execute.mode)})</h3>
        <table><tr><td>duration</td><td>${m.duration_s.toFixed(2)} s</td></tr>
        <tr><td>ink coverage</td><td>${(m.ink.coverage * 100).toFixed(1)} %</td></tr>
        <tr><td>ink deviation</td><td>mean ${m.ink.deviation_mm.mean.toFixed(3)}, p95 ${m.ink.deviation_mm.p95.toFixed(3)}, max ${m.ink.deviation_mm.max.toFixed(3)} mm</td></tr>
        <tr><td>faults</td><td>${r.execute.faults.length ? r.execute.faults.map((f) => escape(`${f.t_s.toFixed(2)} s ${f.kind}: ${f.message}`)).join('<br>') : 'none'}</td></tr></table>
        <details><summary>all metrics</summary><pre>${escape(JSON.stringify(m, null, 1))}</pre></details>`;
      render();
    } else {
      $('metrics').innerHTML = '';
    }
    document.body.dataset.simulated = '1';
  } catch (err) {
    $('metrics').innerHTML = '';
    showError(err.message);
  }
};

// ---------------------------------------------------------------- start

const round = (v, d) => Math.round(v * 10 ** d) / 10 ** d;
const clamp = (v, a, b) => Math.min(b, Math.max(a, v));
const signed = (v) => (v > 0 ? '+' : '') + v.toFixed(2);
const escape = (s) => String(s).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' }[c]));

async function start() {
  try {
    const j = await api('/api/job');
    $('job').textContent = j.job;
    $('save-name').value = j.save_as;
    state.settings = j.settings;
    state.pattern = j.pattern || { page_mm: [100, 100], strokes: [] };
    $('pattern-note').textContent = j.pattern_error || `pattern: ${j.pattern_file}`;
    showSettings();
    redraw();
    await loadMesh();
    changed();
  } catch (err) {
    showError(err.message);
    document.body.dataset.mesh = 'failed';
  }
}
start();
