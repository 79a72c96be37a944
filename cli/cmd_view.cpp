// posemend view: the browser viewer (infer/viewer) on a viewer JSON (infer/pose_json.h). Checks
// the document, writes the page folder whole or not at all (--out), and serves the page with
// infer/viewer_server.h (127.0.0.1 only), or only writes the folder to open from file://.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "core/error.h"
#include "core/json_config.h"
#include "core/text.h"
#include "infer/pose_json.h"
#include "infer/viewer_server.h"

namespace posemend::cli {

namespace {

namespace fs = std::filesystem;

constexpr const char* kViewHelp =
    "usage: posemend view FILE.json [--out DIR] [--port N] [--no-serve]\n"
    "\n"
    "Opens a viewer JSON (posemend denoise --format json [--compare]) in the browser viewer: the ground\n"
    "truth (green), the input (red, occluded joints ringed) and the denoised skeleton (blue, joints coloured\n"
    "by their error where there is a ground truth), with a timeline. The page can also run an exported ONNX\n"
    "model (posemend export) on a recording dropped on it (onnxruntime-web, in the browser).\n"
    "\n"
    "By default the page and FILE.json are served on http://127.0.0.1:PORT/ (this machine only) until\n"
    "Ctrl-C or SIGTERM (exit status 0); the address to open is printed. The server answers only requests\n"
    "whose Host is localhost, 127.0.0.1 or [::1] (403 otherwise), serves 16 connections at once (503\n"
    "beyond) and gives each 10 s to send its request head (408).\n"
    "\n"
    "options:\n"
    "  --out DIR      also write the page folder to DIR (the page, its scripts, data/FILE.json and\n"
    "                 recording.js) and serve that; written whole beside DIR and renamed into place (an\n"
    "                 existing DIR must be empty or an earlier page folder, which is replaced)\n"
    "  --port N       port on 127.0.0.1 (default 8765; 0 = any free port)\n"
    "  --no-serve     only write the page folder (needs --out) and print its file:// address; the page plays\n"
    "                 the recording from file://, in-browser denoising needs it served\n"
    "\n"
    "The page is built by the CMake build into BUILD/viewer (from infer/viewer, with the npm packages of\n"
    "scripts/setup_viewer.sh); $POSEMEND_VIEWER_DIR overrides where it is looked for.\n";

std::string viewer_dir() {
  if (const char* env = std::getenv("POSEMEND_VIEWER_DIR"); env != nullptr && *env != '\0') return env;
  return POSEMEND_VIEWER_DIR;
}

// The built page, or an InputError saying what is missing and how to build it.
fs::path find_viewer() {
  const fs::path dir = viewer_dir();
  for (const char* f : {"index.html", "style.css", "viewer.bundle.js", "vendor/ort.wasm.min.js", "vendor/ort-wasm-simd-threaded.mjs",
                        "vendor/ort-wasm-simd-threaded.wasm"}) {
    if (fs::is_regular_file(dir / f)) continue;
    std::string why = "the viewer page is not built (no " + std::string(f) + ")";
    if (fs::is_regular_file(dir / "NOT_BUILT.txt")) {
      std::string note = read_text_file((dir / "NOT_BUILT.txt").string());
      while (!note.empty() && note.back() == '\n') note.pop_back();
      why += ": " + note;
    } else {
      why += "; run scripts/setup_viewer.sh, then build (cmake --build BUILD), or set POSEMEND_VIEWER_DIR";
    }
    throw InputError({dir.string(), 0, 0}, why);
  }
  return dir;
}

}  // namespace

int run_view(int argc, char** argv) {
  const Args a(argc, argv, {"--out", "--port"}, {"--no-serve"});
  if (a.help()) {
    std::fputs(kViewHelp, stdout);
    return 0;
  }
  if (a.positional().size() != 1)
    throw UsageError(a.positional().empty() ? "no input, expected FILE.json (posemend denoise --format json)"
                                            : "one FILE.json expected, got " + std::to_string(a.positional().size()) + " arguments");
  const long port = a.get_int("--port", 8765, 0, 65535);  // 0: any free port
  const bool serve_page = !a.has("--no-serve");
  if (!serve_page && !a.has("--out")) throw UsageError("--no-serve writes the page folder only: give --out DIR");
  if (!serve_page && a.has("--port")) throw UsageError("--port does not apply with --no-serve");

  const std::string file = a.positional().front();
  const std::string text = read_text_file(file);
  nlohmann::json doc;
  try {
    doc = parse_json_text(text, file);
  } catch (const InputError& e) {
    throw InputError(e.where(), e.message() + "; expected a posemend-viewer document (posemend denoise --format json)");
  }
  validate_viewer_json(doc, file);
  const fs::path viewer = find_viewer();
  std::string name = fs::path(file).filename().string();
  if (fs::path(name).extension() != ".json") name += ".json";

  if (a.has("--out")) {
    // Normalised without a trailing slash: the temporary folder goes beside DIR, not inside it.
    fs::path out = fs::absolute(a.get("--out")).lexically_normal();
    if (out.filename().empty()) out = out.parent_path();
    viewer::write_page_folder(viewer, out, name, text);
    std::printf("wrote the viewer page %s (%d frames, sequences %s)\n", out.string().c_str(), doc["frames"].get<int>(),
                [&doc] {
                  std::string s;
                  for (const auto& [k, v] : doc["sequences"].items()) s += (s.empty() ? "" : ", ") + k;
                  return s;
                }().c_str());
    if (!serve_page) {
      std::string url = "file://";
      for (const auto& part : out / "index.html") {
        if (part == "/") continue;
        url += '/';  // (appended apart: GCC 12's -Wrestrict misreads "/" + string here)
        url += viewer::url_encode(part.string());
      }
      std::printf("open %s\n", url.c_str());
      return 0;
    }
    return viewer::serve(out, port, name, {});
  }
  return viewer::serve(viewer, port, name, fs::absolute(file));
}

}  // namespace posemend::cli
