#include "infer/viewer_server.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/text.h"

namespace posemend::viewer {

namespace fs = std::filesystem;

namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_stop_signal(int) { g_stop = 1; }

std::atomic<int> g_connections{0};

struct Response {
  int status = 200;
  std::string reason = "OK";
  std::string type = "text/plain; charset=utf-8";
  std::string body;      // small bodies (errors)
  fs::path file;         // or a file streamed from disk
  bool head = false;
};

const char* content_type(const fs::path& p) {
  const std::string e = p.extension().string();
  if (e == ".html") return "text/html; charset=utf-8";
  if (e == ".js" || e == ".mjs") return "text/javascript; charset=utf-8";
  if (e == ".css") return "text/css; charset=utf-8";
  if (e == ".json") return "application/json";
  if (e == ".wasm") return "application/wasm";
  if (e == ".png") return "image/png";
  if (e == ".svg") return "image/svg+xml";
  if (e == ".map") return "application/json";
  return "application/octet-stream";
}

Response error_response(int status, const std::string& reason) {
  Response r;
  r.status = status;
  r.reason = reason;
  r.body = std::to_string(status) + " " + reason + "\n";
  return r;
}

// Decodes %XX escapes; false on a malformed escape or an encoded NUL or slash.
bool percent_decode(const std::string& in, std::string& out) {
  out.clear();
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (in[i] != '%') {
      out += in[i];
      continue;
    }
    if (i + 2 >= in.size() || std::isxdigit(static_cast<unsigned char>(in[i + 1])) == 0 ||
        std::isxdigit(static_cast<unsigned char>(in[i + 2])) == 0)
      return false;
    const char c = static_cast<char>(std::stoi(in.substr(i + 1, 2), nullptr, 16));
    if (c == '\0' || c == '/') return false;
    out += c;
    i += 2;
  }
  return true;
}

// Maps a request to a file under `root` (or to the recording at /data/NAME when it is served
// from its own place). Only GET and HEAD; no "..", no escaping the root through links.
// The request head's lines, each without its line end (CRLF or a bare LF).
std::vector<std::string> head_lines(const std::string& request) {
  std::vector<std::string> lines;
  for (std::size_t b = 0; b < request.size();) {
    std::size_t e = request.find('\n', b);
    if (e == std::string::npos) e = request.size();
    std::string line = request.substr(b, e - b);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) break;  // the end of the head
    lines.push_back(std::move(line));
    b = e + 1;
  }
  return lines;
}

// Where the head ends (after its blank line, CRLF or LF), or npos.
std::size_t head_end(const std::string& request) {
  for (std::size_t i = request.find('\n'); i != std::string::npos; i = request.find('\n', i + 1)) {
    if (i + 1 < request.size() && request[i + 1] == '\n') return i + 2;
    if (i + 2 < request.size() && request[i + 1] == '\r' && request[i + 2] == '\n') return i + 3;
  }
  return std::string::npos;
}

// The Host header names this machine by a loopback name: localhost, 127.0.0.1 or [::1], with or
// without a port. Anything else (a DNS-rebinding page's own name, or no Host at all) is refused,
// so that a web page elsewhere cannot read the recording through the browser.
bool host_allowed(const std::vector<std::string>& lines) {
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const std::string& l = lines[i];
    const std::size_t colon = l.find(':');
    if (colon == std::string::npos) continue;
    std::string key = l.substr(0, colon);
    for (char& c : key) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (key != "host") continue;
    std::string v = l.substr(colon + 1);
    v.erase(0, v.find_first_not_of(" \t"));
    v.erase(v.find_last_not_of(" \t") + 1);
    for (char& c : v) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    std::string host = v;
    const std::size_t port_colon = v.rfind(':');
    if (port_colon != std::string::npos && (v[0] != '[' || port_colon > v.find(']'))) {
      const std::string port = v.substr(port_colon + 1);
      if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos) return false;
      host = v.substr(0, port_colon);
    }
    return host == "localhost" || host == "127.0.0.1" || host == "[::1]";
  }
  return false;
}

