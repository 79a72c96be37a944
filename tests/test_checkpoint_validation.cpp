// Resume from a damaged run folder: every field of the checkpoint's state is checked (type,
// range, consistency with the config and the data) with the file and the JSON path in the error,
// before anything uses it, and the damaged checkpoint is left as it was. Before these checks a
// missing key was a null reference, a short /params an out-of-bounds read in the first layer, and
// a fold of 99 a cv.json with the wrong number of folds.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>

#include "core/error.h"
#include "core/h5.h"
#include "core/json_config.h"
#include "core/text.h"
#include "support/synthetic_prepared.h"
#include "support/test_support.h"
#include "train/prepare.h"
#include "train/trainer.h"

namespace test_checkpoint_validation {

using namespace posemend;
namespace fs = std::filesystem;

namespace {

TrainConfig tiny_config() {
  const nlohmann::json j = nlohmann::json::parse(R"({"model": {"width": 16}, "epochs": 3, "batch_size": 32, "threads": 1,
      "cross_validation": {"folds": 2}, "early_stopping": {"patience": 0}})");
  return TrainConfig::from_json(&j, "tiny.json");
}

// The checkpoint's parts, to rewrite it with one part changed.
struct Checkpoint {
  nlohmann::json state;
  std::vector<float> params, best_params, m, v;

  static Checkpoint read(const std::string& path) {
    const h5::File f = h5::File::open_read(path);
    Checkpoint c;
    c.state = parse_json_text(f.string_attribute("/", "state"), path);
    c.params = f.read_float("/params");
    c.best_params = f.read_float("/best_params");
    c.m = f.read_float("/m");
    c.v = f.read_float("/v");
    return c;
  }
  void write(const std::string& path) const {
    h5::File f = h5::File::create(path);
    f.set_attribute("/", "format", std::string("posemend-checkpoint"));
    f.set_attribute("/", "state", state.dump());
    for (const auto& [name, x] : {std::pair{"/params", &params}, {"/best_params", &best_params}, {"/m", &m}, {"/v", &v}})
      f.write(name, *x, {static_cast<hsize_t>(x->size())});
  }
};

class DamagedCheckpoint : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::temp_dir("checkpoint_validation");
    data_ = dir_ + "/synthetic.h5";
    test::write_synthetic_prepared(data_);
    // 360 training rows in 9 trials, folds of 200 and 160 validation rows in batches of 32: fold 1
    // takes 15 batches, fold 2 7 an epoch, so the stop lands in fold 2's second epoch (one fold
    // done, one epoch of fold 2 done).
    ASSERT_TRUE(train_model(tiny_config(), data_, dir_ + "/cut", false, false, posemend::test::stop_after_batches(25)).interrupted);
    good_ = Checkpoint::read(dir_ + "/cut/checkpoint.h5");
    ASSERT_EQ(good_.state.at("fold"), 1);
    ASSERT_EQ(good_.state.at("epoch"), 1);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Resumes from the good checkpoint changed by `damage` in a fresh run folder; returns the error
  // with the checkpoint's path as CKPT (empty when the run went through) and checks that nothing was written over the checkpoint.
  std::string resume_error(const std::function<void(Checkpoint&)>& damage) {
    const std::string run = dir_ + "/run" + std::to_string(++runs_);
    fs::create_directories(run);
    Checkpoint c = good_;
    damage(c);
    c.write(run + "/checkpoint.h5");
    const std::string before = file_hash(run + "/checkpoint.h5");
    std::string error;
    try {
      train_model(tiny_config(), data_, run, true, false);
    } catch (const InputError& e) {
      error = e.what();
    }
    if (!error.empty()) {
      EXPECT_EQ(file_hash(run + "/checkpoint.h5"), before) << "a damaged checkpoint is never overwritten";
      EXPECT_FALSE(fs::exists(run + "/cv.json"));
      EXPECT_FALSE(fs::exists(run + "/model.h5"));
    }
    // The checkpoint's path as CKPT, to pin the rest of the text.
    const std::string path = run + "/checkpoint.h5";
    if (error.rfind(path, 0) == 0) error = "CKPT" + error.substr(path.size());
    return error;
  }

  std::string dir_, data_;
  Checkpoint good_;
  int runs_ = 0;
};

}  // namespace

TEST_F(DamagedCheckpoint, TheRewrittenGoodCheckpointResumes) {
  // The rewrite itself keeps a checkpoint valid: the errors below come from the damage alone.
  EXPECT_EQ(resume_error([](Checkpoint&) {}), "");
  const nlohmann::json cv = read_json_file(dir_ + "/run1/cv.json");
  EXPECT_EQ(cv.at("folds").size(), 2u);
}

TEST_F(DamagedCheckpoint, MissingKeysAreNamed) {
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state.erase("config"); }),
            "CKPT (state): error: /config: missing (the checkpoint is damaged: remove it to start afresh)");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state.erase("stage"); }),
            "CKPT (state): error: /stage: missing (the checkpoint is damaged: remove it to start afresh)");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state.erase("steps"); }),
            "CKPT (state): error: /steps: missing (the checkpoint is damaged: remove it to start afresh)");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state = nlohmann::json::array(); }), "CKPT (state): error: /: expected an object, got []");
}

