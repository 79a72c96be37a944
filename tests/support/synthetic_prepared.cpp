#include "support/synthetic_prepared.h"

#include <cmath>
#include <cstdint>
#include <vector>

#include "mocap/kinect17.h"
#include "mocap/noise.h"
#include "train/prepared_file.h"

namespace posemend::test {

void write_synthetic_prepared(const std::string& path, int sequences, int frames) {
  const std::size_t n = static_cast<std::size_t>(sequences * frames);
  PreparedArrays a;
  a.clean.resize(n * kFeatureCount);
  a.row_sequence.resize(n);
  a.row_frame.resize(n);
  a.row_subject.resize(n);
  a.split_subject.resize(n);
  a.split_random_frames.resize(n);
  for (int s = 0; s < sequences; ++s) {
    a.names.push_back(std::to_string(s));
    a.names.back().insert(0, 1, 't');
    a.starts.push_back(s * frames);
    a.lengths.push_back(frames);
    for (int f = 0; f < frames; ++f) {
      const std::size_t r = static_cast<std::size_t>(s * frames + f);
      a.row_sequence[r] = s;
      a.row_frame[r] = f;
      a.row_subject[r] = s % 4;
      a.split_subject[r] = s % 4 == 3 ? 1 : 0;
      a.split_random_frames[r] = r % 10 == 0 ? 1 : 0;
      for (int k = 0; k < kFeatureCount; ++k)
        a.clean[r * kFeatureCount + static_cast<std::size_t>(k)] = static_cast<float>(std::sin(0.1 * f + 0.3 * k + s) * (k % 7 < 3 ? 2.0 : 0.5));
    }
  }
  NoiseParams p;
  p.occlusion_prob = 0.5;
  a.occlusions.resize(a.clean.size());
  a.displacements.resize(a.clean.size());
  a.both.resize(a.clean.size());
  std::vector<RowCorruption> occ_masks(n), both_masks(n);
  corrupt_rows(a.clean, a.occlusions, 0, p, NoiseVariant::kOcclusions, 3, occ_masks);
  corrupt_rows(a.clean, a.displacements, 0, p, NoiseVariant::kDisplacements, 3);
  corrupt_rows(a.clean, a.both, 0, p, NoiseVariant::kBoth, 3, both_masks);
  a.occluded.resize(n);
  a.occluded_both.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    a.occluded[i] = occ_masks[i].occluded;
    a.occluded_both[i] = both_masks[i].occluded;
  }
  PreparedAttributes t;  // 30 fps, full alignment, first-frame scale, the subject split
  write_prepared_file(path, a, t);
}

}  // namespace posemend::test