Response route(const std::string& request, const fs::path& root, const std::string& data_name, const fs::path& data_file) {
  const std::vector<std::string> lines = head_lines(request);
  const std::string line = lines.empty() ? std::string() : lines.front();
  const std::size_t sp1 = line.find(' ');
  const std::size_t sp2 = sp1 == std::string::npos ? std::string::npos : line.find(' ', sp1 + 1);
  if (sp1 == std::string::npos || sp2 == std::string::npos || line.compare(sp2 + 1, 5, "HTTP/") != 0)
    return error_response(400, "Bad Request");
  const std::string method = line.substr(0, sp1);
  std::string target = line.substr(sp1 + 1, sp2 - sp1 - 1);
  if (!host_allowed(lines)) return error_response(403, "Forbidden");
  if (method != "GET" && method != "HEAD") return error_response(405, "Method Not Allowed");
  target = target.substr(0, target.find_first_of("?#"));
  std::string path;
  if (target.empty() || target[0] != '/' || !percent_decode(target, path)) return error_response(400, "Bad Request");
  if (path == "/") path = "/index.html";
  // Reject any ".." segment outright (also "\" is not a separator here, so it stays in the name).
  for (std::size_t b = 1; b <= path.size();) {
    const std::size_t e = std::min(path.find('/', b), path.size());
    if (path.compare(b, e - b, "..") == 0 && e - b == 2) return error_response(403, "Forbidden");
    b = e + 1;
  }
  fs::path file;
  if (!data_file.empty() && path == "/data/" + data_name) {
    file = data_file;
  } else {
    std::error_code ec;
    const fs::path canonical_root = fs::canonical(root, ec);
    if (ec) return error_response(500, "Internal Server Error");
    file = fs::weakly_canonical(canonical_root / path.substr(1), ec);
    if (ec) return error_response(404, "Not Found");
    const auto [r_end, f_it] = std::mismatch(canonical_root.begin(), canonical_root.end(), file.begin(), file.end());
    if (r_end != canonical_root.end()) return error_response(403, "Forbidden");
  }
  if (!fs::is_regular_file(file)) return error_response(404, "Not Found");
  Response r;
  r.file = file;
  r.type = content_type(file);
  r.head = method == "HEAD";
  return r;
}

bool send_all(int fd, const char* data, std::size_t n) {
  while (n > 0) {
    const ssize_t k = ::send(fd, data, n, MSG_NOSIGNAL);
    if (k < 0) {
      if (errno == EINTR && g_stop == 0) continue;
      return false;
    }
    data += k;
    n -= static_cast<std::size_t>(k);
  }
  return true;
}

// Writes the response head and body (a file streamed from disk, or the small body).
void send_response(int fd, Response r);

// Reads the request head within kRequestDeadline in all (a client that drips a byte at a time
// cannot keep the connection: the deadline is for the whole head, not per read). Returns false
// when the client closed, failed or the server stops; sets `timed_out` when the deadline passed.
bool read_head(int fd, std::string& request, bool& timed_out) {
  const auto deadline = std::chrono::steady_clock::now() + kRequestDeadline;
  char buf[4096];
  timed_out = false;
  while (head_end(request) == std::string::npos && request.size() < kMaxHeadBytes) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) {
      timed_out = true;
      return true;
    }
    pollfd p{fd, POLLIN, 0};
    const int n = ::poll(&p, 1, static_cast<int>(std::min<long long>(left, 500)));
    if (g_stop != 0) return false;
    if (n <= 0) continue;  // this slice of the deadline, or EINTR
    const ssize_t k = ::recv(fd, buf, sizeof buf, 0);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    request.append(buf, static_cast<std::size_t>(k));
  }
  return true;
}

char* buf_discard() {
  thread_local char buf[4096];
  return buf;
}

void serve_connection(int fd, const fs::path& root, const std::string& data_name, const fs::path& data_file) {
  timeval tv{5, 0};  // a client that reads nothing does not hold the server
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  std::string request;
  bool timed_out = false;
  if (!read_head(fd, request, timed_out)) return;
  if (timed_out) {
    send_response(fd, error_response(408, "Request Timeout"));
    // The client may still be sending: half-close and drain a moment, so that closing with
    // unread bytes does not reset the connection before the client has read the 408.
    ::shutdown(fd, SHUT_WR);
    pollfd p{fd, POLLIN, 0};
    while (::poll(&p, 1, 300) > 0 && ::recv(fd, buf_discard(), 4096, 0) > 0) {
    }
    return;
  }
  send_response(fd, head_end(request) == std::string::npos ? error_response(431, "Request Header Fields Too Large")
                                                          : route(request, root, data_name, data_file));
}

