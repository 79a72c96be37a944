// posemend's pose pipeline in JavaScript: a port of mocap/pipeline.cpp (encode/decode, feature
// layout version 1), of the feature Savitzky-Golay filter of mocap/savgol.cpp, of the network
// input rows of every formulation (infer/formulation.cpp: the causal hold of occluded features,
// the visibility flags and the window of K frames; the residual head is inside the exported
// graph) and of Denoiser::denoise (infer/denoiser.cpp), plus readers for the recordings the viewer takes
// (posemend-viewer JSON, infer/pose_json.h; the paper's CSV, mocap/pose_csv.h) and for the
// pipeline settings an exported ONNX model carries (infer/onnx_export.cpp).
//
// A plain ES module with no dependencies: the page (viewer.js) and the node tests
// (tests/viewer/check_port.mjs) import the same file. The network itself is passed in as a
// function, so the browser runs it with onnxruntime-web and the tests with either runtime.
//
// Layout (mocap/kinect17.h): 17 joints, waist first; a recording is
//   { frames, fps, convention: 'native'|'unity',
//     positions: Float64Array(frames * 17 * 3)  metres, [x, y, z] per joint,
//     rotations: Float64Array(frames * 17 * 4)  unit quaternions [qx, qy, qz, qw] (aligned convention),
//     confidence: Float32Array(frames * 17)     0 = occluded }
// Quaternions in this file are [x, y, z, w] arrays; the arithmetic follows Eigen's.

export const JOINT_COUNT = 17;
export const FEATURE_JOINT_COUNT = 16;
export const FEATURES_PER_JOINT = 7;
export const FEATURE_COUNT = FEATURE_JOINT_COUNT * FEATURES_PER_JOINT; // 112
export const FEATURE_LAYOUT_VERSION = 1;

export const JOINT_NAMES = Object.freeze([
  'waist', 'torso', 'collar', 'neck', 'head', 'left_shoulder', 'left_elbow', 'left_wrist',
  'right_shoulder', 'right_elbow', 'right_wrist', 'left_hip', 'left_knee', 'left_ankle',
  'right_hip', 'right_knee', 'right_ankle',
]);
export const JOINT_PARENTS = Object.freeze([-1, 0, 1, 2, 3, 2, 5, 6, 2, 8, 9, 0, 11, 12, 0, 14, 15]);

// ---------------------------------------------------------------------------------------------
// Quaternion and vector helpers (Eigen's formulas).

const IDENTITY = Object.freeze([0, 0, 0, 1]);

export function qmul(a, b) {
  return [
    a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1],
    a[3] * b[1] + a[1] * b[3] + a[2] * b[0] - a[0] * b[2],
    a[3] * b[2] + a[2] * b[3] + a[0] * b[1] - a[1] * b[0],
    a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2],
  ];
}

export function qconj(q) {
  return [-q[0], -q[1], -q[2], q[3]];
}

