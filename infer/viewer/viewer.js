// posemend viewer: plays a posemend-viewer JSON (infer/pose_json.h) with three.js, and runs an
// exported ONNX model in the page with onnxruntime-web (wasm, one thread) through the JavaScript
// port of the pose pipeline (pipeline.js). Bundled by the CMake build with esbuild into
// viewer.bundle.js (an IIFE: the page also opens from file://).
//
// Colours are the paper's: green ground truth, red corrupted/raw input, blue denoised.
// window.posemendViewer exposes the state for tests and for the console.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

import * as P from './pipeline.js';

const LAYERS = [
  { key: 'ground_truth', label: 'ground truth', colour: 0x2fbf4f },
  { key: 'input', label: 'input (corrupted / raw)', colour: 0xe0483e },
  { key: 'output', label: 'denoised', colour: 0x3d7be0 },
];
const ERROR_FULL_SCALE_M = 0.1; // the error colour map saturates at 100 mm
const JOINT_RADIUS_M = 0.024;
const BONE_RADIUS_M = 0.014;

const $ = (id) => document.getElementById(id);

const state = {
  name: '',
  frames: 0,
  fps: 30,
  frame: 0,
  frameFloat: 0,
  playing: false,
  speed: 1,
  convention: 'native',
  seqs: { ground_truth: null, input: null, output: null }, // recordings (pipeline.js layout)
  fileOutput: null, // the recording's own output, kept to compare the in-browser result with
  occluded: [], // per frame: joint indices occluded in the input
  visible: { ground_truth: true, input: true, output: true },
  colourByError: true,
  markOccluded: true,
  follow: true,
  model: null, // { name, session, settings, meta }
  toDenoise: null, // the recording the model runs on
  inference: { status: 'idle', message: '', rows: 0, ms: 0, comparison: null, runs: 0 },
  renders: 0,
  error: '',
};

// ---------------------------------------------------------------------------------------------
// Scene