void send_response(int fd, Response r) {
  std::uintmax_t length = r.body.size();
  std::ifstream in;
  if (!r.file.empty()) {
    std::error_code ec;
    length = fs::file_size(r.file, ec);
    in.open(r.file, std::ios::binary);
    if (ec || !in) {
      r = error_response(500, "Internal Server Error");
      length = r.body.size();
    }
  }
  std::string header = "HTTP/1.0 " + std::to_string(r.status) + " " + r.reason + "\r\nContent-Type: " + r.type +
                       "\r\nContent-Length: " + std::to_string(length) +
                       "\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n";
  if (!send_all(fd, header.data(), header.size()) || r.head) return;
  if (r.file.empty() || !in.is_open()) {
    send_all(fd, r.body.data(), r.body.size());
    return;
  }
  std::vector<char> chunk(1 << 16);
  while (in && g_stop == 0) {
    in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    const auto n = static_cast<std::size_t>(in.gcount());
    if (n == 0 || !send_all(fd, chunk.data(), n)) return;
  }
}

}  // namespace

namespace {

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

}  // namespace

// The folder is written beside `out` and renamed into place, so a failure leaves `out` as it was.
void write_page_folder(const fs::path& viewer, const fs::path& out, const std::string& name, const std::string& json_text) {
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

// Percent-encoding of a URL path segment or query value (unreserved characters kept).
std::string url_encode(const std::string& s) {
  std::string out;
  for (const unsigned char c : s) {
    if (std::isalnum(c) != 0 || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", c);
      out += buf;
    }
  }
  return out;
}

int serve(const fs::path& root, long port, const std::string& data_name, const fs::path& data_file) {
  const int listener = ::socket(AF_INET, SOCK_STREAM, 0);
  if (listener < 0) throw std::runtime_error(std::string("posemend view: socket: ") + std::strerror(errno));
  const int one = 1;
  ::setsockopt(listener, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);  // this machine only
  if (::bind(listener, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0 || ::listen(listener, 32) != 0) {
    const std::string why = std::strerror(errno);
    ::close(listener);
    throw std::runtime_error("posemend view: cannot listen on 127.0.0.1:" + std::to_string(port) + ": " + why +
                             (errno == EADDRINUSE ? " (give another --port, or --port 0 for any free one)" : ""));
  }
  socklen_t len = sizeof addr;
  ::getsockname(listener, reinterpret_cast<sockaddr*>(&addr), &len);
  const int bound = ntohs(addr.sin_port);

  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: poll and recv return on Ctrl-C
  struct sigaction old_int {}, old_term {};
  ::sigaction(SIGINT, &sa, &old_int);
  ::sigaction(SIGTERM, &sa, &old_term);

  const std::string base = "http://127.0.0.1:" + std::to_string(bound) + "/";
  std::printf("serving %s on %s (this machine only; Ctrl-C stops)\n", root.string().c_str(), base.c_str());
  std::printf("open %sindex.html?data=data/%s\n", base.c_str(), url_encode(data_name).c_str());
  std::fflush(stdout);
  while (g_stop == 0) {
    pollfd p{listener, POLLIN, 0};
    const int n = ::poll(&p, 1, 500);
    if (n <= 0) continue;  // timeout, or EINTR from the signal
    const int fd = ::accept(listener, nullptr, nullptr);
    if (fd < 0) continue;
    if (g_connections.load() >= kMaxConnections) {
      // Full: say so at once rather than queue (a client that holds connections idle must not
      // make the server start a thread for each). The send cannot block for long.
      timeval tv{1, 0};
      ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
      send_response(fd, error_response(503, "Service Unavailable"));
      ::close(fd);
      continue;
    }
    // One thread per connection: a browser opens several at once and may leave one idle (a
    // preconnect), which must not hold up the others. The handlers share nothing but g_stop and
    // the count of open connections.
    g_connections.fetch_add(1);
    std::thread([fd, root, data_name, data_file] {
      serve_connection(fd, root, data_name, data_file);
      ::close(fd);
      g_connections.fetch_sub(1);
    }).detach();
  }
  ::close(listener);
  ::sigaction(SIGINT, &old_int, nullptr);
  ::sigaction(SIGTERM, &old_term, nullptr);
  std::printf("posemend view: stopped\n");
  std::fflush(stdout);
  return 0;
}

}  // namespace posemend::viewer