// Eigen's normalized(): a zero quaternion stays zero.
export function qnormalize(q) {
  const n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
  if (!(n2 > 0)) return [q[0], q[1], q[2], q[3]];
  const n = Math.sqrt(n2);
  return [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
}

// The same rotation on the qw >= 0 hemisphere.
export function positiveHemisphere(q) {
  return q[3] < 0 ? [-q[0], -q[1], -q[2], -q[3]] : q;
}

// q * v for a unit quaternion (Eigen's _transformVector).
export function qrotate(q, v) {
  let ux = q[1] * v[2] - q[2] * v[1];
  let uy = q[2] * v[0] - q[0] * v[2];
  let uz = q[0] * v[1] - q[1] * v[0];
  ux += ux; uy += uy; uz += uz;
  return [
    v[0] + q[3] * ux + (q[1] * uz - q[2] * uy),
    v[1] + q[3] * uy + (q[2] * ux - q[0] * uz),
    v[2] + q[3] * uz + (q[0] * uy - q[1] * ux),
  ];
}

// The yaw part of a rotation: the rotation about +y turning +z onto the horizontal projection
// of q * +z (identity when that projection vanishes). mocap/pipeline.cpp heading_of.
export function headingOf(q) {
  const f = qrotate(q, [0, 0, 1]);
  const h = Math.hypot(f[0], f[2]);
  if (h < 1e-9) return [0, 0, 0, 1];
  const half = 0.5 * Math.atan2(f[0], f[2]);
  return [0, Math.sin(half), 0, Math.cos(half)];
}

// The x mirror between the native frame and Unity's (mocap/geometry.h mirror_x): a mirrored copy.
export function mirrorRecording(rec) {
  const out = { ...rec, positions: Float64Array.from(rec.positions), rotations: Float64Array.from(rec.rotations) };
  for (let i = 0; i < out.positions.length; i += 3) out.positions[i] = -out.positions[i];
  for (let i = 0; i < out.rotations.length; i += 4) {
    out.rotations[i + 1] = -out.rotations[i + 1];
    out.rotations[i + 2] = -out.rotations[i + 2];
  }
  out.convention = rec.convention === 'unity' ? 'native' : 'unity';
  return out;
}

function pos(rec, f, j) {
  const i = (f * JOINT_COUNT + j) * 3;
  return [rec.positions[i], rec.positions[i + 1], rec.positions[i + 2]];
}

function rot(rec, f, j) {
  const i = (f * JOINT_COUNT + j) * 4;
  return [rec.rotations[i], rec.rotations[i + 1], rec.rotations[i + 2], rec.rotations[i + 3]];
}

function conf(rec, f, j) {
  return rec.confidence[f * JOINT_COUNT + j];
}

// ---------------------------------------------------------------------------------------------
// Encode / decode (mocap/pipeline.h).

// Mean of the 16 bone lengths of frame f over bones whose two joints are tracked; 0 if none is.
export function meanBoneLength(rec, f) {
  let sum = 0;
  let n = 0;
  for (let j = 1; j < JOINT_COUNT; ++j) {
    const p = JOINT_PARENTS[j];
    if (conf(rec, f, j) <= 0 || conf(rec, f, p) <= 0) continue;
    const a = pos(rec, f, j);
    const b = pos(rec, f, p);
    sum += Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    ++n;
  }
  return n === 0 ? 0 : sum / n;
}

// One frame: positions (17 [x,y,z]), rotations (17 quaternions), confidence (17 numbers).
// Writes 112 floats into out (a Float32Array view) and returns { occluded, transform }.
export function encodeFrame(positions, rotations, confidence, scale, alignment, out) {
  const waistPosition = positions[0];
  const waist = qnormalize(rotations[0]);
  const waistRotation = alignment === 'full' ? waist : headingOf(waist);
  const transform = {
    waistPosition,
    waistRotation,
    waistResidual: positiveHemisphere(qmul(qconj(waistRotation), waist)),
    scale,
  };
  const inverse = qconj(waistRotation);
  const invScale = scale > 0 ? 1 / scale : 0;
  let occluded = 0;
  for (let j = 1; j < JOINT_COUNT; ++j) {
    const o = (j - 1) * FEATURES_PER_JOINT;
    if (confidence[j] <= 0) {
      occluded |= 1 << (j - 1);
      continue;
    }
    const d = positions[j];
    const local = qrotate(inverse, [d[0] - waistPosition[0], d[1] - waistPosition[1], d[2] - waistPosition[2]]);
    const q = positiveHemisphere(qnormalize(qmul(inverse, rotations[j])));
    out[o] = local[0] * invScale;
    out[o + 1] = local[1] * invScale;
    out[o + 2] = local[2] * invScale;
    out[o + 3] = q[0];
    out[o + 4] = q[1];
    out[o + 5] = q[2];
    out[o + 6] = q[3];
  }
  // The occlusion encoding, after the fact so that it also covers parents encoded earlier.
  for (let j = 1; j < JOINT_COUNT; ++j) {
    if ((occluded & (1 << (j - 1))) === 0) continue;
    const o = (j - 1) * FEATURES_PER_JOINT;
    out.fill(0, o, o + 6);
    out[o + 6] = 1;
    const p = JOINT_PARENTS[j];
    if (p > 0) {
      const po = (p - 1) * FEATURES_PER_JOINT;
      out.fill(0, po + 3, po + 6);
      out[po + 6] = 1;
    }
  }
  return { occluded, transform };
}

// 112 features (array-like) and their frame's transform -> 17 positions and rotations.
export function decodeFrame(features, t) {
  const positions = [t.waistPosition.slice()];
  const rotations = [positiveHemisphere(qnormalize(qmul(t.waistRotation, t.waistResidual)))];
  for (let j = 1; j < JOINT_COUNT; ++j) {
    const o = (j - 1) * FEATURES_PER_JOINT;
    const p = qrotate(t.waistRotation, [features[o] * t.scale, features[o + 1] * t.scale, features[o + 2] * t.scale]);
    positions.push([t.waistPosition[0] + p[0], t.waistPosition[1] + p[1], t.waistPosition[2] + p[2]]);
    let q = [features[o + 3], features[o + 4], features[o + 5], features[o + 6]];
    const n = Math.hypot(q[0], q[1], q[2], q[3]);
    q = n > 1e-12 ? [q[0] / n, q[1] / n, q[2] / n, q[3] / n] : [0, 0, 0, 1];
    rotations.push(positiveHemisphere(qnormalize(qmul(t.waistRotation, q))));
  }
  return { positions, rotations };
}

// The running median of the per-frame mean bone length (StreamEncoder), kept as a sorted list.
class RunningMedian {
  constructor() {
    this.sorted = [];
  }
  push(v) {
    let lo = 0;
    let hi = this.sorted.length;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (this.sorted[mid] <= v) lo = mid + 1;
      else hi = mid;
    }
    this.sorted.splice(lo, 0, v);
  }
  value() {
    const n = this.sorted.length;
    if (n === 0) return 0;
    return n % 2 === 1 ? this.sorted[(n - 1) >> 1] : 0.5 * (this.sorted[n / 2 - 1] + this.sorted[n / 2]);
  }
}

function frameArrays(rec, f) {
  const positions = [];
  const rotations = [];
  const confidence = [];
  for (let j = 0; j < JOINT_COUNT; ++j) {
    positions.push(pos(rec, f, j));
    rotations.push(rot(rec, f, j));
    confidence.push(conf(rec, f, j));
  }
  return { positions, rotations, confidence };
}

// A whole recording (native convention) -> { frames, features: Float32Array(frames * 112),
// transforms, occluded: Uint16Array }. settings: { alignment: 'full'|'heading',
// scale: 'first-frame'|'running-median' } (mocap/pipeline.cpp encode_sequence).
export function encodeSequence(rec, settings) {
  const alignment = settings.alignment === 'heading' ? 'heading' : 'full';
  const frames = rec.frames;
  const features = new Float32Array(frames * FEATURE_COUNT);
  const transforms = new Array(frames);
  const occluded = new Uint16Array(frames);
  const row = (f) => features.subarray(f * FEATURE_COUNT, (f + 1) * FEATURE_COUNT);
  if (settings.scale === 'running-median') {
    // StreamEncoder::push, frame by frame.
    const median = new RunningMedian();
    let last = null;
    for (let f = 0; f < frames; ++f) {
      const a = frameArrays(rec, f);
      let sum = 0;
      let n = 0;
      for (let j = 1; j < JOINT_COUNT; ++j) {
        const p = JOINT_PARENTS[j];
        if (a.confidence[j] <= 0 || a.confidence[p] <= 0) continue;
        const u = a.positions[j];
        const v = a.positions[p];
        sum += Math.hypot(u[0] - v[0], u[1] - v[1], u[2] - v[2]);
        ++n;
      }
      if (n > 0) median.push(sum / n);
      if (a.confidence[0] <= 0 && last !== null) {
        // No waist this frame: encode against the last known waist.
        a.positions[0] = last.waistPosition;
        a.rotations[0] = qmul(last.waistRotation, last.waistResidual);
      }
      const r = encodeFrame(a.positions, a.rotations, a.confidence, median.value(), alignment, row(f));
      occluded[f] = r.occluded;
      transforms[f] = r.transform;
      last = r.transform;
    }
    return { frames, features, transforms, occluded };
  }
  // The paper: the first frame's mean bone length (the first frame with a tracked bone).
  let scale = 0;
  for (let f = 0; f < frames && scale <= 0; ++f) scale = meanBoneLength(rec, f);
  for (let f = 0; f < frames; ++f) {
    const a = frameArrays(rec, f);
    const r = encodeFrame(a.positions, a.rotations, a.confidence, scale, alignment, row(f));
    occluded[f] = r.occluded;
    transforms[f] = r.transform;
  }
  return { frames, features, transforms, occluded };
}

