// --runner mpi: `mpirun -np 2 posemend sweep --runner mpi` gives the local runner's leaderboard,
// and `mpirun -np 2 posemend train --runner mpi` (data-parallel) the weights of one process with
// the same global batch, within the float summation-order tolerance derived below, while a run
// that sees other rows per step (what a wrong split would do) is far outside it. Tiny synthetic
// data and models (seconds per test); skipped with a message where mpirun is absent or posemend
// was built without MPI.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "core/text.h"
#include "infer/model_file.h"
#include "support/csv_rows.h"
#include "support/sanitizers.h"
#include "support/synthetic_prepared.h"
#include "support/test_support.h"
#include "train/mpi_comm.h"

namespace test_mpi {

using namespace posemend;
namespace fs = std::filesystem;

namespace {

// mpirun as this machine needs it: CI runs as root (which OpenMPI refuses unless told), two
// ranks on a 2-core machine that others share (--oversubscribe), and the shared-memory and
// self transports only (a container has no usable network transport to probe). In an ASan
// build the ranks run without LeakSanitizer: OpenMPI's plugins leak at exit from code it has
// already unloaded (dlclose), so the reports name "<unknown module>" and no suppression can
// match them (seen in the sanitize build of scripts/test.sh). AddressSanitizer's other checks
// stay on, and the same sweep and training code is leak-checked by the tests without MPI.
std::string mpirun(const std::string& /*dir*/, int ranks) {
  // Appended piece by piece: GCC 12 warns falsely (-Warray-bounds) on literal + std::to_string.
  std::string cmd;
  if (POSEMEND_TEST_ASAN) cmd += "ASAN_OPTIONS=detect_leaks=0 ";
  cmd +=
      "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl_vader_single_copy_mechanism=none "
      "mpirun --oversubscribe --bind-to none --mca btl self,vader -np ";
  cmd += std::to_string(ranks);
  cmd += ' ';
  return cmd;
}

// Why the MPI tests cannot run here, or "".
std::string mpi_missing() {
  if (!mpi_built_in()) return "this posemend was built without MPI (POSEMEND_MPI; scripts/setup.sh installs OpenMPI)";
  if (test::run_command("command -v mpirun", nullptr) != 0) return "mpirun is not installed (openmpi-bin; scripts/setup.sh)";
  return "";
}

#define POSEMEND_SKIP_WITHOUT_MPI()                       \
  do {                                                    \
    const std::string why = mpi_missing();                \
    if (!why.empty()) GTEST_SKIP() << why;                \
  } while (false)

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// 12 sequences of 30 rows: 270 training rows, 135 per fold of 2; batches of 32 leave a last batch
// of 7 (2 folds) or 14 (the final model), so the ranks' slices are uneven too.
const char* kTinyTrain =
    R"({"model": {"width": 16}, "epochs": 3, "batch_size": 32, "threads": 1, "early_stopping": {"patience": 0},
        "cross_validation": {"folds": 2}})";

// The largest |a - b| over the parameters, and the largest |a|.
struct Difference {
  double max_abs = 0, max_weight = 0;
};
Difference difference(const std::string& a_path, const std::string& b_path) {
  const nn::Vector a = load_model(a_path).model.params, b = load_model(b_path).model.params;
  EXPECT_EQ(a.size(), b.size());
  Difference d;
  for (nn::Index i = 0; i < std::min(a.size(), b.size()); ++i) {
    d.max_abs = std::max(d.max_abs, static_cast<double>(std::fabs(a[i] - b[i])));
    d.max_weight = std::max(d.max_weight, static_cast<double>(std::fabs(a[i])));
  }
  return d;
}

}  // namespace

TEST(MpiSweep, TwoRanksGiveTheLocalRunnersLeaderboard) {
  POSEMEND_SKIP_WITHOUT_MPI();
  const test::TempDir dir("mpi-sweep");
  test::write_synthetic_prepared(dir.path() + "/prepared.h5", 12, 30);
  nlohmann::json j = nlohmann::json::parse(R"({"folds": 2, "inference_calls": 50, "grid": {"/model/width": [8, 16], "/model/blocks": [1, 2]}})");
  j["base"] = nlohmann::json::parse(R"({"epochs": 2, "batch_size": 32, "threads": 1, "early_stopping": {"patience": 0}})");
  j["data"] = dir.path() + "/prepared.h5";
  std::ofstream(dir.path() + "/sweep.json") << j.dump(2);
  const std::string bin = test::posemend_binary(), cfg = " sweep --quiet --config " + dir.path() + "/sweep.json --out " + dir.path();
  std::string local, mpi;
  ASSERT_EQ(test::run_command(bin + cfg + "/local", &local), 0) << local;
  ASSERT_EQ(test::run_command(mpirun(dir.path(), 2) + bin + cfg + "/mpi --runner mpi", &mpi), 0) << mpi;
  EXPECT_NE(mpi.find("spread over 2 MPI ranks"), std::string::npos) << mpi;
  const auto a = test::read_csv_rows(dir.path() + "/local/leaderboard.csv"), b = test::read_csv_rows(dir.path() + "/mpi/leaderboard.csv");
  ASSERT_EQ(a.size(), 4u);
  ASSERT_EQ(b.size(), 4u);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].at("name"), b[i].at("name"));
    EXPECT_EQ(b[i].at("status"), "trained");
    EXPECT_EQ(a[i].at("params"), b[i].at("params"));
    // Each point trains in one process on one thread either way: the same computation on the
    // same binary and path (as --jobs 2 against --jobs 1 in test_sweep.cpp), the same bits.
    EXPECT_EQ(a[i].at("val_mae_mean"), b[i].at("val_mae_mean")) << a[i].at("name");
    EXPECT_EQ(a[i].at("val_mae_std"), b[i].at("val_mae_std")) << a[i].at("name");
  }
  // Resume and skip work as locally: a rerun skips every point.
  ASSERT_EQ(test::run_command(mpirun(dir.path(), 2) + bin + cfg + "/mpi --runner mpi", &mpi), 0) << mpi;
  EXPECT_EQ(count(mpi, ": skipped: "), 4u) << mpi;
  EXPECT_EQ(test::read_csv_rows(dir.path() + "/mpi/leaderboard.csv").at(0).at("status"), "skipped");
}

