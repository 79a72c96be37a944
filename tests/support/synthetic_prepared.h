// A prepared training file, written by the production writer (train/prepared_file.h), with small, learnable,
// synthetic content, for tests of training, sweeps and evaluation that must run without
// ../shared: smooth per-sequence curves, corrupted with the real noise model.
#pragma once

#include <string>

namespace posemend::test {

// Writes `path`: `sequences` sequences of `frames` rows; subjects s % 4, subject 3 held out.
void write_synthetic_prepared(const std::string& path, int sequences = 12, int frames = 40);

}  // namespace posemend::test