const canvas = $('scene');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x161a20);
const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 200);
camera.position.set(2.5, 1.8, 3.5);
const controls = new OrbitControls(camera, canvas);
controls.target.set(0, 1, 0);
controls.enableDamping = false;
scene.add(new THREE.HemisphereLight(0xffffff, 0x303040, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(3, 6, 4);
scene.add(sun);
let grid = null;

const sphere = new THREE.SphereGeometry(1, 20, 14);
const cylinder = new THREE.CylinderGeometry(1, 1, 1, 14, 1);
const ring = new THREE.TorusGeometry(1, 0.16, 10, 40);
const yAxis = new THREE.Vector3(0, 1, 0);

class Skeleton {
  constructor(colour, jointScale = 1) {
    this.group = new THREE.Group();
    this.boneMaterial = new THREE.MeshStandardMaterial({ color: colour, roughness: 0.55, metalness: 0.05 });
    this.baseColour = new THREE.Color(colour);
    this.joints = [];
    this.bones = [];
    for (let j = 0; j < P.JOINT_COUNT; ++j) {
      const m = new THREE.Mesh(sphere, new THREE.MeshStandardMaterial({ color: colour, roughness: 0.45, metalness: 0.05 }));
      m.scale.setScalar(JOINT_RADIUS_M * jointScale);
      this.group.add(m);
      this.joints.push(m);
      if (j > 0) {
        const b = new THREE.Mesh(cylinder, this.boneMaterial);
        this.group.add(b);
        this.bones.push(b);
      }
    }
    scene.add(this.group);
  }
  // Poses frame f of rec; hidden: joint indices not to draw; colours: per joint THREE.Color or null.
  update(rec, f, hidden, colours) {
    const p = (j) => {
      const i = (f * P.JOINT_COUNT + j) * 3;
      return new THREE.Vector3(rec.positions[i], rec.positions[i + 1], rec.positions[i + 2]);
    };
    const at = [];
    for (let j = 0; j < P.JOINT_COUNT; ++j) at.push(p(j));
    for (let j = 0; j < P.JOINT_COUNT; ++j) {
      const m = this.joints[j];
      m.visible = !hidden.has(j);
      m.position.copy(at[j]);
      m.material.color.copy(colours?.[j] ?? this.baseColour);
    }
    for (let j = 1; j < P.JOINT_COUNT; ++j) {
      const b = this.bones[j - 1];
      const parent = P.JOINT_PARENTS[j];
      const d = new THREE.Vector3().subVectors(at[j], at[parent]);
      const len = d.length();
      b.visible = !hidden.has(j) && !hidden.has(parent) && len > 1e-6;
      if (!b.visible) continue;
      b.position.addVectors(at[j], at[parent]).multiplyScalar(0.5);
      b.quaternion.setFromUnitVectors(yAxis, d.divideScalar(len));
      b.scale.set(BONE_RADIUS_M, len, BONE_RADIUS_M);
    }
  }
  drawnObjects() {
    if (!this.group.visible) return 0;
    return this.joints.filter((m) => m.visible).length + this.bones.filter((m) => m.visible).length;
  }
}

const skeletons = {
  ground_truth: new Skeleton(LAYERS[0].colour),
  input: new Skeleton(LAYERS[1].colour),
  output: new Skeleton(LAYERS[2].colour, 1.15),
};
const ringMaterial = new THREE.MeshBasicMaterial({ color: 0xff5a4f });
const rings = [];
for (let j = 0; j < P.JOINT_COUNT; ++j) {
  const r = new THREE.Mesh(ring, ringMaterial);
  r.scale.setScalar(0.05);
  r.visible = false;
  scene.add(r);
  rings.push(r);
}

function resize() {
  const stage = $('stage');
  const w = stage.clientWidth;
  const h = stage.clientHeight;
  renderer.setSize(w, h, false);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize);

// ---------------------------------------------------------------------------------------------
// Errors and colours

const STOPS = [
  [0.0, new THREE.Color(0xeaf2ff)],
  [0.5, new THREE.Color(0xffc93c)],
  [1.0, new THREE.Color(0xff2fd0)],
];
function errorColour(errorM) {
  const t = Math.min(Math.max(errorM / ERROR_FULL_SCALE_M, 0), 1);
  for (let k = 1; k < STOPS.length; ++k) {
    if (t <= STOPS[k][0]) {
      const [t0, c0] = STOPS[k - 1];
      const [t1, c1] = STOPS[k];
      return c0.clone().lerp(c1, (t - t0) / (t1 - t0));
    }
  }
  return STOPS[STOPS.length - 1][1].clone();
}

function jointError(a, b, f, j) {
  const i = (f * P.JOINT_COUNT + j) * 3;
  return Math.hypot(a.positions[i] - b.positions[i], a.positions[i + 1] - b.positions[i + 1], a.positions[i + 2] - b.positions[i + 2]);
}

// Mean error over joints (skipping `skip`), metres.
function meanError(a, b, f, skip) {
  let s = 0;
  let n = 0;
  for (let j = 0; j < P.JOINT_COUNT; ++j) {
    if (skip?.has(j)) continue;
    s += jointError(a, b, f, j);
    ++n;
  }
  return n ? s / n : NaN;
}

function sequenceMeanError(a, b, useOcclusions) {
  let s = 0;
  let n = 0;
  for (let f = 0; f < state.frames; ++f) {
    const skip = useOcclusions ? new Set(state.occluded[f]) : null;
    for (let j = 0; j < P.JOINT_COUNT; ++j) {
      if (skip?.has(j)) continue;
      s += jointError(a, b, f, j);
      ++n;
    }
  }
  return n ? s / n : NaN;
}

const mm = (m) => (Number.isFinite(m) ? `${(m * 1000).toFixed(1)} mm` : '–');

// ---------------------------------------------------------------------------------------------
// Loading

function setError(msg) {
  state.error = msg;
  $('message').textContent = msg;
  $('message').classList.toggle('error', Boolean(msg));
}

function setMessage(msg) {
  state.error = '';
  $('message').textContent = msg;
  $('message').classList.remove('error');
}

// A validated viewer document (or one made from a CSV) becomes what is shown.
function show(doc, name) {
  state.name = name;
  state.frames = doc.frames;
  state.fps = doc.fps;
  state.convention = doc.convention === 'unity' ? 'unity' : 'native';
  for (const { key } of LAYERS) state.seqs[key] = doc.sequences[key] ? P.recordingFromViewer(doc, key, false) : null;
  state.occluded = doc.occluded ? doc.occluded.map((l) => [...l]) : Array.from({ length: doc.frames }, () => []);
  state.toDenoise = doc.sequences.input ? P.recordingFromViewer(doc, 'input', true) : P.recordingFromViewer(doc, 'output', true);
  state.inference.comparison = null;
  state.frame = 0;
  state.frameFloat = 0;
  $('title-file').textContent = name;
  $('title-meta').textContent = `${doc.frames} frames at ${doc.fps} Hz · ${state.convention} convention`;
  const slider = $('scrub');
  slider.max = String(Math.max(doc.frames - 1, 0));
  slider.value = '0';
  slider.disabled = false;
  $('play').disabled = false;
  $('drop-hint').hidden = true;
  if (state.convention === 'unity') {
    // Unity's frame is the x mirror of ours: draw it mirrored back so that it reads right-handed.
    for (const key of Object.keys(state.seqs)) if (state.seqs[key]) state.seqs[key] = P.mirrorRecording(state.seqs[key]);
    state.displayMirrored = true;
  } else state.displayMirrored = false;
  state.fileOutput = state.seqs.output;
  state.inference.result = null;
  frameCamera();
  refreshLayers();
  refreshStats();
  draw();
}

// The recording shown in the native frame from a result in the document's convention.
function forDisplay(rec) {
  return state.displayMirrored ? P.mirrorRecording(rec) : rec;
}

function loadDocument(text, name) {
  let doc;
  try {
    doc = JSON.parse(text);
  } catch (e) {
    throw new Error(`${name}: not JSON (${e.message})`);
  }
  P.validateViewerJson(doc, name);
  show(doc, name);
  setMessage(`${name}: ${doc.frames} frames, sequences ${Object.keys(doc.sequences).join(', ')}`);
}

async function loadRecordingFile(file) {
  const text = await file.text();
  if (/\.csv$/i.test(file.name)) {
    const rec = P.parsePaperCsv(text, file.name);
    const doc = P.viewerDocFromRecording(rec);
    delete doc.sequences.output;
    show(doc, file.name);
    setMessage(`${file.name}: ${rec.frames} frames (the paper's CSV)`);
  } else loadDocument(text, file.name);
  await maybeDenoise();
}

// onnxruntime-web, loaded on first use: the UMD build (global `ort`), its wasm served beside it.
let ortPromise = null;
function loadOrt() {
  if (!ortPromise) {
    ortPromise = new Promise((resolve, reject) => {
      if (window.ort) return resolve(window.ort);
      const s = document.createElement('script');
      s.src = 'vendor/ort.wasm.min.js';
      s.onload = () => (window.ort ? resolve(window.ort) : reject(new Error('vendor/ort.wasm.min.js did not define ort')));
      s.onerror = () => reject(new Error('cannot load vendor/ort.wasm.min.js'));
      document.head.appendChild(s);
    }).then((ort) => {
      ort.env.wasm.wasmPaths = new URL('vendor/', window.location.href).href;
      ort.env.wasm.numThreads = 1;
      ort.env.wasm.proxy = false;
      return ort;
    });
  }
  return ortPromise;
}

async function loadModelFile(file) {
  const bytes = new Uint8Array(await file.arrayBuffer());
  const meta = P.readOnnxMetadata(bytes);
  const settings = P.settingsFromMetadata(meta, file.name);
  if (window.location.protocol === 'file:')
    throw new Error('in-browser denoising needs the page served over http (posemend view serves it); browsers do not load WebAssembly from file://');
  $('model-status').textContent = `${file.name}: loading onnxruntime-web…`;
  const ort = await loadOrt();
  const session = await ort.InferenceSession.create(bytes, { executionProviders: ['wasm'], graphOptimizationLevel: 'all' });
  if (!session.inputNames.includes('features') || !session.outputNames.includes('denoised'))
    throw new Error(`${file.name}: expected input 'features' and output 'denoised', got ${session.inputNames} -> ${session.outputNames}`);
  state.model = { name: file.name, session, settings, meta };
  const f = settings.formulation;
  const form = f.kind === 'plain' && f.window === 1 ? 'paper' : `${f.kind}, window ${f.window}${f.lookahead ? `, look-ahead ${f.lookahead}` : ''}`;
  $('model-status').textContent = `${file.name}: ${form}, alignment ${settings.alignment}, scale ${settings.scale}, ${settings.fps} Hz`;
  await maybeDenoise();
}

// Max absolute differences between two recordings (positions in metres; quaternions sign-free).
function compare(a, b) {
  let dp = 0;
  let dq = 0;
  for (let i = 0; i < a.positions.length; ++i) dp = Math.max(dp, Math.abs(a.positions[i] - b.positions[i]));
  for (let i = 0; i < a.rotations.length; i += 4) {
    let plus = 0;
    let minus = 0;
    for (let k = 0; k < 4; ++k) {
      plus = Math.max(plus, Math.abs(a.rotations[i + k] - b.rotations[i + k]));
      minus = Math.max(minus, Math.abs(a.rotations[i + k] + b.rotations[i + k]));
    }
    dq = Math.max(dq, Math.min(plus, minus));
  }
  return { positions: dp, rotations: dq };
}

async function maybeDenoise() {
  if (!state.model || !state.toDenoise) return;
  const inf = state.inference;
  inf.status = 'running';
  $('model-status').classList.remove('error');
  refreshInference();
  try {
    const chosen = $('filter').value;
    const own = state.model.settings.formulation?.filter;
    // "model": the model's own filter (its formulation's; none when it has none).
    const filter = chosen === 'model' ? own ?? { kind: 'none' } : { kind: chosen, window: 7, order: 2 };
    const { session, settings } = state.model;
    const ort = await loadOrt();
    let networkMs = 0;
    const t0 = performance.now();
    const result = await P.denoiseRecording(state.toDenoise, settings, async (rows, n, width) => {
      const t = performance.now();
      const out = await session.run({ features: new ort.Tensor('float32', rows, [n, width]) });
      networkMs += performance.now() - t;
      return out.denoised.data;
    }, filter);
    inf.ms = performance.now() - t0;
    inf.networkMs = networkMs;
    inf.rows = state.toDenoise.frames;
    inf.filter = chosen === 'model' ? `${filter.kind} (the model's)` : filter.kind;
    inf.result = result; // in the recording's convention
    state.seqs.output = forDisplay(result);
    inf.comparison = state.fileOutput ? compare(state.seqs.output, state.fileOutput) : null;
    inf.status = 'done';
    inf.runs += 1;
    state.visible.output = true;
    $('layer-output').checked = true;
  } catch (e) {
    inf.status = 'error';
    inf.message = e.message ?? String(e);
  }
  refreshInference();
  refreshLayers();
  refreshStats();
  draw();
}

// ---------------------------------------------------------------------------------------------
// Panels

function refreshLayers() {
  for (const { key } of LAYERS) {
    const present = Boolean(state.seqs[key]);
    const box = $(`layer-${key}`);
    box.disabled = !present;
    box.closest('label').classList.toggle('absent', !present);
    skeletons[key].group.visible = present && state.visible[key];
  }
  const hasTruth = Boolean(state.seqs.ground_truth && state.seqs.output);
  $('legend').hidden = !(hasTruth && state.colourByError && state.visible.output);
  $('colour-by-error').disabled = !hasTruth;
}

function refreshStats() {
  const truth = state.seqs.ground_truth;
  const rows = [];
  if (truth && state.seqs.input) rows.push(['input vs truth (tracked joints)', mm(sequenceMeanError(state.seqs.input, truth, true))]);
  if (truth && state.seqs.output) rows.push(['denoised vs truth (all joints)', mm(sequenceMeanError(state.seqs.output, truth, false))]);
  let occ = 0;
  for (const l of state.occluded) occ += l.length;
  rows.push(['occluded joints in the input', `${occ} in ${state.occluded.filter((l) => l.length).length} frames`]);
  $('stats').innerHTML = rows.map(([k, v]) => `<tr><th>${k}</th><td>${v}</td></tr>`).join('');
}

function refreshInference() {
  const inf = state.inference;
  const el = $('inference-status');
  el.classList.toggle('error', inf.status === 'error');
  if (inf.status === 'running') el.textContent = 'denoising…';
  else if (inf.status === 'error') el.textContent = inf.message;
  else if (inf.status === 'done') {
    let s = `${inf.rows} frames denoised in ${inf.ms.toFixed(0)} ms (network ${inf.networkMs.toFixed(0)} ms), filter ${inf.filter}`;
    if (inf.comparison)
      s += `; against the file's own output (same model and filter: ~1e-6; another model or filter differs): ` +
        `${inf.comparison.positions.toExponential(1)} m, rotations ${inf.comparison.rotations.toExponential(1)}`;
    el.textContent = s;
  } else el.textContent = state.model ? 'drop or pick a recording' : 'drop or pick an exported model (.onnx) and a recording';
  $('filter').disabled = !state.model;
}

// ---------------------------------------------------------------------------------------------
// Drawing

// The camera looks at the body (about 2 m across) at the current frame, from its front-left; the
// grid lies under the lowest joint of the whole recording.
function frameCamera() {
  const all = new THREE.Box3();
  const body = new THREE.Box3();
  for (const key of ['ground_truth', 'output', 'input']) {
    const rec = state.seqs[key];
    if (!rec) continue;
    for (let f = 0; f < state.frames; ++f) {
      const skip = key === 'input' ? new Set(state.occluded[f]) : null;
      for (let j = 0; j < P.JOINT_COUNT; ++j) {
        if (skip?.has(j)) continue;
        const i = (f * P.JOINT_COUNT + j) * 3;
        const v = new THREE.Vector3(rec.positions[i], rec.positions[i + 1], rec.positions[i + 2]);
        all.expandByPoint(v);
        if (f === state.frame) body.expandByPoint(v);
      }
    }
  }
  if (all.isEmpty()) return;
  const focus = body.isEmpty() ? all : body;
  const centre = focus.getCenter(new THREE.Vector3());
  const radius = Math.max(focus.getSize(new THREE.Vector3()).length() * 0.5, 0.9);
  controls.target.copy(centre);
  // Facing the body: the horizontal part of the waist's forward axis (+z of its rotation).
  const rec = state.seqs.ground_truth ?? state.seqs.output ?? state.seqs.input;
  const q = new THREE.Quaternion().fromArray(rec.rotations, state.frame * P.JOINT_COUNT * 4);
  const forward = new THREE.Vector3(0, 0, 1);
  if (q.lengthSq() > 0.5) forward.applyQuaternion(q.normalize());
  forward.y = 0;
  if (forward.lengthSq() < 1e-6) forward.set(0, 0, 1);
  forward.normalize();
  const side = new THREE.Vector3(forward.z, 0, -forward.x);
  const dir = forward.clone().multiplyScalar(0.85).addScaledVector(side, 0.5).add(new THREE.Vector3(0, 0.45, 0)).normalize();
  camera.position.copy(centre).addScaledVector(dir, radius * 3.3);
  camera.near = 0.01;
  camera.far = 500;
  camera.updateProjectionMatrix();
  controls.update();
  if (grid) scene.remove(grid);
  const size = all.getSize(new THREE.Vector3());
  const middle = all.getCenter(new THREE.Vector3());
  const extent = Math.ceil(Math.max(size.x, size.z, 2) + 4);
  grid = new THREE.GridHelper(extent, extent * 2, 0x5a6472, 0x343b47);
  grid.position.set(middle.x, all.min.y, middle.z);
  scene.add(grid);
  state.lastWaist = null;
}

function draw() {
  const f = state.frame;
  const truth = state.seqs.ground_truth;
  const occluded = new Set(state.occluded[f] ?? []);
  const none = new Set();
  if (state.frames > 0) {
    if (truth) skeletons.ground_truth.update(truth, f, none, null);
    if (state.seqs.input) skeletons.input.update(state.seqs.input, f, occluded, null);
    if (state.seqs.output) {
      let colours = null;
      if (truth && state.colourByError) {
        colours = [];
        for (let j = 0; j < P.JOINT_COUNT; ++j) colours.push(errorColour(jointError(state.seqs.output, truth, f, j)));
      }
      skeletons.output.update(state.seqs.output, f, none, colours);
    }
    // Occluded joints: a red ring where the model put them (else where the truth is).
    const where = state.seqs.output ?? truth ?? state.seqs.input;
    for (let j = 0; j < P.JOINT_COUNT; ++j) {
      const r = rings[j];
      r.visible = state.markOccluded && occluded.has(j) && state.visible.input && Boolean(state.seqs.input);
      if (!r.visible) continue;
      const i = (f * P.JOINT_COUNT + j) * 3;
      r.position.set(where.positions[i], where.positions[i + 1], where.positions[i + 2]);
      r.quaternion.copy(camera.quaternion);
    }
    if (state.follow && state.seqs.output) {
      const w = new THREE.Vector3().fromArray(state.seqs.output.positions, f * P.JOINT_COUNT * 3);
      if (state.lastWaist) {
        const d = new THREE.Vector3().subVectors(w, state.lastWaist);
        d.y = 0;
        camera.position.add(d);
        controls.target.add(d);
      }
      state.lastWaist = w;
    }
    // Frame readout.
    $('frame-counter').textContent = `frame ${f + 1} / ${state.frames}`;
    $('time').textContent = `${(f / state.fps).toFixed(2)} s`;
    const slider = $('scrub');
    if (Number(slider.value) !== f) slider.value = String(f);
    let s = '';
    if (truth && state.seqs.input) s += `input ${mm(meanError(state.seqs.input, truth, f, occluded))}`;
    if (truth && state.seqs.output) s += `${s ? ' · ' : ''}denoised ${mm(meanError(state.seqs.output, truth, f, null))}`;
    if (occluded.size) s += `${s ? ' · ' : ''}${occluded.size} occluded: ${[...occluded].map((j) => P.JOINT_NAMES[j]).join(', ')}`;
    $('frame-stats').textContent = s || '\u00a0';
  }
  for (const r of rings) if (r.visible) r.quaternion.copy(camera.quaternion);
  controls.update();
  renderer.render(scene, camera);
  state.renders += 1;
}

let last = null;
function tick(now) {
  if (state.playing && state.frames > 0) {
    if (last !== null) {
      state.frameFloat += ((now - last) / 1000) * state.fps * state.speed;
      if (state.frameFloat >= state.frames) state.frameFloat %= state.frames;
    }
    state.frame = Math.floor(state.frameFloat);
  }
  last = now;
  draw();
  requestAnimationFrame(tick);
}

function setFrame(f) {
  if (state.frames === 0) return;
  state.frame = Math.min(Math.max(Math.round(f), 0), state.frames - 1);
  state.frameFloat = state.frame;
  draw();
}

function setPlaying(on) {
  state.playing = on && state.frames > 0;
  $('play').textContent = state.playing ? '❚❚ pause' : '▶ play';
  $('play').setAttribute('aria-pressed', String(state.playing));
}

// ---------------------------------------------------------------------------------------------
// Wiring

function wire() {
  for (const { key } of LAYERS) {
    $(`layer-${key}`).addEventListener('change', (e) => {
      state.visible[key] = e.target.checked;
      refreshLayers();
      draw();
    });
  }
  $('colour-by-error').addEventListener('change', (e) => {
    state.colourByError = e.target.checked;
    refreshLayers();
    draw();
  });
  $('mark-occluded').addEventListener('change', (e) => {
    state.markOccluded = e.target.checked;
    draw();
  });
  $('follow').addEventListener('change', (e) => {
    state.follow = e.target.checked;
    state.lastWaist = null;
  });
  $('play').addEventListener('click', () => setPlaying(!state.playing));
  $('scrub').addEventListener('input', (e) => setFrame(Number(e.target.value)));
  $('speed').addEventListener('change', (e) => {
    state.speed = Number(e.target.value);
  });
  $('filter').addEventListener('change', () => maybeDenoise());
  $('model-file').addEventListener('change', (e) => e.target.files[0] && handleFile(e.target.files[0], 'model'));
  $('recording-file').addEventListener('change', (e) => e.target.files[0] && handleFile(e.target.files[0], 'recording'));
  $('reset-view').addEventListener('click', () => frameCamera());
  window.addEventListener('keydown', (e) => {
    if (e.target instanceof HTMLInputElement && e.target.type !== 'checkbox' && e.target.type !== 'range') return;
    if (e.code === 'Space') {
      setPlaying(!state.playing);
      e.preventDefault();
    } else if (e.code === 'ArrowRight') setFrame(state.frame + 1);
    else if (e.code === 'ArrowLeft') setFrame(state.frame - 1);
  });
  const stage = document.body;
  stage.addEventListener('dragover', (e) => {
    e.preventDefault();
    document.body.classList.add('dragging');
  });
  stage.addEventListener('dragleave', () => document.body.classList.remove('dragging'));
  stage.addEventListener('drop', (e) => {
    e.preventDefault();
    document.body.classList.remove('dragging');
    const files = [...(e.dataTransfer?.files ?? [])];
    // The model first, so that a recording dropped with it is denoised at once.
    files.sort((a, b) => Number(/\.onnx$/i.test(b.name)) - Number(/\.onnx$/i.test(a.name)));
    (async () => {
      for (const f of files) await handleFile(f, /\.onnx$/i.test(f.name) ? 'model' : 'recording');
    })();
  });
}

async function handleFile(file, kind) {
  try {
    if (kind === 'model') await loadModelFile(file);
    else await loadRecordingFile(file);
  } catch (e) {
    const msg = e.message ?? String(e);
    if (kind === 'model') {
      $('model-status').textContent = msg;
      $('model-status').classList.add('error');
      state.inference.status = 'error';
      state.inference.message = msg;
      refreshInference();
    } else setError(msg);
  }
}

function exposeState() {
  const plain = (rec) =>
    rec && { frames: rec.frames, convention: rec.convention, positions: Array.from(rec.positions), rotations: Array.from(rec.rotations) };
  window.posemendViewer = {
    get frame() { return state.frame; },
    get frames() { return state.frames; },
    get playing() { return state.playing; },
    get renders() { return state.renders; },
    get error() { return state.error; },
    get name() { return state.name; },
    get inference() {
      const { status, message, rows, ms, comparison, runs, filter } = state.inference;
      return { status, message, rows, ms, comparison, runs, filter, model: state.model?.name ?? null, settings: state.model?.settings ?? null };
    },
    // Per layer: in the recording, switched on, and how many joint and bone meshes are drawn.
    layers() {
      const out = {};
      for (const { key } of LAYERS)
        out[key] = { present: Boolean(state.seqs[key]), visible: state.visible[key], drawnObjects: state.seqs[key] ? skeletons[key].drawnObjects() : 0 };
      out.occludedMarkers = rings.filter((r) => r.visible).length;
      return out;
    },
    visibleSkeletons() {
      return Object.values(this.layers()).filter((l) => typeof l === 'object' && l.present && l.visible && l.drawnObjects > 0).length;
    },
    // The in-browser result in the recording's own convention (as the native JSON has it).
    browserOutput: () => plain(state.inference.result),
    setFrame,
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
  };
}

async function start() {
  wire();
  exposeState();
  resize();
  refreshLayers();
  refreshInference();
  requestAnimationFrame(tick);
  const params = new URLSearchParams(window.location.search);
  const data = params.get('data');
  try {
    if (data) {
      setMessage(`loading ${data}…`);
      const r = await fetch(data);
      if (!r.ok) throw new Error(`${data}: HTTP ${r.status}`);
      loadDocument(await r.text(), data.split('/').pop());
    } else if (window.location.protocol === 'file:') {
      // `posemend view --no-serve` writes the recording as a script: file:// pages cannot fetch.
      await new Promise((resolve) => {
        const s = document.createElement('script');
        s.src = 'recording.js';
        s.onload = resolve;
        s.onerror = resolve;
        document.head.appendChild(s);
      });
      if (window.posemendRecording) loadDocument(JSON.stringify(window.posemendRecording.data), window.posemendRecording.name);
    }
  } catch (e) {
    setError(e.message ?? String(e));
  }
  if (params.get('play') === '1') setPlaying(true);
  document.body.dataset.ready = '1';
}

start();