TEST_F(DamagedCheckpoint, WrongTypesAreNamed) {
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["metrics"] = "many"; }),
            "CKPT (state): error: /metrics: expected an array of 1 epochs (one per epoch done), got \"many\"");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["metrics"][0] = 3; }),
            "CKPT (state): error: /metrics/0: expected an array of 5 values, got 3");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["metrics"][0][1] = "x"; }),
            "CKPT (state): error: /metrics/0/1: expected a finite number >= 0, got \"x\"");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["config"] = 7; }), "CKPT (state): error: /config: expected a string, got 7");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["stage"] = "warmup"; }),
            "CKPT (state): error: /stage: expected \"fold\" or \"final\", got \"warmup\"");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["epoch"] = 1.5; }),
            "CKPT (state): error: /epoch: expected an integer in [0, 3], got 1.5");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["surprise"] = 1; }),
            "CKPT (state): error: /surprise: unknown key (the checkpoint is damaged or from another version)");
}

TEST_F(DamagedCheckpoint, OutOfRangeAndInconsistentValuesAreRefused) {
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["fold"] = 99; }), "CKPT (state): error: /fold: expected an integer in [0, 1], got 99");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["fold"] = -1; }), "CKPT (state): error: /fold: expected an integer in [0, 1], got -1");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["epoch"] = -5; }), "CKPT (state): error: /epoch: expected an integer in [0, 3], got -5");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["epoch"] = 18446744073709551615ull; }),
            "CKPT (state): error: /epoch: expected an integer in [0, 3], got 18446744073709551615");
  // folds_done must hold exactly the folds before `fold`.
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["folds_done"].push_back(c.state["folds_done"][0]); }),
            "CKPT (state): error: /folds_done: expected an array of 1 fold results (one per finished fold), got 2 entries");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["folds_done"][0][0] = 4; }),
            "CKPT (state): error: /folds_done/0/0: expected an integer in [0, 0], got 4");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["folds_done"][0][3] = 50; }),
            "CKPT (state): error: /folds_done/0/3: expected an integer in [1, 3], got 50");
  // The metrics must be one per epoch done, and the optimiser steps one per batch.
  const long steps = good_.state.at("steps").get<long>();
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["epoch"] = 2; }),
            "CKPT (state): error: /steps: expected an integer in [" + std::to_string(2 * steps) + ", " + std::to_string(2 * steps) +
                "], got " + std::to_string(steps));
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["metrics"][0][0] = 2; }),
            "CKPT (state): error: /metrics/0/0: expected an integer in [1, 1], got 2");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["best_epoch"] = 3; }),
            "CKPT (state): error: /best_epoch: expected an integer in [1, 1], got 3");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.state["best_val"] = -3; }),
            "CKPT (state): error: /best_val: expected a finite number >= 0 (or -1: none), got -3");
  // The final stage needs every fold done.
  EXPECT_EQ(resume_error([](Checkpoint& c) {
              c.state["stage"] = "final";
              c.state["fold"] = 2;
            }),
            "CKPT (state): error: /folds_done: expected an array of 2 fold results (one per finished fold), got 1 entries");
}

TEST_F(DamagedCheckpoint, ShortOrNonFiniteParametersAreRefused) {
  const std::size_t p = good_.params.size();
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.params.resize(10); }),
            "CKPT: error: object '/params': 10 values, the model and its optimiser need " + std::to_string(p) +
                " (the checkpoint is damaged: remove it to start afresh)");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.best_params.pop_back(); }),
            "CKPT: error: object '/best_params': " + std::to_string(p - 1) + " values, the model and its optimiser need " +
                std::to_string(p) + " (the checkpoint is damaged: remove it to start afresh)");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.m.clear(); }),
            "CKPT: error: object '/m': 0 values, the model and its optimiser need " + std::to_string(p) +
                " (the checkpoint is damaged: remove it to start afresh)");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.params[7] = std::nanf(""); }), "CKPT: error: object '/params': value 7 is nan, expected a finite number");
  EXPECT_EQ(resume_error([](Checkpoint& c) { c.v[3] = -1.0f; }), "CKPT: error: object '/v': value 3 is -1, expected a finite number >= 0");
}

TEST_F(DamagedCheckpoint, ATruncatedFileIsALocatedErrorAndIsKept) {
  const std::string run = dir_ + "/truncated";
  fs::create_directories(run);
  const std::string text = read_text_file(dir_ + "/cut/checkpoint.h5");
  write_file_atomically(run + "/checkpoint.h5", text.substr(0, text.size() / 2));
  try {
    train_model(tiny_config(), data_, run, true, false);
    FAIL() << "resumed from half a checkpoint";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(run + "/checkpoint.h5: error: ", 0), 0u) << e.what();
  }
  EXPECT_EQ(read_text_file(run + "/checkpoint.h5").size(), text.size() / 2);
  EXPECT_FALSE(fs::exists(run + "/model.h5"));
}

}  // namespace test_checkpoint_validation