// Features (frames x 112) with the encoding's transforms -> a recording (native, confidence 1).
export function decodeSequence(enc, features, fps) {
  if (features.length !== enc.frames * FEATURE_COUNT) throw new Error('decodeSequence: features do not match the sequence');
  const out = {
    frames: enc.frames,
    fps,
    convention: 'native',
    positions: new Float64Array(enc.frames * JOINT_COUNT * 3),
    rotations: new Float64Array(enc.frames * JOINT_COUNT * 4),
    confidence: new Float32Array(enc.frames * JOINT_COUNT).fill(1),
  };
  for (let f = 0; f < enc.frames; ++f) {
    const d = decodeFrame(features.subarray(f * FEATURE_COUNT, (f + 1) * FEATURE_COUNT), enc.transforms[f]);
    for (let j = 0; j < JOINT_COUNT; ++j) {
      out.positions.set(d.positions[j], (f * JOINT_COUNT + j) * 3);
      out.rotations.set(d.rotations[j], (f * JOINT_COUNT + j) * 4);
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Savitzky-Golay on features (mocap/savgol.h).

export function validateSavgol(window, order) {
  if (!Number.isInteger(window) || window < 3 || window % 2 === 0)
    throw new Error(`Savitzky-Golay: window length must be odd and >= 3, got ${window}`);
  if (!Number.isInteger(order) || order < 0 || order >= window)
    throw new Error(`Savitzky-Golay: polynomial order must be in [0, window - 1] = [0, ${window - 1}], got ${order}`);
}

function chebyshevRow(x, p) {
  const row = new Array(p);
  row[0] = 1;
  if (p > 1) row[1] = x;
  for (let j = 2; j < p; ++j) row[j] = 2 * x * row[j - 1] - row[j - 2];
  return row;
}

// Weights w such that sum_k w[k] y[k] is the value at `evalPosition` of the least-squares
// polynomial of `order` through y[0 .. samples-1]. The same Chebyshev basis on [-1, 1] as the
// native code; solved through the normal equations (well conditioned in that basis).
export function savgolWeights(samples, order, evalPosition) {
  if (samples < 1 || order < 0 || order >= samples)
    throw new Error(`Savitzky-Golay weights: need 0 <= order < samples, got order ${order} for ${samples} samples`);
  const p = order + 1;
  const centre = 0.5 * (samples - 1);
  const scale = Math.max(centre, 1);
  const v = [];
  for (let k = 0; k < samples; ++k) v.push(chebyshevRow((k - centre) / scale, p));
  const at = chebyshevRow((evalPosition - centre) / scale, p);
  // z = (V^T V)^-1 at, Gaussian elimination with partial pivoting; w = V z.
  const a = [];
  for (let i = 0; i < p; ++i) {
    const r = new Array(p + 1).fill(0);
    for (let j = 0; j < p; ++j) for (let k = 0; k < samples; ++k) r[j] += v[k][i] * v[k][j];
    r[p] = at[i];
    a.push(r);
  }
  for (let c = 0; c < p; ++c) {
    let best = c;
    for (let r = c + 1; r < p; ++r) if (Math.abs(a[r][c]) > Math.abs(a[best][c])) best = r;
    [a[c], a[best]] = [a[best], a[c]];
    for (let r = c + 1; r < p; ++r) {
      const m = a[r][c] / a[c][c];
      for (let k = c; k <= p; ++k) a[r][k] -= m * a[c][k];
    }
  }
  const z = new Array(p).fill(0);
  for (let r = p - 1; r >= 0; --r) {
    let s = a[r][p];
    for (let k = r + 1; k < p; ++k) s -= a[r][k] * z[k];
    z[r] = s / a[r][r];
  }
  return v.map((row) => row.reduce((s, x, j) => s + x * z[j], 0));
}

function dot(w, src, first, stride, channel) {
  let acc = 0;
  for (let k = 0; k < w.length; ++k) acc += w[k] * src[(first + k) * stride + channel];
  return acc;
}

// Filters `channels` interleaved channels of src (Float64Array, frames x channels) into dst.
// mode: 'centered' (scipy's mode='interp') | 'causal'.
export function savgolFilterChannels(src, dst, channels, window, order, mode) {
  validateSavgol(window, order);
  const n = src.length / channels;
  const m = window;
  const h = (m - 1) / 2;
  const at = [];
  for (let j = 0; j < m; ++j) at.push(savgolWeights(m, order, j));
  for (let ch = 0; ch < channels; ++ch) {
    if (n === 0) break;
    if (mode === 'causal') {
      for (let i = 0; i < n; ++i) {
        if (i + 1 < m) dst[i * channels + ch] = dot(savgolWeights(i + 1, Math.min(order, i), i), src, 0, channels, ch);
        else dst[i * channels + ch] = dot(at[m - 1], src, i + 1 - m, channels, ch);
      }
      continue;
    }
    if (n < m) {
      const ord = Math.min(order, n - 1);
      for (let i = 0; i < n; ++i) dst[i * channels + ch] = dot(savgolWeights(n, ord, i), src, 0, channels, ch);
      continue;
    }
    for (let i = 0; i < h; ++i) dst[i * channels + ch] = dot(at[i], src, 0, channels, ch);
    for (let i = h; i + h < n; ++i) dst[i * channels + ch] = dot(at[h], src, i - h, channels, ch);
    for (let i = n - h; i < n; ++i) dst[i * channels + ch] = dot(at[i - (n - m)], src, n - m, channels, ch);
  }
}

// savgol_filter_features: quaternion tracks made sign-continuous first, renormalised and put
// back on qw >= 0 after. Returns a new Float32Array.
export function savgolFilterFeatures(features, window, order, mode = 'centered') {
  const frames = features.length / FEATURE_COUNT;
  if (!Number.isInteger(frames)) throw new Error('Savitzky-Golay features: a multiple of 112 values expected');
  const src = Float64Array.from(features);
  const prev = new Float64Array(FEATURE_JOINT_COUNT * 4);
  for (let f = 0; f < frames; ++f) {
    for (let j = 0; j < FEATURE_JOINT_COUNT; ++j) {
      const o = f * FEATURE_COUNT + j * FEATURES_PER_JOINT + 3;
      if (f > 0) {
        let d = 0;
        for (let k = 0; k < 4; ++k) d += src[o + k] * prev[j * 4 + k];
        if (d < 0) for (let k = 0; k < 4; ++k) src[o + k] = -src[o + k];
      }
      for (let k = 0; k < 4; ++k) prev[j * 4 + k] = src[o + k];
    }
  }
  const dst = new Float64Array(src.length);
  savgolFilterChannels(src, dst, FEATURE_COUNT, window, order, mode);
  const out = new Float32Array(src.length);
  for (let f = 0; f < frames; ++f) {
    for (let j = 0; j < FEATURE_JOINT_COUNT; ++j) {
      const o = f * FEATURE_COUNT + j * FEATURES_PER_JOINT;
      for (let k = 0; k < 3; ++k) out[o + k] = dst[o + k];
      let q = [dst[o + 3], dst[o + 4], dst[o + 5], dst[o + 6]];
      const norm = Math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      if (norm < 1e-9) q = [0, 0, 0, 1];
      else {
        const s = (q[3] < 0 ? -1 : 1) / norm;
        q = q.map((x) => x * s);
      }
      for (let k = 0; k < 4; ++k) out[o + 3 + k] = q[k];
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// The network's input rows (infer/formulation.h, formulation.cpp).

// The paper's formulation: one frame's 112 features in.
export const PAPER_FORMULATION = Object.freeze({ kind: 'plain', window: 1, lookahead: 0, hold: 'value', projectBones: false, filter: null });

// Floats per frame block (112, or 128 with the residual formulation's 16 visibility flags) and
// per row (window blocks).
export function frameInputs(form) {
  return FEATURE_COUNT + (form.kind === 'residual' ? FEATURE_JOINT_COUNT : 0);
}
export function inputWidth(form) {
  return form.window * frameInputs(form);
}

// observed_features: 1 for the features the sensor gave, 0 for an occluded joint's position and
// rotation and its parent's rotation (mocap/noise.h rotation_reset_mask).
export function observedFeatures(occluded, out = new Float32Array(FEATURE_COUNT)) {
  out.fill(1);
  for (let j = 1; j < JOINT_COUNT; ++j) {
    if ((occluded & (1 << (j - 1))) === 0) continue;
    const o = (j - 1) * FEATURES_PER_JOINT;
    out.fill(0, o, o + FEATURES_PER_JOINT);
    const p = JOINT_PARENTS[j];
    if (p > 0) out.fill(0, (p - 1) * FEATURES_PER_JOINT + 3, p * FEATURES_PER_JOINT);
  }
  return out;
}

// hold_occluded: each occluded feature takes its last observed value at an earlier frame of the
// sequence (the occlusion encoding until first observed); with hold 'bone' a position feature
// keeps its last observed offset from its parent's position of the same frame (infer/formulation.h
// Formulation::Hold). Returns a new Float32Array.
export function holdOccluded(features, occluded, frames, hold = 'value') {
  const out = new Float32Array(features);
  const last = new Float32Array(FEATURE_COUNT);
  const have = new Uint8Array(FEATURE_COUNT);
  const observed = new Float32Array(FEATURE_COUNT);
  for (let t = 0; t < frames; ++t) {
    observedFeatures(occluded[t], observed);
    const o = t * FEATURE_COUNT;
    for (let k = 0; k < FEATURE_COUNT; ++k) {
      const joint = Math.floor(k / FEATURES_PER_JOINT), axis = k % FEATURES_PER_JOINT;
      const parent = JOINT_PARENTS[joint + 1] - 1;  // feature joint; -1: the waist, the origin
      const base = hold === 'bone' && axis < 3 && parent >= 0 ? out[o + parent * FEATURES_PER_JOINT + axis] : 0;
      if (observed[k] > 0) {
        last[k] = Math.fround(features[o + k] - base);
        have[k] = 1;
      } else if (have[k]) {
        out[o + k] = base + last[k];
      }
    }
  }
  return out;
}

// window_input for every frame: rows (frames x inputWidth(form)), each the frames
// t - K + 1 + L .. t + L (clamped to the sequence), oldest first, each block the frame's 112
// features (held, for a residual model) then, residual, its 16 flags (1 tracked, 0 occluded).
export function networkInputs(enc, form) {
  if (form.kind !== 'residual' && form.window === 1) return enc.features;
  const features = form.kind === 'residual' ? holdOccluded(enc.features, enc.occluded, enc.frames, form.hold) : enc.features;
  const block = frameInputs(form);
  const width = form.window * block;
  const rows = new Float32Array(enc.frames * width);
  for (let t = 0; t < enc.frames; ++t) {
    const first = t - (form.window - 1) + form.lookahead;
    for (let k = 0; k < form.window; ++k) {
      const i = Math.min(Math.max(first + k, 0), enc.frames - 1);
      const at = t * width + k * block;
      rows.set(features.subarray(i * FEATURE_COUNT, (i + 1) * FEATURE_COUNT), at);
      if (form.kind === 'residual')
        for (let j = 0; j < FEATURE_JOINT_COUNT; ++j) rows[at + FEATURE_COUNT + j] = enc.occluded[i] & (1 << j) ? 0 : 1;
    }
  }
  return rows;
}

// ---------------------------------------------------------------------------------------------
// The bone-length projection (mocap/bone_prior.h, Formulation::project_bones).

export const BONE_PROJECTION_SWEEPS = 20; // kBoneProjectionSweeps

// Each frame's estimate (features, frames x 112, changed in place) projected onto the running
// mean length of every bone whose two ends the recording (native convention) tracked in frames
// 0..f: BONE_PROJECTION_SWEEPS sweeps over the bones in joint order, each bone's length error
// split between its two ends, the waist (the origin of the features) fixed.
export function projectBones(features, rec, enc) {
  const sum = new Float64Array(JOINT_COUNT);
  const count = new Float64Array(JOINT_COUNT);
  const p = Array.from({ length: JOINT_COUNT }, () => [0, 0, 0]);
  for (let f = 0; f < enc.frames; ++f) {
    const a = frameArrays(rec, f);
    for (let j = 1; j < JOINT_COUNT; ++j) {
      const q = JOINT_PARENTS[j];
      if (!(a.confidence[j] > 0) || !(a.confidence[q] > 0)) continue;
      const u = a.positions[j];
      const v = a.positions[q];
      const l = Math.sqrt((u[0] - v[0]) ** 2 + (u[1] - v[1]) ** 2 + (u[2] - v[2]) ** 2);
      if (!Number.isFinite(l)) continue;
      sum[j] += l;
      count[j] += 1;
    }
    const row = f * FEATURE_COUNT;
    const scale = enc.transforms[f].scale;
    p[0] = [0, 0, 0];
    for (let j = 1; j < JOINT_COUNT; ++j) {
      const o = row + (j - 1) * FEATURES_PER_JOINT;
      p[j] = [features[o], features[o + 1], features[o + 2]];
    }
    for (let sweep = 0; sweep < BONE_PROJECTION_SWEEPS; ++sweep)
      for (let j = 1; j < JOINT_COUNT; ++j) {
        const target = count[j] > 0 ? sum[j] / count[j] / scale : 0;
        if (!(target > 0)) continue;
        const q = JOINT_PARENTS[j];
        const c = p[j];
        const b = p[q];
        const d = [c[0] - b[0], c[1] - b[1], c[2] - b[2]];
        const l = Math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if (!(l > 1e-12 * target)) continue;
        const k = (l - target) / l;
        for (let i = 0; i < 3; ++i) {
          if (q === 0) c[i] -= d[i] * k;
          else {
            c[i] -= 0.5 * d[i] * k;
            b[i] += 0.5 * d[i] * k;
          }
        }
      }
    for (let j = 1; j < JOINT_COUNT; ++j) {
      const o = row + (j - 1) * FEATURES_PER_JOINT;
      features[o] = p[j][0];
      features[o + 1] = p[j][1];
      features[o + 2] = p[j][2];
    }
  }
  return features;
}

// ---------------------------------------------------------------------------------------------
// The One Euro filter on decoded positions (mocap/filters.h OneEuroFilter, every joint valid):
// per coordinate, the derivative against the previous filtered value, low-passed at dCutoffHz,
// sets the cutoff minCutoffHz + beta |dx|; the first frame passes through. In place.

function oneEuroAlpha(cutoffHz, rateHz) {
  const tau = 1 / (2 * Math.PI * cutoffHz);
  return 1 / (1 + tau * rateHz);
}

export function oneEuroPositions(positions, frames, fps, { minCutoffHz = 1, beta = 0, dCutoffHz = 1 } = {}) {
  if (!(minCutoffHz > 0) || !(dCutoffHz > 0) || !(beta >= 0) || !(fps > 0))
    throw new Error(`One Euro: expected cutoffs > 0, beta >= 0 and a rate > 0, got ${minCutoffHz}, ${beta}, ${dCutoffHz} at ${fps} Hz`);
  const n = JOINT_COUNT * 3;
  const alphaD = oneEuroAlpha(dCutoffHz, fps);
  const xHat = positions.slice(0, n);
  const dxHat = new Float64Array(n);
  for (let f = 1; f < frames; ++f)
    for (let i = 0; i < n; ++i) {
      const x = positions[f * n + i];
      const dx = (x - xHat[i]) * fps;
      dxHat[i] = alphaD * dx + (1 - alphaD) * dxHat[i];
      const a = oneEuroAlpha(minCutoffHz + beta * Math.abs(dxHat[i]), fps);
      xHat[i] = a * x + (1 - a) * xHat[i];
      positions[f * n + i] = xHat[i];
    }
  return positions;
}

// ---------------------------------------------------------------------------------------------
// The whole denoiser (infer/denoiser.cpp Denoiser::denoise).

// filter: { kind: 'none'|'sg'|'sg-causal'|'one-euro', window = 7, order = 2, minCutoffHz = 1,
// beta = 0, dCutoffHz = 1 }; omitted (undefined): the model's own (settings.formulation.filter,
// Formulation::filter), else none.
// settings.formulation (settingsFromMetadata; the paper's when absent) says how the rows are built.
// runNetwork(rows: Float32Array(n * width), n, width) -> Promise<Float32Array(n * 112)>, the
// estimated features of each row's frame (an exported residual model applies its head inside).
// The recording may be in either convention; the result is in the recording's convention.
export async function denoiseRecording(rec, settings, runNetwork, filter = undefined) {
  const native = rec.convention === 'unity' ? mirrorRecording(rec) : rec;
  const enc = encodeSequence(native, settings);
  const form = settings.formulation ?? PAPER_FORMULATION;
  filter = filter ?? form.filter ?? { kind: 'none' };
  const width = inputWidth(form);
  let out = await runNetwork(networkInputs(enc, form), enc.frames, width);
  if (!(out instanceof Float32Array) || out.length !== enc.features.length)
    throw new Error(`the network returned ${out?.length} values for ${enc.frames} rows of 112`);
  if (form.projectBones) out = projectBones(out, native, enc);
  const kind = filter.kind ?? 'none';
  if (kind === 'sg' || kind === 'sg-causal')
    out = savgolFilterFeatures(out, filter.window ?? 7, filter.order ?? 2, kind === 'sg' ? 'centered' : 'causal');
  else if (kind !== 'none' && kind !== 'one-euro') throw new Error(`filter '${kind}', expected none, sg, sg-causal or one-euro`);
  const result = decodeSequence(enc, out, rec.fps);
  if (kind === 'one-euro') oneEuroPositions(result.positions, result.frames, rec.fps, filter);
  return rec.convention === 'unity' ? mirrorRecording(result) : result;
}

// ---------------------------------------------------------------------------------------------
// Inputs: the viewer JSON, the paper's CSV, the ONNX model's metadata.

function fail(name, path, what) {
  throw new Error(`${name}: ${path}: ${what}`);
}

function isFiniteNumber(x) {
  return typeof x === 'number' && Number.isFinite(x);
}

// Checks a parsed posemend-viewer document (infer/pose_json.h); throws naming the JSON path.
export function validateViewerJson(doc, name = 'recording') {
  if (doc === null || typeof doc !== 'object' || Array.isArray(doc)) fail(name, '/', 'expected a JSON object');
  if (doc.format !== 'posemend-viewer') fail(name, '/format', `expected "posemend-viewer", got ${JSON.stringify(doc.format)}`);
  if (doc.format_version !== undefined && doc.format_version !== 1)
    fail(name, '/format_version', `version ${JSON.stringify(doc.format_version)} is not supported (supported: 1)`);
  if (!(isFiniteNumber(doc.fps) && doc.fps > 0)) fail(name, '/fps', 'expected a positive number');
  if (!(Number.isInteger(doc.frames) && doc.frames >= 1)) fail(name, '/frames', 'expected a positive integer');
  if (doc.convention !== undefined && doc.convention !== 'native' && doc.convention !== 'unity')
    fail(name, '/convention', `expected "native" or "unity", got ${JSON.stringify(doc.convention)}`);
  if (!doc.sequences || typeof doc.sequences !== 'object') fail(name, '/sequences', 'expected an object');
  if (!doc.sequences.output) fail(name, '/sequences/output', 'missing');
  for (const key of Object.keys(doc.sequences)) {
    if (!['output', 'input', 'ground_truth'].includes(key)) fail(name, `/sequences/${key}`, 'unknown sequence (expected output, input, ground_truth)');
    const seq = doc.sequences[key];
    if (!Array.isArray(seq) || seq.length !== doc.frames) fail(name, `/sequences/${key}`, `expected ${doc.frames} frames`);
    for (let f = 0; f < seq.length; ++f) {
      const fr = seq[f];
      for (const [field, width] of [['positions', 3], ['rotations', 4]]) {
        const v = fr?.[field];
        if (!Array.isArray(v) || v.length !== JOINT_COUNT) fail(name, `/sequences/${key}/${f}/${field}`, `expected ${JOINT_COUNT} joints`);
        for (let j = 0; j < JOINT_COUNT; ++j)
          if (!Array.isArray(v[j]) || v[j].length !== width || !v[j].every(isFiniteNumber))
            fail(name, `/sequences/${key}/${f}/${field}/${j}`, `expected ${width} numbers`);
      }
    }
  }
  if (doc.occluded !== undefined) {
    if (!Array.isArray(doc.occluded) || doc.occluded.length !== doc.frames) fail(name, '/occluded', `expected ${doc.frames} lists`);
    doc.occluded.forEach((list, f) => {
      if (!Array.isArray(list) || !list.every((j) => Number.isInteger(j) && j >= 0 && j < JOINT_COUNT))
        fail(name, `/occluded/${f}`, 'expected a list of joint indices 0..16');
    });
  }
  return doc;
}

// One sequence of a (validated) viewer document as a recording; `occluded` (the document's
// list) sets confidence 0, else 1.
export function recordingFromViewer(doc, key, withOcclusions = true) {
  const seq = doc.sequences[key];
  const frames = doc.frames;
  const rec = {
    frames,
    fps: doc.fps,
    convention: doc.convention === 'unity' ? 'unity' : 'native',
    positions: new Float64Array(frames * JOINT_COUNT * 3),
    rotations: new Float64Array(frames * JOINT_COUNT * 4),
    confidence: new Float32Array(frames * JOINT_COUNT).fill(1),
  };
  for (let f = 0; f < frames; ++f) {
    for (let j = 0; j < JOINT_COUNT; ++j) {
      rec.positions.set(seq[f].positions[j], (f * JOINT_COUNT + j) * 3);
      rec.rotations.set(seq[f].rotations[j], (f * JOINT_COUNT + j) * 4);
    }
    if (withOcclusions && doc.occluded) for (const j of doc.occluded[f]) rec.confidence[f * JOINT_COUNT + j] = 0;
  }
  return rec;
}

// The recording a viewer document holds for denoising: its input, or its output without one.
export function recordingToDenoise(doc) {
  return recordingFromViewer(doc, doc.sequences.input ? 'input' : 'output', true);
}

// A recording as a viewer sequence (frames of positions and rotations), rounded like the native
// writer (1e-6).
export function recordingToViewerFrames(rec) {
  const r6 = (v) => Math.round(v * 1e6) / 1e6;
  const frames = [];
  for (let f = 0; f < rec.frames; ++f) {
    const positions = [];
    const rotations = [];
    for (let j = 0; j < JOINT_COUNT; ++j) {
      const i = f * JOINT_COUNT + j;
      positions.push([0, 1, 2].map((k) => r6(rec.positions[i * 3 + k])));
      rotations.push([0, 1, 2, 3].map((k) => r6(rec.rotations[i * 4 + k])));
    }
    frames.push({ positions, rotations });
  }
  return frames;
}

// The paper's CSV (mocap/pose_csv.h): optional `# posemend kinect17 csv v1 convention=C fps=F`,
// the header, then frame,joint,x,y,z,qx,qy,qz,qw,confidence rows. Errors: `NAME:LINE: ...`.
export function parsePaperCsv(text, name = 'recording.csv') {
  const lines = text.split(/\r?\n/);
  let li = 0;
  let convention = 'native';
  let fps = 30;
  const at = (n, what) => {
    throw new Error(`${name}:${n}: error: ${what}`);
  };
  if (lines[0]?.startsWith('#')) {
    const c = lines[0];
    const cm = c.match(/convention=(\S+)/);
    if (cm) {
      if (cm[1] !== 'native' && cm[1] !== 'unity') at(1, `convention '${cm[1]}', expected native or unity`);
      convention = cm[1];
    }
    const fm = c.match(/fps=(\S+)/);
    if (fm) {
      fps = Number(fm[1]);
      if (!(fps > 0)) at(1, 'fps in the comment line is not a positive number');
    }
    li = 1;
  }
  const header = 'frame,joint,x,y,z,qx,qy,qz,qw,confidence';
  if ((lines[li] ?? '').trim() !== header) at(li + 1, `header '${lines[li] ?? ''}', expected '${header}'`);
  const rows = [];
  for (let i = li + 1; i < lines.length; ++i) {
    const line = lines[i].trim();
    if (line === '') continue;
    const fields = line.split(',');
    if (fields.length !== 10) at(i + 1, `row has ${fields.length} fields, expected 10 (${header})`);
    const frame = Number(fields[0]);
    const j = JOINT_NAMES.indexOf(fields[1]);
    if (!Number.isInteger(frame) || frame < 0) at(i + 1, `frame '${fields[0]}' is not a frame number`);
    if (j < 0) at(i + 1, `unknown joint '${fields[1]}'`);
    const v = fields.slice(2).map(Number);
    v.forEach((x, k) => {
      if (!Number.isFinite(x) || fields[k + 2].trim() === '') at(i + 1, `${header.split(',')[k + 2]} '${fields[k + 2]}' is not a number`);
    });
    if (v[7] < 0 || v[7] > 1) at(i + 1, `confidence ${fields[9]}, expected a value in [0, 1]`);
    rows.push({ line: i + 1, frame, j, v });
  }
  if (rows.length === 0) at(lines.length, 'no rows, expected at least one frame');
  const frames = rows[rows.length - 1].frame + 1;
  const rec = {
    frames,
    fps,
    convention,
    positions: new Float64Array(frames * JOINT_COUNT * 3),
    rotations: new Float64Array(frames * JOINT_COUNT * 4),
    confidence: new Float32Array(frames * JOINT_COUNT),
  };
  const seen = new Uint8Array(frames * JOINT_COUNT);
  let expected = 0;
  for (const r of rows) {
    if (r.frame !== expected && r.frame !== expected - 1) at(r.line, `frame ${r.frame}, expected ${expected - 1} or ${expected} (consecutive from 0)`);
    if (r.frame === expected) ++expected;
    const i = r.frame * JOINT_COUNT + r.j;
    if (seen[i]) at(r.line, `joint '${JOINT_NAMES[r.j]}' twice in frame ${r.frame}`);
    seen[i] = 1;
    const q = [r.v[3], r.v[4], r.v[5], r.v[6]];
    const n = Math.hypot(...q);
    if (r.v[7] > 0 && Math.abs(n - 1) > 1e-3) at(r.line, `rotation of '${JOINT_NAMES[r.j]}' has norm ${n}, expected a unit quaternion`);
    rec.positions.set(r.v.slice(0, 3), i * 3);
    rec.rotations.set(n > 0 ? q.map((x) => x / n) : [0, 0, 0, 1], i * 4);
    rec.confidence[i] = r.v[7];
  }
  for (let f = 0; f < frames; ++f)
    for (let j = 0; j < JOINT_COUNT; ++j)
      if (!seen[f * JOINT_COUNT + j]) at(lines.length, `frame ${f} has no row for joint '${JOINT_NAMES[j]}'`);
  return rec;
}

// A recording as a viewer document (its sequence shown as "input", occlusions listed), for a
// CSV dropped on the page.
export function viewerDocFromRecording(rec) {
  const frames = recordingToViewerFrames(rec);
  const occluded = [];
  for (let f = 0; f < rec.frames; ++f) {
    const list = [];
    for (let j = 0; j < JOINT_COUNT; ++j) if (rec.confidence[f * JOINT_COUNT + j] <= 0) list.push(j);
    occluded.push(list);
  }
  return {
    format: 'posemend-viewer', format_version: 1, convention: rec.convention, units: 'metres', fps: rec.fps, frames: rec.frames,
    joint_names: [...JOINT_NAMES], parents: [...JOINT_PARENTS], sequences: { output: frames, input: frames }, occluded,
  };
}

// The metadata_props of an ONNX ModelProto (field 14: StringStringEntryProto key = 1,
// value = 2), read with a minimal protobuf reader. bytes: Uint8Array. Returns { key: value }.
export function readOnnxMetadata(bytes) {
  const text = new TextDecoder();
  function varint(state) {
    let v = 0;
    let mul = 1;
    for (;;) {
      if (state.at >= state.end) throw new Error('ONNX: truncated varint');
      const c = bytes[state.at++];
      v += (c & 0x7f) * mul;
      if ((c & 0x80) === 0) return v;
      mul *= 128;
      if (mul > 2 ** 63) throw new Error('ONNX: varint too long');
    }
  }
  function fields(begin, end, visit) {
    const s = { at: begin, end };
    while (s.at < end) {
      const key = varint(s);
      const number = Math.floor(key / 8);
      const wire = key % 8;
      if (wire === 0) varint(s);
      else if (wire === 1) s.at += 8;
      else if (wire === 5) s.at += 4;
      else if (wire === 2) {
        const n = varint(s);
        if (s.at + n > end) throw new Error('ONNX: truncated field');
        visit(number, s.at, s.at + n);
        s.at += n;
      } else throw new Error(`ONNX: unsupported wire type ${wire} (not an ONNX model?)`);
      if (s.at > end) throw new Error('ONNX: truncated field');
    }
  }
  const props = {};
  fields(0, bytes.length, (number, b, e) => {
    if (number !== 14) return;
    let key = '';
    let value = '';
    fields(b, e, (n, bb, ee) => {
      if (n === 1) key = text.decode(bytes.subarray(bb, ee));
      if (n === 2) value = text.decode(bytes.subarray(bb, ee));
    });
    props[key] = value;
  });
  return props;
}

// The pipeline settings from the metadata of a posemend ONNX export; throws if the model was
// not made for this feature layout.
export function settingsFromMetadata(meta, name = 'model.onnx') {
  if (meta.feature_layout_version !== undefined && meta.feature_layout_version !== String(FEATURE_LAYOUT_VERSION))
    throw new Error(`${name}: feature layout version ${meta.feature_layout_version}; this viewer reads version ${FEATURE_LAYOUT_VERSION}`);
  if (meta.joint_order !== undefined && meta.joint_order !== JOINT_NAMES.join(','))
    throw new Error(`${name}: joint order '${meta.joint_order}' is not Kinect17's`);
  if (meta.skeleton !== undefined && meta.skeleton !== 'kinect17') throw new Error(`${name}: skeleton '${meta.skeleton}', expected kinect17`);
  const alignment = meta.alignment ?? 'full';
  const scale = meta.scale ?? 'first-frame';
  if (alignment !== 'full' && alignment !== 'heading') throw new Error(`${name}: alignment '${alignment}', expected full or heading`);
  if (scale !== 'first-frame' && scale !== 'running-median')
    throw new Error(`${name}: scale '${scale}', expected first-frame or running-median`);
  return { alignment, scale, fps: meta.fps !== undefined ? Number(meta.fps) : 30, formulation: formulationFromMetadata(meta, name) };
}

// The model's own filter (Formulation::filter, infer/settings_json.cpp filter_settings_to_json:
// kind, sg_window, sg_order, one_euro {min_cutoff_hz, beta, d_cutoff_hz}): the filter object
// denoiseRecording takes, or null (none of its own).
function filterFromFormulation(j, name) {
  if (j === undefined || j.kind === 'none') return null;
  const path = `${name}: /formulation/filter`;
  if (j.kind !== 'sg-causal' && j.kind !== 'one-euro') throw new Error(`${path}/kind: '${j.kind}', expected none, sg-causal or one-euro`);
  const e = j.one_euro ?? {};
  const filter = { kind: j.kind, window: j.sg_window ?? 7, order: j.sg_order ?? 2, minCutoffHz: e.min_cutoff_hz ?? 1, beta: e.beta ?? 0, dCutoffHz: e.d_cutoff_hz ?? 1 };
  for (const [k, v] of Object.entries(filter))
    if (k !== 'kind' && !Number.isFinite(v)) throw new Error(`${path}: ${k} is ${JSON.stringify(v)}, expected a number`);
  if (filter.kind === 'sg-causal') validateSavgol(filter.window, filter.order);
  return Object.freeze(filter);
}

// The formulation an export records (infer/onnx_export.cpp, metadata 'formulation': kind, window,
// lookahead, bounds); a model without it is the paper's.
export function formulationFromMetadata(meta, name = 'model.onnx') {
  if (meta.formulation === undefined) return PAPER_FORMULATION;
  let f;
  try {
    f = JSON.parse(meta.formulation);
  } catch (e) {
    throw new Error(`${name}: metadata formulation is not JSON: ${e.message}`);
  }
  if (f.kind !== 'plain' && f.kind !== 'residual') throw new Error(`${name}: /formulation/kind: '${f.kind}', expected plain or residual`);
  if (!Number.isInteger(f.window) || f.window < 1 || f.window > 64)
    throw new Error(`${name}: /formulation/window: expected an integer in [1, 64], got ${f.window}`);
  if (!Number.isInteger(f.lookahead) || f.lookahead < 0 || f.lookahead >= f.window)
    throw new Error(`${name}: /formulation/lookahead: expected an integer in [0, ${f.window - 1}], got ${f.lookahead}`);
  const hold = f.hold ?? 'value';
  if (hold === 'interp')
    throw new Error(`${name}: /formulation/hold: 'interp' (an offline model that interpolates gaps) is not ported to the viewer; denoise with posemend denoise`);
  if (hold !== 'value' && hold !== 'bone') throw new Error(`${name}: /formulation/hold: '${hold}', expected value or bone`);
  const projectBones = f.project_bones ?? false;
  if (typeof projectBones !== 'boolean') throw new Error(`${name}: /formulation/project_bones: expected true or false, got ${JSON.stringify(projectBones)}`);
  return Object.freeze({ kind: f.kind, window: f.window, lookahead: f.lookahead, hold, projectBones, filter: filterFromFormulation(f.filter, name) });
}
