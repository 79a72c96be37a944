// Bundles the viewer for the browser: viewer.js (with three.js and pipeline.js) -> OUT/viewer.bundle.js,
// an IIFE (so that the page also opens from file://). Run by build.cmake; usage: node bundle.mjs OUT
// Exit status 1 on any error or warning.
import { createRequire } from 'node:module';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const esbuild = createRequire(import.meta.url)('esbuild');
const out = process.argv[2];
if (!out) {
  console.error('usage: node bundle.mjs OUT_DIR');
  process.exit(2);
}
try {
  const result = await esbuild.build({
    entryPoints: [path.join(here, 'viewer.js')],
    outfile: path.join(out, 'viewer.bundle.js'),
    bundle: true,
    format: 'iife',
    target: 'es2022',
    minify: true,
    sourcemap: false,
    logLevel: 'silent',
    absWorkingDir: here,
  });
  if (result.warnings.length) {
    const text = await esbuild.formatMessages(result.warnings, { kind: 'warning' });
    console.error(text.join('\n'));
    process.exit(1);
  }
} catch (e) {
  if (e.errors) console.error((await esbuild.formatMessages(e.errors, { kind: 'error' })).join('\n'));
  else console.error(e.message ?? e);
  process.exit(1);
}