TEST(MpiSweep, RunnerIsATypedOption) {
  std::string out;
  EXPECT_EQ(test::run_command(test::posemend_binary() + " sweep --config x.json --runner slurm", &out), 2);
  EXPECT_NE(out.find("unknown runner 'slurm', expected local or mpi"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(test::posemend_binary() + " train --data d.h5 --out o --runner mpi2", &out), 2);
  EXPECT_NE(out.find("unknown runner 'mpi2', expected local or mpi"), std::string::npos) << out;
  if (!mpi_built_in()) {
    EXPECT_EQ(test::run_command(test::posemend_binary() + " train --data d.h5 --out o --runner mpi", &out), 1);
    EXPECT_NE(out.find("this posemend was built without MPI"), std::string::npos) << out;
  }
}

// The tolerance. The 2 ranks compute each batch gradient as g0 + g1 (each slice's mean gradient
// weighted by its share, one rounding more, and the batch's sum in another grouping); one process
// as one sum. Per entry the two differ by at most ~n u sum_k |g_k| (n <= 32 rows, u = 6e-8): a
// relative 2e-6 of the entry's absolute sum, so tiny where the rows agree, but unbounded relative
// to the entry itself where they cancel. Adam then divides by sqrt(v) + eps, which turns a
// relative gradient error into the same relative error of the step (<= lr = 1e-3), and for the
// cancelling entries near zero into a larger one: no useful a-priori bound on the weights holds,
// so the tolerance is measured and guarded. Measured on this run (x86-64 AVX-512, 34 steps): the
// largest weight difference 5.8e-6 of weights up to 0.63, 82% of the weights bit-identical. The
// test allows 5e-5 (~10x that) and requires runs that see other rows per step (a split that drops
// or repeats rows) to differ by over 100x the tolerance (a batch of 16: 2.7e-2).
constexpr double kWeightTolerance = 5e-5;

TEST(MpiTrain, TwoRanksGiveTheWeightsOfOneProcessWithTheSameGlobalBatch) {
  POSEMEND_SKIP_WITHOUT_MPI();
  const test::TempDir dir("mpi-train");
  const std::string data = dir.path() + "/prepared.h5";
  test::write_synthetic_prepared(data, 12, 30);
  std::ofstream(dir.path() + "/tiny.json") << kTinyTrain;
  const std::string bin = test::posemend_binary(), cfg = " train --quiet --config " + dir.path() + "/tiny.json --data " + data + " --out " + dir.path();
  std::string one, two, other;
  ASSERT_EQ(test::run_command(bin + cfg + "/one", &one), 0) << one;
  ASSERT_EQ(test::run_command(mpirun(dir.path(), 2) + bin + cfg + "/two --runner mpi", &two), 0) << two;
  EXPECT_NE(read_text_file(dir.path() + "/two/train.log").find("data-parallel on 2 MPI ranks"), std::string::npos);
  // Rank 0 alone writes: one log (its lines once), one model, no checkpoint left.
  EXPECT_EQ(count(read_text_file(dir.path() + "/two/train.log"), "final model: retraining"), 1u);
  EXPECT_FALSE(fs::exists(dir.path() + "/two/checkpoint.h5"));
  const Difference same = difference(dir.path() + "/one/model.h5", dir.path() + "/two/model.h5");
  EXPECT_LE(same.max_abs, kWeightTolerance) << "largest weight " << same.max_weight;
  std::printf("2 ranks vs 1 process: largest weight difference %.3g (largest weight %.3g)\n", same.max_abs, same.max_weight);
  // A wrong split (slices that overlap or miss rows) trains on other rows per step. A global
  // batch of 16 (what one rank would take alone) and the same batch of 32 seen as 2 slices of the
  // first half are both such a change: the weights move far outside the tolerance.
  ASSERT_EQ(test::run_command(bin + cfg + "/other --set /batch_size=16", &other), 0) << other;
  const Difference wrong = difference(dir.path() + "/one/model.h5", dir.path() + "/other/model.h5");
  EXPECT_GT(wrong.max_abs, 100 * kWeightTolerance);
  std::printf("batch 16 vs 32: largest weight difference %.3g\n", wrong.max_abs);
  // The summary is printed once (by rank 0), and every log line once.
  EXPECT_EQ(count(two, "validation MAE  "), 1u) << two;
  EXPECT_EQ(count(two, "cross-validation: validation MAE"), 1u) << two;
}

TEST(MpiTrain, AnErrorOnEveryRankEndsTheJobWithItsMessage) {
  POSEMEND_SKIP_WITHOUT_MPI();
  const test::TempDir dir("mpi-train-error");
  std::ofstream(dir.path() + "/tiny.json") << kTinyTrain;
  std::string out;
  const int status = test::run_command(mpirun(dir.path(), 2) + test::posemend_binary() + " train --quiet --config " + dir.path() + "/tiny.json --data " +
                                           dir.path() + "/missing.h5 --out " + dir.path() + "/o --runner mpi",
                                       &out);
  EXPECT_NE(status, 0) << out;
  EXPECT_NE(out.find("missing.h5"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir.path() + "/o/config.json"));
}

#undef POSEMEND_SKIP_WITHOUT_MPI

}  // namespace test_mpi
