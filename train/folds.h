// Cross-validation folds and seeded shuffles, independent of the standard library's
// distributions (whose output is implementation-defined), so they are the same everywhere.
#pragma once

#include <cstdint>
#include <vector>

namespace posemend {

// Assigns each item to one of k folds so that items of one group never straddle folds and the
// folds hold nearly equal item counts: groups are ordered by size (largest first, ties in a
// seeded random order) and each goes to the fold with the fewest items so far. With every item
// its own group this is a seeded random split into k near-equal folds. Returns fold per item.
std::vector<int> assign_folds(const std::vector<std::int64_t>& group_of_item, int k, std::uint64_t seed);

// A seeded permutation of 0..n-1 (Fisher-Yates on the project's counter-based generator).
std::vector<std::int64_t> seeded_permutation(std::int64_t n, std::uint64_t seed, std::uint64_t stream);

}  // namespace posemend
