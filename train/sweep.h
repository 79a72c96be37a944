// `posemend sweep`: many trainings of one base config, each with a few keys overridden, and a
// leaderboard of them.
//
// The sweep config (JSON; unknown keys are errors naming their JSON path):
//   base             a train config object (posemend train --print-config), or
//   base_file        a train config file, relative to the sweep file's folder; neither: defaults
//   data, out        the prepared file and the output folder (both relative to the working
//                    directory; the CLI's --data and --out override them)
//   folds            cross_validation.folds of every point (0: keep the base's)
//   jobs             points trained at once (the CLI's --jobs overrides it); 1 trains in this
//                    process, more start `posemend train` processes
//   threads          threads of the whole sweep (0: every core); each point gets threads / jobs
//                    (at least 1) unless its own config sets `threads`
//   inference_calls  forward passes timed per point for the single-pose inference time
//   grid             {"/json/pointer": [values...], ...}: the cartesian product of the arrays
//   points           [{"/json/pointer": value, ...}, ...]: explicit points
// Exactly one of grid and points, of at most kMaxSweepPoints points (a grid's product is checked
// before anything is expanded). A pointer must name a key (or a section) of the train config;
// every point's config is resolved with TrainConfig::from_json, so a bad value is reported at
// the grid value or point that holds it: `sweep.json: error: /grid/~1model~1width/1:
// /model/width: expected an integer in [1, 65536], got -3` (pointers as keys are escaped per
// RFC 6901: `/` is `~1`, `~` is `~0`).
//
// Output folder:
//   NAME/            one per point (`posemend train` outputs + config.json + sweep.out when
//                    trained by a child process). NAME comes from the overrides in key order,
//                    `blocks=2_width=512` (the last pointer token; the whole pointer with `.` when
//                    two pointers end alike); a point without overrides is `base`.
//   leaderboard.csv, leaderboard.md   points sorted by mean validation MAE: std over folds,
//                    parameters, training seconds (sum of the epochs' seconds in metrics.csv),
//                    median single-pose inference time (nn::forward, batch 1, one thread)
//   mae_vs_params.svg   validation MAE (error bars: std over folds) against parameters (log)
// All written atomically. On a rerun a point whose folder holds a finished run (cv.json +
// model.h5, no checkpoint) of the same resolved config (the thread count aside) and data is
// skipped; an unfinished one (checkpoint.h5) is resumed with the thread count it started with.
#pragma once

#include <string>
#include <vector>

#include "core/json_config.h"
#include "nn/model.h"
#include "train/mpi_comm.h"
#include "train/trainer.h"

namespace posemend {

// The most points a sweep may have: 10,000 trainings are weeks of this machine; a larger grid
// is a mistake (a product that grew by one more key), refused before planning.
inline constexpr std::size_t kMaxSweepPoints = 10000;

struct SweepPoint {
  std::string name;                 // stable, filesystem-safe, unique in the sweep
  std::string where;                // the point's JSON path in the sweep config: /grid or /points/3
  nlohmann::json overrides;         // object: JSON pointer -> value
  nlohmann::json train_json;        // base + folds + overrides, before resolution
  TrainConfig config;               // train_json resolved (validated)
};

struct SweepConfig {
  std::string file;                 // the sweep config's name in errors
  std::string base_file;            // "" when the base is inline (or defaults)
  std::string data, out;
  int folds = 0;
  int jobs = 1;
  int threads = 0;
  long inference_calls = 2000;
  std::vector<std::string> pointers;  // every overridden pointer, sorted (grid keys or the points' union)
  std::vector<SweepPoint> points;     // grid: the product with the first key varying slowest

  // `j` null: every default and no points (for --print-config). Throws InputError naming the
  // file and the JSON path.
  static SweepConfig from_json(const nlohmann::json* j, const std::string& file, ConfigReference* reference = nullptr);
};

// What happened to a point in this run and what it achieved (finished points only).
struct SweepResult {
  std::string name, dir;
  nlohmann::json overrides;
  std::string status;               // trained | resumed | skipped | failed | interrupted
  std::string message;              // why it failed
  bool finished = false;            // has cv.json + model.h5 of this config
  double val_mae_mean = 0, val_mae_std = 0;
  int folds = 0;
  long params = 0;
  double train_seconds = 0;         // sum of the epochs' seconds (metrics.csv)
  double infer_us = 0;              // median of nn::forward at batch 1 on one thread, microseconds
  int threads = 0;                  // training threads of the point
};

struct SweepOptions {
  std::string executable = "/proc/self/exe";  // the posemend binary started for jobs > 1
  bool progress = true;                       // progress bars of in-process training (a tty only)
  // When requested, no new point starts, the running ones checkpoint and stop (in-process
  // training through the token, children by SIGINT), and the leaderboard of the finished
  // points is still written.
  StopToken stop;
  // sweep --runner mpi (every rank calls run_sweep with the same config): the points to train
  // spread over the ranks (the k-th on rank k % N, each trained in that rank's process; jobs is
  // not used), rank 0 gathers how each went and writes the leaderboard. Null: this process alone.
  const MpiComm* comm = nullptr;
};

struct SweepSummary {
  std::vector<SweepResult> results;  // leaderboard order: finished by mean MAE, then the others
  bool interrupted = false;
  int failed = 0;
};

// Runs (or resumes) the sweep into config.out and writes the leaderboard and the plot: plans the
// points (skip, resume or train), runs them (in this process, in child processes or over MPI
// ranks) and writes the leaderboard. A failed point is reported and the sweep continues. Throws InputError when the data cannot be read.
SweepSummary run_sweep(const SweepConfig& config, const SweepOptions& options = {});

// The median wall time of `calls` calls of nn::forward at batch 1 on one thread, in seconds.
double median_single_pose_seconds(const nn::Model& model, long calls);

// The plot and the tables of finished results (in the given order), as text.
std::string leaderboard_csv(const std::vector<SweepResult>& results, const std::vector<std::string>& pointers);
std::string leaderboard_markdown(const std::vector<SweepResult>& results, const SweepConfig& config);
std::string mae_vs_params_svg(const std::vector<SweepResult>& results);

}  // namespace posemend
