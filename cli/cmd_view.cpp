// posemend view: the browser viewer (infer/viewer) on a viewer JSON (infer/pose_json.h). Checks
// the document, writes the page folder whole or not at all (--out), and serves the page with
// infer/viewer_server.h (127.0.0.1 only), or only writes the folder to open from file://.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "infer/json_config.h"
#include "infer/viewer_server.h"
#include "mocap/error.h"
#include "mocap/text.h"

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

// Checks that `doc` is a posemend-viewer document (infer/pose_json.h); errors name the JSON path.
void validate_viewer_json(const nlohmann::json& doc, const std::string& file) {
  auto fail = [&file](const std::string& path, const std::string& what) {
    throw InputError({file, 0, 0}, path + ": " + what);
  };
  if (!doc.is_object()) fail("/", "expected a JSON object (a posemend-viewer document from posemend denoise --format json)");
  if (!doc.contains("format") || doc["format"] != "posemend-viewer")
    fail("/format", "expected \"posemend-viewer\" (write one with posemend denoise --format json), got " +
                        (doc.contains("format") ? doc["format"].dump() : std::string("nothing")));
  if (doc.contains("format_version") && doc["format_version"] != 1)
    fail("/format_version", "version " + doc["format_version"].dump() + " is not supported (supported: 1)");
  if (!doc.contains("fps") || !doc["fps"].is_number() || !(doc["fps"].get<double>() > 0)) fail("/fps", "expected a positive number");
  if (!doc.contains("frames") || !doc["frames"].is_number_integer() || doc["frames"].get<long>() < 1)
    fail("/frames", "expected a positive integer");
  const auto frames = static_cast<std::size_t>(doc["frames"].get<long>());
  if (doc.contains("convention") && doc["convention"] != "native" && doc["convention"] != "unity")
    fail("/convention", "expected \"native\" or \"unity\"");
  if (!doc.contains("sequences") || !doc["sequences"].is_object()) fail("/sequences", "expected an object");
  const nlohmann::json& seqs = doc["sequences"];
  if (!seqs.contains("output")) fail("/sequences/output", "missing");
  for (const auto& [key, seq] : seqs.items()) {
    const std::string at = "/sequences/" + key;
    if (key != "output" && key != "input" && key != "ground_truth") fail(at, "unknown sequence (expected output, input, ground_truth)");
    if (!seq.is_array() || seq.size() != frames) fail(at, "expected " + std::to_string(frames) + " frames");
    for (std::size_t f = 0; f < frames; ++f) {
      for (const auto& [field, width] : {std::pair<const char*, std::size_t>{"positions", 3}, {"rotations", 4}}) {
        const std::string fat = at + "/" + std::to_string(f) + "/" + field;
        if (!seq[f].is_object() || !seq[f].contains(field) || !seq[f][field].is_array() || seq[f][field].size() != 17)
          fail(fat, "expected 17 joints");
        for (std::size_t j = 0; j < 17; ++j) {
          const nlohmann::json& v = seq[f][field][j];
          bool ok = v.is_array() && v.size() == width;
          for (std::size_t k = 0; ok && k < width; ++k) ok = v[k].is_number();
          if (!ok) fail(fat + "/" + std::to_string(j), "expected " + std::to_string(width) + " numbers");
        }
      }
    }
  }
  if (doc.contains("occluded")) {
    const nlohmann::json& occ = doc["occluded"];
    if (!occ.is_array() || occ.size() != frames) fail("/occluded", "expected " + std::to_string(frames) + " lists of joint indices");
    for (std::size_t f = 0; f < frames; ++f) {
      bool ok = occ[f].is_array();
      for (std::size_t k = 0; ok && k < occ[f].size(); ++k)
        ok = occ[f][k].is_number_integer() && occ[f][k].get<long>() >= 0 && occ[f][k].get<long>() < 17;
      if (!ok) fail("/occluded/" + std::to_string(f), "expected a list of joint indices 0..16");
    }
  }
}

