#include "support/synthetic_prepared.h"

#include <cmath>
#include <cstdint>
#include <vector>

#include "infer/h5.h"
#include "mocap/kinect17.h"
#include "mocap/noise.h"
#include "train/prepare.h"

namespace posemend::test {

void write_synthetic_prepared(const std::string& path, int sequences, int frames) {
  const std::size_t n = static_cast<std::size_t>(sequences * frames);
  std::vector<float> clean(n * kFeatureCount);
  std::vector<std::int32_t> seq(n), frame(n), subject(n);
  std::vector<std::uint8_t> test(n), random_split(n);
  std::vector<std::string> names;
  std::vector<std::int64_t> start, length;
  for (int s = 0; s < sequences; ++s) {
    names.push_back(std::to_string(s));
    names.back().insert(0, 1, 't');
    start.push_back(s * frames);
    length.push_back(frames);
    for (int f = 0; f < frames; ++f) {
      const std::size_t r = static_cast<std::size_t>(s * frames + f);
      seq[r] = s;
      frame[r] = f;
      subject[r] = s % 4;
      test[r] = s % 4 == 3 ? 1 : 0;
      random_split[r] = r % 10 == 0 ? 1 : 0;
      for (int k = 0; k < kFeatureCount; ++k)
        clean[r * kFeatureCount + static_cast<std::size_t>(k)] = static_cast<float>(std::sin(0.1 * f + 0.3 * k + s) * (k % 7 < 3 ? 2.0 : 0.5));
    }
  }
  NoiseParams p;
  p.occlusion_prob = 0.5;
  std::vector<float> occ(clean.size()), disp(clean.size()), both(clean.size());
  std::vector<RowCorruption> occ_masks(n), both_masks(n);
  corrupt_rows(clean, occ, 0, p, NoiseVariant::kOcclusions, 3, occ_masks);
  corrupt_rows(clean, disp, 0, p, NoiseVariant::kDisplacements, 3);
  corrupt_rows(clean, both, 0, p, NoiseVariant::kBoth, 3, both_masks);
  std::vector<std::uint16_t> occluded(n), occluded_both(n);
  for (std::size_t i = 0; i < n; ++i) {
    occluded[i] = occ_masks[i].occluded;
    occluded_both[i] = both_masks[i].occluded;
  }
  h5::File f = h5::File::create(path);
  f.create_group("/features");
  for (const auto& [name, v] : {std::pair{"clean", &clean}, {"occlusions", &occ}, {"displacements", &disp}, {"both", &both}})
    f.write(std::string("/features/") + name, *v, {n, kFeatureCount});
  f.create_group("/rows");
  f.write("/rows/sequence", seq, {n});
  f.write("/rows/frame", frame, {n});
  f.write("/rows/subject", subject, {n});
  f.write("/rows/occluded", occluded, {n});
  f.write("/rows/occluded_both", occluded_both, {n});
  f.create_group("/splits");
  f.write("/splits/subject", test, {n});
  f.write("/splits/random_frames", random_split, {n});
  f.create_group("/sequences");
  f.write_strings("/sequences/name", names);
  f.write("/sequences/start", start, {start.size()});
  f.write("/sequences/length", length, {length.size()});
  f.set_attribute("/", "format", std::string("posemend-prepared"));
  f.set_attribute("/", "format_version", static_cast<std::int64_t>(kPreparedFormatVersion));
  f.set_attribute("/", "feature_layout_version", static_cast<std::int64_t>(kFeatureLayoutVersion));
  f.set_attribute("/", "fps", 30.0);
  f.set_attribute("/", "alignment", std::string("full"));
  f.set_attribute("/", "scale_mode", std::string("first-frame"));
  f.set_attribute("/", "default_split", std::string("subject"));
}


}  // namespace posemend::test
