#include "train/folds.h"

#include <algorithm>
#include <map>
#include <numeric>

#include "core/error.h"
#include "mocap/noise.h"

namespace posemend {

std::vector<std::int64_t> seeded_permutation(std::int64_t n, std::uint64_t seed, std::uint64_t stream) {
  std::vector<std::int64_t> p(static_cast<std::size_t>(n));
  std::iota(p.begin(), p.end(), 0);
  noise_rng::Generator g(noise_rng::key(seed, stream, 0x5eed));
  for (std::int64_t i = n - 1; i > 0; --i) {
    const auto j = static_cast<std::int64_t>(g.below(static_cast<std::uint32_t>(i + 1)));
    std::swap(p[static_cast<std::size_t>(i)], p[static_cast<std::size_t>(j)]);
  }
  return p;
}

std::vector<int> assign_folds(const std::vector<std::int64_t>& group_of_item, int k, std::uint64_t seed) {
  POSEMEND_CHECK(k >= 2, "at least two folds");
  std::map<std::int64_t, std::int64_t> size;
  for (auto g : group_of_item) ++size[g];
  std::vector<std::int64_t> groups;
  for (const auto& [g, n] : size) groups.push_back(g);
  const auto perm = seeded_permutation(static_cast<std::int64_t>(groups.size()), seed, 17);
  std::vector<std::int64_t> shuffled;
  for (auto i : perm) shuffled.push_back(groups[static_cast<std::size_t>(i)]);
  std::stable_sort(shuffled.begin(), shuffled.end(), [&](std::int64_t a, std::int64_t b) { return size[a] > size[b]; });
  std::vector<std::int64_t> load(static_cast<std::size_t>(k), 0);
  std::map<std::int64_t, int> fold_of_group;
  for (auto g : shuffled) {
    const auto f = static_cast<int>(std::min_element(load.begin(), load.end()) - load.begin());
    fold_of_group[g] = f;
    load[static_cast<std::size_t>(f)] += size[g];
  }
  std::vector<int> out;
  out.reserve(group_of_item.size());
  for (auto g : group_of_item) out.push_back(fold_of_group[g]);
  return out;
}

}  // namespace posemend
