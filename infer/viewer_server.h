// The viewer's HTTP server and page folder (for `posemend view`): a small HTTP/1.0 server of the page folder
// on 127.0.0.1, for a browser on this machine, made to withstand one that is not friendly.
//  - GET and HEAD of regular files under `root` only (no "..", no escaping the root through
//    links), or of the recording at /data/NAME when it is served from its own place;
//  - only requests whose Host is localhost, 127.0.0.1 or [::1] (with or without a port): 403
//    otherwise, so that a DNS-rebinding page cannot read the recording;
//  - a thread per connection, at most kMaxConnections at once: one more gets 503 at once;
//  - kRequestDeadline for the whole request head (a drip-fed head gets 408), at most
//    kMaxHeadBytes (431); CRLF or bare-LF line ends.
#pragma once

#include <chrono>
#include <cstddef>
#include <filesystem>
#include <string>

namespace posemend::viewer {

// Connections served at once (a browser opens about 6 per host).
inline constexpr int kMaxConnections = 16;
// The time a client has to send its whole request head, and the head's size limit.
inline constexpr std::chrono::seconds kRequestDeadline{10};
inline constexpr std::size_t kMaxHeadBytes = 16384;

// Serves `root` on 127.0.0.1:`port` (0 = any free port) until SIGINT or SIGTERM, then returns 0.
// Prints the address and the page's URL with the recording `data_name` on stdout. `data_file`,
// when not empty, is the file served as /data/`data_name`. Throws std::runtime_error when the
// port cannot be bound.
int serve(const std::filesystem::path& root, long port, const std::string& data_name, const std::filesystem::path& data_file);

// Writes the page folder `out` whole or not at all: the built page of `viewer_dir` (every file but
// NOT_BUILT.txt), the recording `json_text` as data/`data_name` and as recording.js (a script a
// file:// page can load where it cannot fetch). Written into a temporary folder beside `out`,
// renamed into place when complete (removed on failure, e.g. a full disk). An existing `out` is
// replaced only when it is empty or an earlier page folder (index.html and recording.js), never a
// folder of other files. Throws InputError naming the folder.
void write_page_folder(const std::filesystem::path& viewer_dir, const std::filesystem::path& out, const std::string& data_name,
                       const std::string& json_text);

// Percent-encoding of a URL path segment or query value (unreserved characters kept).
std::string url_encode(const std::string& s);

}  // namespace posemend::viewer
