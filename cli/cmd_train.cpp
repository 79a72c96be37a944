// posemend train: a model from a JSON config on the prepared file (train/trainer.h).
#include <cstdio>
#include <filesystem>

#include "cli/commands.h"
#include "cli/config_option.h"
#include "cli/runner_option.h"
#include "cli/stop_signals.h"
#include "core/error.h"
#include "core/json_config.h"
#include "mocap/limits.h"
#include "train/trainer.h"

namespace posemend::cli {

namespace {
constexpr const char* kTrainHelp =
    "usage: posemend train --config configs/X.json --data cmu.h5 --out runs/NAME [--resume | --force]\n"
    "       posemend train --print-config\n"
    "\n"
    "Trains the denoiser on the prepared file (posemend prepare) with k-fold cross-validation over\n"
    "the training split, then writes the final model. Output folder: model.h5, metrics.csv, cv.json,\n"
    "config.json (resolved), train.log; checkpoint.h5 while running (every epoch, atomically).\n"
    "Ctrl-C (or SIGTERM) saves a checkpoint and exits; --resume continues. A loss that turns NaN or explodes\n"
    "stops the run with a message and keeps the last good checkpoint.\n"
    "\n"
    "options:\n"
    "  --config FILE     JSON config (unknown keys are errors; see --print-config)\n"
    "  --data FILE       prepared HDF5 file\n"
    "  --out DIR         output folder\n"
    "  --resume          continue from DIR/checkpoint.h5\n"
    "  --force           train again over a finished run in DIR (its files are replaced)\n"
    "  --threads N       override the config's thread count (per MPI rank with --runner mpi)\n"
    "  --runner R        local (this process; the default) or mpi: data-parallel over MPI ranks,\n"
    "                    mpirun -np N posemend train ... --runner mpi: each rank takes a slice of every\n"
    "                    batch, the gradients are summed in rank order, rank 0 writes the folder\n"
    "  --set PTR=VALUE   override one key by its JSON pointer, e.g. --set /data/input=occlusions\n"
    "                    --set /model/width=512 (VALUE is read as JSON, else as a string); repeatable\n"
    "  --print-config    print every key with its default and description, and exit\n"
    "  --quiet           no progress bar\n";

}  // namespace

int run_train(int argc, char** argv) {
  const Args a(argc, argv, {"--config", "--data", "--out", "--threads", "--runner"}, {"--resume", "--force", "--print-config", "--quiet"}, {"--set"});
  if (a.help()) {
    std::fputs(kTrainHelp, stdout);
    return 0;
  }
  if (a.has("--print-config")) return print_reference_config<TrainConfig>();
  const Runner runner = runner_option(a);
  const std::string data = a.required("--data");
  const std::string out = a.required("--out");
  if (a.has("--resume") && a.has("--force")) throw UsageError("--resume continues a run and --force replaces one: give one of them");
  // A finished run is the user's result: training again over it takes --force.
  if (!a.has("--resume") && !a.has("--force") && std::filesystem::exists(out + "/model.h5"))
    throw InputError({out + "/model.h5", 0, 0}, "a finished run is here: give --force to train again over it, or another --out");
  const long threads = a.get_int("--threads", 0, 0, limits::kMaxThreads);  // checked before the config is read
  ConfigArg cfg = read_config_option(a);
  // --threads and --set edit the config as an object: anything else is the config's error.
  if (cfg.json && !cfg.json->is_object())
    throw InputError({cfg.file, 0, 0}, "/: expected an object (a train config), got " + printable(cfg.json->dump(), 80));
  if (a.has("--threads")) {
    if (!cfg.json) cfg.json = nlohmann::json::object();
    (*cfg.json)["threads"] = threads;
  }
  for (const std::string& kv : a.values("--set")) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || kv.empty() || kv[0] != '/') throw UsageError("--set " + kv + ": expected /json/pointer=value");
    // A value that is not JSON is taken as a string (--set /split=subject).
    nlohmann::json value;
    try {
      value = parse_json_text(kv.substr(eq + 1), "--set " + kv.substr(0, eq));
    } catch (const InputError&) {
      value = kv.substr(eq + 1);
    }
    if (!cfg.json) cfg.json = nlohmann::json::object();
    try {
      (*cfg.json)[nlohmann::json::json_pointer(kv.substr(0, eq))] = value;
    } catch (const nlohmann::json::exception& e) {
      throw UsageError("--set " + kv + ": " + e.what());
    }
  }
  const TrainConfig config = TrainConfig::from_json(cfg.get(), cfg.file);
  const StopSignals signals;  // read by the trainer
  TrainSummary s;
  if (runner == Runner::mpi) {
    const MpiComm comm;
    s = run_on_every_rank(comm, "train", [&] {
      return train_model(config, data, out, a.has("--resume"), !a.has("--quiet"), signals.token(), &comm);
    });
    if (comm.rank() != 0) return s.interrupted ? 130 : 0;  // rank 0 reports
  } else {
    s = train_model(config, data, out, a.has("--resume"), !a.has("--quiet"), signals.token());
  }
  if (s.interrupted) return 130;
  std::printf("validation MAE  %.5f +- %.5f (%zu folds)\nmodel           %s\n", s.cv_mean, s.cv_std, s.folds.size(), s.model_path.c_str());
  return 0;
}

}  // namespace posemend::cli
