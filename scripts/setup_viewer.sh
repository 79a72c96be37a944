#!/usr/bin/env bash
# Installs what the browser viewer (infer/viewer) and its tests (tests/viewer) use, only what is
# missing (idempotent):
#   infer/viewer/node_modules: three, onnxruntime-web, esbuild, playwright-core (exact versions
#     in infer/viewer/package.json, locked by package-lock.json; `npm ci`)
#   Debian's chromium (/usr/bin/chromium), for the real-browser test and screenshots
# Usage: scripts/setup_viewer.sh [--npm | --browser]   (one part only; default both: scripts/test.sh
# installs the browser in the background while it builds)
# The CMake build bundles the page from infer/viewer/node_modules; without them it says so and
# `posemend view` cannot run, and the viewer tests skip, naming what is missing.
set -euo pipefail
part=${1:-both}
case $part in
  --npm | --browser | both) ;;
  *) echo "setup_viewer: unknown argument '$part' (expected --npm or --browser)" >&2; exit 2 ;;
esac
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dir="$here/infer/viewer"

if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  echo "setup_viewer: node and npm are needed" >&2
  exit 1
fi

# Up to date when every locked package is installed at its locked version.
up_to_date() {
  node -e '
    const fs = require("fs"), path = require("path");
    const dir = process.argv[1];
    const lock = JSON.parse(fs.readFileSync(path.join(dir, "package-lock.json"), "utf8"));
    for (const [p, info] of Object.entries(lock.packages)) {
      if (!p || info.optional) continue;
      const f = path.join(dir, p, "package.json");
      if (!fs.existsSync(f) || JSON.parse(fs.readFileSync(f, "utf8")).version !== info.version) process.exit(1);
    }' "$dir"
}
if [[ $part == --browser ]]; then
  :
elif up_to_date; then
  echo "setup_viewer: npm packages present"
else
  echo "setup_viewer: installing the viewer's npm packages (npm ci) into infer/viewer"
  # playwright-core drives Debian's chromium; it must never download a browser of its own.
  (cd "$dir" && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund)
fi

if [[ $part == --npm ]]; then
  exit 0
elif [[ -x /usr/bin/chromium ]]; then
  echo "setup_viewer: chromium present"
else
  echo "setup_viewer: installing Debian's chromium"
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO=sudo
  $SUDO apt-get update -qq
  # fonts-liberation: chromium's recommended fonts, so that screenshots show text.
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends chromium fonts-liberation
fi
/usr/bin/chromium --version 2>/dev/null  # (its wrapper script prints a harmless shell warning)
