// The model file's content, through the same checks as load_model (infer/model_file.h
// ModelObjects): the attributes (format, versions, the architecture, pipeline and training JSON)
// and the datasets (/params, /zscore/*, /metrics/*). Fuzzing the HDF5 bytes themselves mostly
// exercises libhdf5, whose bugs are not ours to fix (fuzz_model_h5 does that, outside the crash
// count); this target fuzzes what a damaged or hand-made file can say to posemend.
//
// Input: one object per line (a line that is neither is ignored)
//   @NAME TEXT                 an attribute (integers are parsed from TEXT when asked for one)
//   /DATASET COUNT V1 V2 ...   a dataset of COUNT values, V1 V2 ... repeated cyclically (nan,
//                              inf allowed); COUNT is capped at 2^22 (a harness limit: a real file
//                              holds at most as many values as its bytes allow)
// tests/data/fuzz/model/*.txt are seeds.
#include <charconv>
#include <cmath>
#include <limits>
#include <map>

#include "fuzz/fuzz_common.h"
#include "infer/model_file.h"

namespace {

using posemend::InputError;

class TextModelObjects final : public posemend::ModelObjects {
 public:
  explicit TextModelObjects(std::string_view text) {
    while (!text.empty()) {
      const std::size_t nl = text.find('\n');
      std::string_view line = text.substr(0, nl);
      text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
      if (line.size() < 2) continue;
      const std::size_t sp = line.find(' ');
      const std::string name(line.substr(line[0] == '@' ? 1 : 0, sp == std::string_view::npos ? line.size() : sp - (line[0] == '@' ? 1 : 0)));
      const std::string_view rest = sp == std::string_view::npos ? std::string_view() : line.substr(sp + 1);
      if (line[0] == '@') attributes_[name] = std::string(rest);
      else if (line[0] == '/') datasets_[name] = std::string(rest);
    }
  }
  bool has_attribute(const std::string& name) const override { return attributes_.count(name) != 0; }
  std::string string_attribute(const std::string& name) const override { return attribute(name); }
  std::int64_t int_attribute(const std::string& name) const override {
    const std::string& s = attribute(name);
    std::int64_t v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size()) fail("/", "attribute '" + name + "' is not an integer");
    return v;
  }
  bool exists(const std::string& dataset) const override { return datasets_.count(dataset) != 0; }
  std::vector<float> read_float(const std::string& d) const override { return values<float>(d); }
  std::vector<double> read_double(const std::string& d) const override { return values<double>(d); }
  std::vector<std::int32_t> read_int32(const std::string& d) const override { return values<std::int32_t>(d); }

 private:
  [[noreturn]] static void fail(const std::string& object, const std::string& what) {
    throw InputError({"fuzz.h5", 0, 0}, "object '" + object + "': " + what);
  }
  const std::string& attribute(const std::string& name) const {
    const auto it = attributes_.find(name);
    if (it == attributes_.end()) fail("/", "missing attribute '" + name + "'");
    return it->second;
  }
  template <typename T>
  std::vector<T> values(const std::string& name) const {
    const auto it = datasets_.find(name);
    if (it == datasets_.end()) fail(name, "missing dataset");
    const std::string& s = it->second;
    const char* p = s.data();
    const char* end = s.data() + s.size();
    std::size_t count = 0;
    auto r = std::from_chars(p, end, count);
    if (r.ec != std::errc()) fail(name, "no value count");
    count = std::min<std::size_t>(count, std::size_t{1} << 22);
    std::vector<double> cycle;
    for (p = r.ptr; p < end;) {
      while (p < end && *p == ' ') ++p;
      if (p == end) break;
      double v = 0;
      r = std::from_chars(p, end, v);
      if (r.ec != std::errc()) fail(name, "read failed (wrong type?)");
      // As HDF5 converts a double beyond float's range: to an infinity.
      if (std::is_same_v<T, float> && std::isfinite(v) && std::fabs(v) > static_cast<double>(std::numeric_limits<float>::max()))
        v = std::copysign(std::numeric_limits<double>::infinity(), v);
      cycle.push_back(v);
      p = r.ptr;
    }
    if constexpr (std::is_integral_v<T>)
      for (const double v : cycle)
        if (!(v >= -2147483648.0 && v <= 2147483647.0)) fail(name, "read failed (wrong type?)");
    std::vector<T> out(count);
    for (std::size_t i = 0; i < count && !cycle.empty(); ++i) out[i] = static_cast<T>(cycle[i % cycle.size()]);
    return out;
  }
  std::map<std::string, std::string> attributes_, datasets_;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  const std::string_view text = fuzz::as_text(data, size);
  if (fuzz::json_nesting_depth(text) > fuzz::kMaxJsonDepth) return 0;
  fuzz::rejecting_input_errors([&] {
    const ModelFile m = load_model(TextModelObjects(text), "fuzz.h5");
    fuzz::require(m.model.parameter_count() == m.model.params.size(), "parameters fit the architecture");
  });
  return 0;
}