// Writes the page folder's files into `out` (an empty folder): the built page, data/NAME and
// recording.js (the recording as a script, which a file:// page can load where it cannot fetch).
void write_page_files(const fs::path& viewer, const fs::path& out, const std::string& name, const std::string& json_text) {
  std::error_code ec;
  fs::create_directories(out / "data", ec);
  if (ec) throw InputError({out.string(), 0, 0}, "cannot create the page folder: " + ec.message());
  for (const auto& entry : fs::recursive_directory_iterator(viewer)) {
    const fs::path rel = fs::relative(entry.path(), viewer);
    if (entry.is_directory()) {
      fs::create_directories(out / rel, ec);
      if (ec) throw InputError({(out / rel).string(), 0, 0}, "cannot create the folder: " + ec.message());
    } else if (entry.is_regular_file() && rel != "NOT_BUILT.txt") {
      write_file_atomically((out / rel).string(), read_text_file(entry.path().string()));
    }
  }
  write_file_atomically((out / "data" / name).string(), json_text);
  // The JSON text is a JavaScript expression; escape the two line separators JSON allows raw.
  std::string script = "window.posemendRecording = {\"name\": " + nlohmann::json(name).dump() + ", \"data\": ";
  for (std::size_t i = 0; i < json_text.size(); ++i) {
    if (json_text.compare(i, 3, "\xE2\x80\xA8") == 0 || json_text.compare(i, 3, "\xE2\x80\xA9") == 0) {
      script += json_text[i + 2] == '\xA8' ? "\\u2028" : "\\u2029";
      i += 2;
    } else {
      script += json_text[i];
    }
  }
  while (!script.empty() && (script.back() == '\n' || script.back() == ' ')) script.pop_back();
  script += "};\n";
  write_file_atomically((out / "recording.js").string(), script);
}

// Writes the page folder `out` whole or not at all: into a temporary folder beside it, renamed
// into place when complete (removed on failure, e.g. a full disk). An existing `out` is replaced
// only when it is empty or an earlier page folder (index.html and recording.js), never a folder
// of other files.
void write_page(const fs::path& viewer, const fs::path& out, const std::string& name, const std::string& json_text) {
  std::error_code ec;
  const bool exists = fs::exists(out, ec);
  if (exists) {
    const bool empty = fs::is_directory(out, ec) && fs::is_empty(out, ec);
    const bool page = fs::is_regular_file(out / "index.html", ec) && fs::is_regular_file(out / "recording.js", ec);
    if (!empty && !page)
      throw InputError({out.string(), 0, 0}, "exists and is not a viewer page folder; give a new or empty folder for --out");
  }
  const std::string tag = ".tmp-" + std::to_string(::getpid());
  const fs::path tmp = out.string() + tag, old = out.string() + ".old" + tag;
  fs::remove_all(tmp, ec);
  try {
    fs::create_directories(tmp, ec);
    if (ec) throw InputError({tmp.string(), 0, 0}, "cannot create the page folder: " + ec.message());
    write_page_files(viewer, tmp, name, json_text);
    if (exists) {
      fs::rename(out, old, ec);
      if (ec) throw InputError({out.string(), 0, 0}, "cannot replace the page folder: " + ec.message());
    }
    fs::rename(tmp, out, ec);
    if (ec) {
      if (exists) fs::rename(old, out, ec);
      throw InputError({out.string(), 0, 0}, "cannot move the page folder into place: " + ec.message());
    }
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(tmp, ignored);
    throw;
  }
  if (exists) fs::remove_all(old, ec);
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
    write_page(viewer, out, name, text);
    std::printf("wrote the viewer page %s (%d frames, sequences %s)\n", out.string().c_str(), doc["frames"].get<int>(),
                [&doc] {
                  std::string s;
                  for (const auto& [k, v] : doc["sequences"].items()) s += (s.empty() ? "" : ", ") + k;
                  return s;
                }().c_str());
    if (!serve_page) {
      std::string url = "file://";
      for (const auto& part : out / "index.html")
        if (part != "/") url += "/" + viewer::url_encode(part.string());
      std::printf("open %s\n", url.c_str());
      return 0;
    }
    return viewer::serve(out, port, name, {});
  }
  return viewer::serve(viewer, port, name, fs::absolute(file));
}

}  // namespace posemend::cli
