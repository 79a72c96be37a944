// The JavaScript pose pipeline (infer/viewer/pipeline.js) with onnxruntime-web (wasm, one thread,
// the runtime the page uses) against posemend's native output: tests/viewer/test_viewer.cpp runs
// it on recordings that `posemend denoise --format json` denoised.
//
// usage: node check_port.mjs MODEL.onnx CASES.json
//   CASES.json: [{ "name", "json": viewer JSON written by posemend denoise (its input is the
//                  recording, its output the native result), "filter": "none"|"sg"|"sg-causal"|
//                  "model" (the model's own: native denoise without --filter),
//                  "scale": optional override of the model's scale mode,
//                  "csv": optional: the recording as the paper's CSV instead of the JSON's input,
//                  "features": optional raw float32 rows (frames x 112) of the native encoding of
//                  that same JSON input (mocap/pipeline.h encode_sequence) }]
// Prints one JSON line per case with the largest differences, then a summary line; exit status 1
// if any difference exceeds the tolerance (outputs 1e-4, features 1e-5) or anything fails.
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import path from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

import { maxDiff, maxQuatDiff } from './compare.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const viewerDir = path.resolve(here, '../../infer/viewer');
const P = await import(pathToFileURL(path.join(viewerDir, 'pipeline.js')).href);
const ort = createRequire(path.join(viewerDir, 'package.json'))('onnxruntime-web');

const OUTPUT_TOLERANCE = 1e-4;
const FEATURE_TOLERANCE = 1e-5;

async function main() {
  const [modelPath, casesPath] = process.argv.slice(2);
  if (!modelPath || !casesPath) throw new Error('usage: node check_port.mjs MODEL.onnx CASES.json');
  const bytes = new Uint8Array(readFileSync(modelPath));
  const meta = P.readOnnxMetadata(bytes);
  const modelSettings = P.settingsFromMetadata(meta, modelPath);
  ort.env.wasm.numThreads = 1;
  const session = await ort.InferenceSession.create(bytes, { executionProviders: ['wasm'] });
  const run = async (rows, n, width) => (await session.run({ features: new ort.Tensor('float32', rows, [n, width]) })).denoised.data;

  let failed = false;
  let worst = 0;
  const cases = JSON.parse(readFileSync(casesPath, 'utf8'));
  for (const c of cases) {
    const doc = P.validateViewerJson(JSON.parse(readFileSync(c.json, 'utf8')), c.json);
    const settings = { ...modelSettings, ...(c.scale ? { scale: c.scale } : {}) };
    const rec = c.csv ? P.parsePaperCsv(readFileSync(c.csv, 'utf8'), c.csv) : P.recordingToDenoise(doc);
    // "model": the model's own filter (denoiseRecording without one), as native denoise without --filter.
    const result = await P.denoiseRecording(rec, settings, run, c.filter === 'model' ? undefined : { kind: c.filter ?? 'none' });
    const native = P.recordingFromViewer(doc, 'output', false);
    const line = {
      name: c.name,
      frames: doc.frames,
      occluded_joints: Array.from(rec.confidence).filter((x) => x <= 0).length,
      settings,
      filter: c.filter ?? 'none',
      max_position_diff_m: maxDiff(result.positions, native.positions),
      max_rotation_diff: maxQuatDiff(result.rotations, native.rotations),
    };
    if (c.features) {
      const buf = readFileSync(c.features);
      const nativeFeatures = new Float32Array(buf.buffer, buf.byteOffset, buf.length / 4);
      const enc = P.encodeSequence(rec.convention === 'unity' ? P.mirrorRecording(rec) : rec, settings);
      if (nativeFeatures.length !== enc.features.length) throw new Error(`${c.features}: ${nativeFeatures.length} floats, expected ${enc.features.length}`);
      line.max_feature_diff = maxDiff(enc.features, nativeFeatures);
      if (!(line.max_feature_diff <= FEATURE_TOLERANCE)) failed = true;
    }
    if (!(line.max_position_diff_m <= OUTPUT_TOLERANCE) || !(line.max_rotation_diff <= OUTPUT_TOLERANCE)) failed = true;
    worst = Math.max(worst, line.max_position_diff_m, line.max_rotation_diff);
    console.log(JSON.stringify(line));
  }
  console.log(`check_port: ${cases.length} recordings, largest output difference ${worst.toExponential(2)} (tolerance ${OUTPUT_TOLERANCE})${failed ? ': FAILED' : ''}`);
  process.exit(failed ? 1 : 0);
}

main().catch((e) => {
  console.error(`check_port: ${e.stack ?? e}`);
  process.exit(1);
});
