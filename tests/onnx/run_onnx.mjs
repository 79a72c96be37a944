// Runs an ONNX model with onnxruntime-node (CPU, one thread) on raw float32 rows: the
// independent runtime tests/test_onnx.cpp checks posemend's ONNX export against.
//
// usage: node run_onnx.mjs MODEL.onnx IN.f32 OUT.f32 [FEATURES=112]
//   IN.f32:  rows x FEATURES float32, little-endian, row-major (fed as input "features")
//   OUT.f32: the output "denoised", same layout
// Prints one line of JSON: {"rows", "input", "output", "input_names", "output_names"}.
// Exit status 1 with a message on any error.
import { readFileSync, writeFileSync } from 'node:fs';
import ort from 'onnxruntime-node';

async function main() {
  const [modelPath, inPath, outPath, featuresArg] = process.argv.slice(2);
  if (!modelPath || !inPath || !outPath) throw new Error('usage: node run_onnx.mjs MODEL.onnx IN.f32 OUT.f32 [FEATURES]');
  const features = featuresArg ? Number.parseInt(featuresArg, 10) : 112;
  const buf = readFileSync(inPath);
  if (buf.length % (4 * features) !== 0) throw new Error(`${inPath}: ${buf.length} bytes is not a whole number of ${features}-float rows`);
  const rows = buf.length / (4 * features);
  const data = new Float32Array(rows * features);
  for (let i = 0; i < data.length; ++i) data[i] = buf.readFloatLE(4 * i);
  const session = await ort.InferenceSession.create(modelPath, {
    executionProviders: ['cpu'],
    intraOpNumThreads: 1,
    interOpNumThreads: 1,
    graphOptimizationLevel: 'all',
  });
  const result = await session.run({ features: new ort.Tensor('float32', data, [rows, features]) });
  const y = result.denoised;
  if (!y) throw new Error(`the model has no output 'denoised' (outputs: ${session.outputNames.join(', ')})`);
  const out = Buffer.alloc(4 * y.data.length);
  for (let i = 0; i < y.data.length; ++i) out.writeFloatLE(y.data[i], 4 * i);
  writeFileSync(outPath, out);
  console.log(JSON.stringify({ rows, input: [rows, features], output: y.dims, input_names: session.inputNames, output_names: session.outputNames }));
}

main().catch((e) => {
  console.error(`run_onnx: ${e.message ?? e}`);
  process.exit(1);
});
