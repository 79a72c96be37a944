// The one spelling of each value of a settings enum (a closed set: scale modes, filters, noise
// variants, ...). Every command, file reader and writer, the C ABI and the exporters go through
// these, so a value is spelled, parsed and rejected the same way everywhere. The JSON glue is
// in infer/settings_json.h (core/enum_names.h itself stays free of JSON).
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace posemend {

// Requires the enum's values to be 0 .. N-1 in declaration order: names[i] spells E(i).
template <class E, std::size_t N>
struct EnumNames {
  const char* what;                       // the setting, in errors: "scale mode"
  std::array<std::string_view, N> names;  // in the enum's order

  // The spelling of `e`. An out-of-range value (a bad cast) is a bug: std::logic_error.
  std::string_view name(E e) const {
    const auto i = static_cast<std::size_t>(e);
    if (i >= N) throw std::logic_error(std::string(what) + ": value " + std::to_string(i) + " has no name");
    return names[i];
  }
  std::optional<E> find(std::string_view s) const {
    for (std::size_t i = 0; i < N; ++i)
      if (names[i] == s) return static_cast<E>(i);
    return std::nullopt;
  }
  // std::invalid_argument for a name not in the set: "unknown scale mode 'median', expected
  // first-frame or running-median".
  E parse(std::string_view s) const {
    if (const auto e = find(s)) return *e;
    throw std::invalid_argument("unknown " + std::string(what) + " '" + std::string(s) + "', expected " + alternatives());
  }
  // "a, b or c".
  std::string alternatives() const {
    std::string s;
    for (std::size_t i = 0; i < N; ++i) s += std::string(i == 0 ? "" : i + 1 == N ? " or " : ", ") + std::string(names[i]);
    return s;
  }
};

}  // namespace posemend
