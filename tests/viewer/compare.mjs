// Comparisons shared by the viewer tests (check_port.mjs in node, browser_test.mjs in chromium).

// Largest absolute difference between two equally long arrays.
export function maxDiff(a, b) {
  let m = 0;
  for (let i = 0; i < a.length; ++i) m = Math.max(m, Math.abs(a[i] - b[i]));
  return m;
}

// Largest difference between two arrays of quaternions (4 numbers each), up to sign: q and -q
// are one rotation.
export function maxQuatDiff(a, b) {
  let m = 0;
  for (let i = 0; i < a.length; i += 4) {
    let plus = 0;
    let minus = 0;
    for (let k = 0; k < 4; ++k) {
      plus = Math.max(plus, Math.abs(a[i + k] - b[i + k]));
      minus = Math.max(minus, Math.abs(a[i + k] + b[i + k]));
    }
    m = Math.max(m, Math.min(plus, minus));
  }
  return m;
}
