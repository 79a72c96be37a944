// A CSV file as the tests read it (leaderboards): a header line, then rows without quoted commas.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace posemend::test {

// The rows of `path` as header name -> field.
std::vector<std::map<std::string, std::string>> read_csv_rows(const std::string& path);

}  // namespace posemend::test
