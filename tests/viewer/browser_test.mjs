// The viewer in a real browser: Debian's chromium, headless, driven by playwright-core, on a
// page served by `posemend view`. Run by tests/viewer/test_viewer.cpp.
//
// usage: node browser_test.mjs --posemend BIN --json REC.json --onnx MODEL.onnx --screenshot OUT.png
//                              [--json-sg REC_SG.json]
//   REC.json:    posemend denoise --format json --compare --corrupt ... --filter none (three sequences)
//   REC_SG.json: the same recording denoised with --filter sg (optional)
// Checks, in order: the server (403 for "..", 404, the wasm's type); the three skeletons drawn
// (the page's state and the canvas pixels in the three colours, each gone when its checkbox is
// cleared); the frame counter advancing while playing; in-browser denoising of REC.json with the
// ONNX model (file inputs) equal to the native output within 1e-4 (and with sg, to REC_SG.json);
// a screenshot; Ctrl-C (SIGINT) stopping the server with status 0.
// Exit status: 0 passed, 1 failed, 77 skipped (chromium or playwright-core missing).
import { spawn } from 'node:child_process';
import { existsSync, readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import net from 'node:net';
import path from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

import { maxDiff, maxQuatDiff } from './compare.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const viewerDir = path.resolve(here, '../../infer/viewer');
const CHROMIUM = '/usr/bin/chromium';
const TOLERANCE = 1e-4;

function args() {
  const out = {};
  const a = process.argv.slice(2);
  for (let i = 0; i < a.length; i += 2) {
    if (!a[i].startsWith('--') || a[i + 1] === undefined) throw new Error(`bad argument ${a[i]}`);
    out[a[i].slice(2)] = a[i + 1];
  }
  for (const k of ['posemend', 'json', 'onnx', 'screenshot']) if (!out[k]) throw new Error(`--${k} is required`);
  return out;
}

function skip(why) {
  console.log(`browser_test: SKIP: ${why}`);
  process.exit(77);
}

const checks = [];
function check(ok, what, detail = '') {
  checks.push({ ok: Boolean(ok), what, detail });
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? `: ${detail}` : ''}`);
}

// `posemend view FILE --port 0`; resolves with the address it prints.
function startServer(bin, json) {
  const child = spawn(bin, ['view', json, '--port', '0'], { stdio: ['ignore', 'pipe', 'pipe'] });
  let out = '';
  let err = '';
  child.stderr.on('data', (d) => (err += d));
  const url = new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`posemend view printed no address in 10 s: ${out}${err}`)), 10000);
    child.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/^open (http:\/\/127\.0\.0\.1:\d+\/\S+)$/m);
      if (m) {
        clearTimeout(timer);
        resolve(m[1]);
      }
    });
    child.on('exit', (code) => {
      clearTimeout(timer);
      reject(new Error(`posemend view exited with ${code}: ${out}${err}`));
    });
  });
  const exited = new Promise((resolve) => child.on('exit', (code, signal) => resolve({ code, signal, out: () => out, err: () => err })));
  return { child, url, exited };
}

// One raw HTTP request (so that ".." reaches the server unnormalised); resolves with the head.
function rawGet(port, target) {
  return new Promise((resolve, reject) => {
    const s = net.connect(port, '127.0.0.1', () => s.end(`GET ${target} HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n`));
    let data = '';
    s.setEncoding('latin1');
    s.on('data', (d) => (data += d));
    s.on('end', () => resolve(data.slice(0, data.indexOf('\r\n\r\n') + 2)));
    s.on('error', reject);
    s.setTimeout(10000, () => s.destroy(new Error(`no answer to GET ${target}`)));
  });
}

// Pixels of the WebGL canvas whose colour is clearly green, red or blue (the skeletons' hues).
function countColours() {
  const c = document.getElementById('scene');
  const w = c.width;
  const h = c.height;
  const tmp = document.createElement('canvas');
  tmp.width = w;
  tmp.height = h;
  const ctx = tmp.getContext('2d');
  ctx.drawImage(c, 0, 0);
  const d = ctx.getImageData(0, 0, w, h).data;
  const n = { green: 0, red: 0, blue: 0, pixels: w * h };
  for (let i = 0; i < d.length; i += 4) {
    const r = d[i];
    const g = d[i + 1];
    const b = d[i + 2];
    if (g > 90 && g > 1.6 * r && g > 1.6 * b) n.green++;
    else if (r > 110 && r > 2 * g && r > 2 * b) n.red++;
    else if (b > 110 && b > 1.5 * r && b > 1.15 * g) n.blue++;
  }
  return n;
}

async function main() {
  const a = args();
  if (!existsSync(CHROMIUM)) skip(`${CHROMIUM} is not installed (run scripts/setup_viewer.sh)`);
  let chromium;
  try {
    ({ chromium } = createRequire(path.join(viewerDir, 'package.json'))('playwright-core'));
  } catch {
    skip(`playwright-core is not installed in ${viewerDir} (run scripts/setup_viewer.sh)`);
  }
  const doc = JSON.parse(readFileSync(a.json, 'utf8'));
  const P = await import(pathToFileURL(path.join(viewerDir, 'pipeline.js')).href);
  const native = P.recordingFromViewer(doc, 'output', false);

  const server = startServer(a.posemend, a.json);
  const url = await server.url;
  const port = Number(new URL(url).port);
  console.log(`page: ${url}`);

  // The server: only files under the page folder.
  const up = await rawGet(port, '/../../../etc/passwd');
  check(/^HTTP\/1\.0 403/.test(up), 'a ".." path is refused (403)', up.split('\r\n')[0]);
  const up2 = await rawGet(port, '/vendor/%2e%2e/index.html');
  check(/^HTTP\/1\.0 403/.test(up2), 'an encoded ".." is refused (403)', up2.split('\r\n')[0]);
  const nf = await rawGet(port, '/no-such-file.js');
  check(/^HTTP\/1\.0 404/.test(nf), 'a missing file is 404', nf.split('\r\n')[0]);
  const wasm = await rawGet(port, '/vendor/ort-wasm-simd-threaded.wasm');
  check(/^HTTP\/1\.0 200/.test(wasm) && /Content-Type: application\/wasm/.test(wasm), 'the wasm is served as application/wasm');

  const browser = await chromium.launch({
    executablePath: CHROMIUM,
    headless: true,
    args: ['--headless=new', '--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--no-first-run', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
  const errors = [];
  try {
    const page = await browser.newPage({ viewport: { width: 1280, height: 760 } });
    page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
    page.on('console', (m) => m.type() === 'error' && errors.push(`console: ${m.text()}`));
    // No network beyond the page's own server.
    await page.route('**/*', (route) => (route.request().url().startsWith(`http://127.0.0.1:${port}/`) ? route.continue() : route.abort()));
    await page.goto(url);
    await page.waitForFunction(() => window.posemendViewer && window.posemendViewer.frames > 0 && window.posemendViewer.renders > 2, null, { timeout: 20000 });
    check(await page.evaluate(() => window.posemendViewer.error === ''), 'the recording loads without an error', await page.evaluate(() => window.posemendViewer.error));
    check((await page.evaluate(() => window.posemendViewer.frames)) === doc.frames, 'the page has the recording\'s frames', `${doc.frames}`);

    // A frame with occluded joints, so that the markers show.
    const busy = doc.occluded.reduce((best, l, f) => (l.length > doc.occluded[best].length ? f : best), 0);
    await page.evaluate((f) => window.posemendViewer.setFrame(f), busy);
    const layers = await page.evaluate(() => window.posemendViewer.layers());
    check(await page.evaluate(() => window.posemendViewer.visibleSkeletons()) === 3, 'three skeletons drawn', JSON.stringify(layers));
    check(layers.ground_truth.drawnObjects === 33 && layers.output.drawnObjects === 33,
      'ground truth and denoised: 17 joints and 16 bones each', `${layers.ground_truth.drawnObjects}, ${layers.output.drawnObjects}`);
    const occ = doc.occluded[busy].length;
    check(occ > 0 && layers.occludedMarkers === occ && layers.input.drawnObjects < 33,
      'the occluded joints are ringed and left out of the input skeleton', `frame ${busy}: ${occ} occluded, ${layers.occludedMarkers} rings, input ${layers.input.drawnObjects} objects`);
    const colours = await page.evaluate(countColours);
    const min = 150;
    check(colours.green > min && colours.red > min && colours.blue > min, 'the canvas shows green, red and blue skeletons', JSON.stringify(colours));
    for (const [key, hue] of [['ground_truth', 'green'], ['input', 'red'], ['output', 'blue']]) {
      await page.click(`#layer-${key}`);
      await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
      const off = await page.evaluate(countColours);
      const n = await page.evaluate(() => window.posemendViewer.visibleSkeletons());
      check(n === 2 && off[hue] < 0.1 * colours[hue], `clearing "${key}" removes the ${hue} skeleton`, `${colours[hue]} -> ${off[hue]} px, ${n} skeletons`);
      await page.click(`#layer-${key}`);
    }

    // Playing advances the frame counter.
    await page.evaluate(() => window.posemendViewer.setFrame(0));
    const before = await page.textContent('#frame-counter');
    await page.click('#play');
    await page.waitForTimeout(1200);
    const after = await page.textContent('#frame-counter');
    await page.click('#play');
    const n0 = Number(before.match(/frame (\d+)/)?.[1]);
    const n1 = Number(after.match(/frame (\d+)/)?.[1]);
    check(n1 > n0 + 3, 'the frame counter advances while playing', `"${before}" -> "${after}"`);
    const paused = await page.evaluate(() => window.posemendViewer.frame);
    await page.waitForTimeout(300);
    check((await page.evaluate(() => window.posemendViewer.frame)) === paused && !(await page.evaluate(() => window.posemendViewer.playing)), 'pause stops it');

    // In-browser denoising: the model and the recording through the file inputs.
    // The recording first (it is shown at once), then the model (which runs on it).
    await page.setInputFiles('#recording-file', a.json);
    await page.waitForFunction((name) => window.posemendViewer.name === name, path.basename(a.json));
    await page.setInputFiles('#model-file', a.onnx);
    await page.waitForFunction(() => ['done', 'error'].includes(window.posemendViewer.inference.status), null, { timeout: 30000 });
    const inf = await page.evaluate(() => window.posemendViewer.inference);
    check(inf.status === 'done', 'in-browser denoising runs', inf.message || `${inf.rows} frames in ${inf.ms?.toFixed(0)} ms`);
    const agreement = {};
    if (inf.status === 'done') {
      const out = await page.evaluate(() => window.posemendViewer.browserOutput());
      agreement.none = { positions: maxDiff(out.positions, native.positions), rotations: maxQuatDiff(out.rotations, native.rotations) };
      check(out.positions.length === native.positions.length && agreement.none.positions <= TOLERANCE && agreement.none.rotations <= TOLERANCE,
        'the browser\'s denoising equals the native output (filter none)', `max |d| positions ${agreement.none.positions.toExponential(2)} m, rotations ${agreement.none.rotations.toExponential(2)}`);
    }
    if (a['json-sg'] && inf.status === 'done') {
      const sgDoc = JSON.parse(readFileSync(a['json-sg'], 'utf8'));
      const sgNative = P.recordingFromViewer(sgDoc, 'output', false);
      await page.selectOption('#filter', 'sg');
      await page.waitForFunction(() => {
        const i = window.posemendViewer.inference;
        return (i.status === 'done' && i.filter === 'sg') || i.status === 'error';
      }, null, { timeout: 30000 });
      const out = await page.evaluate(() => window.posemendViewer.browserOutput());
      agreement.sg = { positions: maxDiff(out.positions, sgNative.positions), rotations: maxQuatDiff(out.rotations, sgNative.rotations) };
      check(agreement.sg.positions <= TOLERANCE && agreement.sg.rotations <= TOLERANCE,
        'the browser\'s denoising equals the native output (filter sg)', `max |d| positions ${agreement.sg.positions.toExponential(2)} m, rotations ${agreement.sg.rotations.toExponential(2)}`);
    }
    // After denoising, the three skeletons are still there; a screenshot of a busy frame.
    await page.evaluate((f) => window.posemendViewer.setFrame(f), busy);
    check(await page.evaluate(() => window.posemendViewer.visibleSkeletons()) === 3, 'three skeletons drawn after in-browser denoising');
    await page.screenshot({ path: a.screenshot });
    console.log(`screenshot: ${a.screenshot}`);
    check(errors.length === 0, 'no page errors', errors.join(' | '));
    console.log(`agreement: ${JSON.stringify(agreement)}`);
  } finally {
    await browser.close();
    server.child.kill('SIGINT');
  }
  const exit = await server.exited;
  check(exit.code === 0 && /stopped/.test(exit.out()), 'Ctrl-C (SIGINT) stops posemend view with status 0', `status ${exit.code} ${exit.signal ?? ''}`);
  const failed = checks.filter((c) => !c.ok).length;
  console.log(`browser_test: ${checks.length - failed} passed, ${failed} failed`);
  process.exit(failed ? 1 : 0);
}

main().catch((e) => {
  console.error(`browser_test: ${e.stack ?? e}`);
  process.exit(1);
});
