// posemend sweep: many trainings of one base config and their leaderboard (train/sweep.h).
#include <cstdio>

#include "cli/commands.h"
#include "cli/config_option.h"
#include "cli/runner_option.h"
#include "cli/stop_signals.h"
#include "mocap/limits.h"
#include "train/sweep.h"

namespace posemend::cli {

namespace {
constexpr const char* kSweepHelp =
    "usage: posemend sweep --config configs/sweep.json [--data cmu.h5] [--out runs/sweep] [--jobs N]\n"
    "       posemend sweep --print-config\n"
    "\n"
    "Trains every point of a sweep: a base train config (base, or base_file) with some keys\n"
    "overridden, either as the cartesian product of a grid {\"/model/width\": [256, 512], ...} or as a\n"
    "list of points [{\"/model/width\": 256}, ...]; keys are JSON pointers into the train config.\n"
    "Each point trains into OUT/NAME (NAME from its overrides, e.g. blocks=2_width=512) with k-fold\n"
    "cross-validation; then OUT/leaderboard.csv, OUT/leaderboard.md (sorted by mean validation MAE,\n"
    "with its std, parameters, training time and single-pose inference time) and\n"
    "OUT/mae_vs_params.svg are written. A rerun skips the finished points of the same config and\n"
    "data and resumes the unfinished ones. A failed point is reported and the sweep goes on (exit\n"
    "status 1 at the end); Ctrl-C or SIGTERM checkpoints the running points (exit status 130).\n"
    "\n"
    "options:\n"
    "  --config FILE     sweep config (unknown keys are errors; see --print-config)\n"
    "  --data FILE       prepared HDF5 file (overrides the config's data)\n"
    "  --out DIR         output folder (overrides the config's out)\n"
    "  --jobs N          points trained at once, each in its own posemend train process\n"
    "                    (1: one after another in this process); the threads are divided\n"
    "  --threads N       threads of the whole sweep (overrides the config's threads; 0: every core;\n"
    "                    per MPI rank with --runner mpi)\n"
    "  --runner R        local (the default: this process, or --jobs child processes) or mpi:\n"
    "                    mpirun -np N posemend sweep --config S --runner mpi spreads the points over\n"
    "                    the ranks (each trains its own in-process; rank 0 writes the leaderboard)\n"
    "  --dry-run         list the points and their folders, train nothing\n"
    "  --print-config    print every key with its default and description, and exit\n"
    "  --quiet           no progress bars\n";

}  // namespace

int run_sweep(int argc, char** argv) {
  const Args a(argc, argv, {"--config", "--data", "--out", "--jobs", "--threads", "--runner"}, {"--dry-run", "--print-config", "--quiet"});
  if (a.help()) {
    std::fputs(kSweepHelp, stdout);
    return 0;
  }
  if (a.has("--print-config")) return print_reference_config<SweepConfig>();
  if (!a.positional().empty()) throw UsageError("unexpected argument '" + a.positional().front() + "'");
  const Runner runner = runner_option(a);
  if (runner == Runner::mpi && a.has("--jobs"))
    throw UsageError("--jobs is the local runner's; with --runner mpi the ranks are the jobs (mpirun -np N)");
  const std::string file = a.required("--config");
  // The options' ranges are checked before the config is read.
  const long jobs = a.get_int("--jobs", 1, 1, limits::kMaxJobs);
  const long threads = a.get_int("--threads", 0, 0, limits::kMaxThreads);
  const nlohmann::json j = read_json_file(file);
  SweepConfig config = SweepConfig::from_json(&j, file);
  if (a.has("--data")) config.data = a.get("--data");
  if (a.has("--out")) config.out = a.get("--out");
  if (a.has("--jobs")) config.jobs = static_cast<int>(jobs);
  if (a.has("--threads")) config.threads = static_cast<int>(threads);
  if (a.has("--dry-run")) {
    std::printf("%zu points:\n", config.points.size());
    for (const auto& p : config.points) std::printf("  %s/%s  %s\n", config.out.c_str(), p.name.c_str(), p.overrides.dump().c_str());
    return 0;
  }
  const StopSignals signals;  // read by the sweep (and its in-process training)
  SweepOptions options;
  options.stop = signals.token();
  options.progress = !a.has("--quiet");
  SweepSummary s;
  if (runner == Runner::mpi) {
    const MpiComm comm;
    options.comm = &comm;
    s = run_on_every_rank(comm, "sweep", [&] { return run_sweep(config, options); });
    if (comm.rank() != 0) return s.interrupted ? 130 : s.failed > 0 ? 1 : 0;  // rank 0 reports
  } else {
    s = run_sweep(config, options);
  }
  if (s.interrupted) return 130;
  if (s.failed > 0) {
    std::fprintf(stderr, "posemend sweep: %d of %zu points failed (see above and %s/leaderboard.md)\n", s.failed, s.results.size(), config.out.c_str());
    return 1;
  }
  return 0;
}

}  // namespace posemend::cli
