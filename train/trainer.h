// `posemend train`: a model from a JSON config on the prepared CMU file, with k-fold
// cross-validation over the training split, early stopping, per-epoch atomic checkpoints and
// resume, and a final model (retrained on the whole training split, or the best fold's).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/json_config.h"
#include "infer/formulation.h"
#include "infer/model_file.h"
#include "nn/cpu_features.h"
#include "nn/loss.h"
#include "nn/model.h"
#include "nn/optim.h"
#include "nn/precision.h"
#include "train/dataset.h"
#include "train/mpi_comm.h"
#include "train/stop.h"

namespace posemend {

// "precision": the products of the training steps (nn/precision.h). bf16: the dense layers'
// forward and backward products take bf16 inputs with fp32 accumulation (AVX512-BF16 CPUs);
// master weights, Adam state, elementwise work, validation and the saved model stay fp32.
inline constexpr EnumNames<nn::Precision, 2> kPrecisionNames{"precision", {"fp32", "bf16"}};

// The train config's closed sets, each with its one spelling (the JSON's, in errors and logs).
enum class OptimizerKind { kAdam, kSgd };
inline constexpr EnumNames<OptimizerKind, 2> kOptimizerNames{"optimiser", {"adam", "sgd"}};
enum class ScheduleKind { kConstant, kStep, kCosine, kPlateau };
inline constexpr EnumNames<ScheduleKind, 4> kScheduleNames{"schedule", {"constant", "step", "cosine", "plateau"}};
// nn::LossKind's values in its order (nn/ sees no EnumNames).
inline constexpr EnumNames<nn::LossKind, 3> kLossNames{"loss", {"mae", "mse", "huber"}};
// data.input: the input variant trained against the clean target. kMix: a random paper variant
// (occlusions, displacements, both) per row and epoch; kMixSensor: those and the sensor variant.
enum class TrainInput { kOcclusions, kDisplacements, kBoth, kMix, kSensor, kMixSensor };
inline constexpr EnumNames<TrainInput, 6> kTrainInputNames{
    "input", {"occlusions", "displacements", "both", "mix", "sensor", "mix-sensor"}};
// cross_validation.group: what a fold keeps together (kFrame: single rows, the paper's).
enum class FoldGroup { kTrial, kSubject, kFrame };
inline constexpr EnumNames<FoldGroup, 3> kFoldGroupNames{"fold group", {"trial", "subject", "frame"}};
// cross_validation.final: the final model retrained on the whole training split, or the best fold's.
enum class FinalModel { kRetrain, kBestFold };
inline constexpr EnumNames<FinalModel, 2> kFinalModelNames{"final model", {"retrain", "best-fold"}};

struct TrainConfig {
  nn::ModelSpec model;                   // inputs and outputs: the formulation's
  Formulation formulation;               // plain (the paper's) or residual, and the window
  OptimizerKind optimizer = OptimizerKind::kAdam;
  float lr = 1e-3f;
  nn::AdamConfig adam;
  nn::SgdConfig sgd;
  ScheduleKind schedule = ScheduleKind::kConstant;
  int step_epochs = 10;
  float gamma = 0.5f, min_lr = 1e-6f, plateau_factor = 0.5f;
  int plateau_patience = 5;
  nn::LossSpec loss;
  std::vector<double> joint_weights;     // empty or 16 (one per feature joint)
  int batch_size = 256;
  int epochs = 100;
  int patience = 10;                     // early stopping; 0 = off
  double min_delta = 0.0;
  std::uint64_t seed = 1;
  int threads = 0;                       // 0 = all cores
  TrainInput input = TrainInput::kBoth;
  std::optional<DataSplit> split;        // none: the data file's default
  int folds = 10;
  FoldGroup group = FoldGroup::kTrial;
  FinalModel final_model = FinalModel::kRetrain;
  double explode_factor = 100.0;         // stop when a loss exceeds this x the first epoch's
  nn::Precision precision = nn::Precision::fp32;  // of the training steps' products
  nlohmann::json resolved;
  std::string file;                      // the config's name in errors (from_json's `file`)

  static TrainConfig from_json(const nlohmann::json* j, const std::string& file, ConfigReference* reference = nullptr);
};

struct FoldResult {
  int fold = 0;
  long train_rows = 0, val_rows = 0;
  int best_epoch = 0;
  double best_val_mae = 0;
  double seconds = 0;
};

struct TrainSummary {
  std::vector<FoldResult> folds;
  double cv_mean = 0, cv_std = 0;
  int final_epochs = 0;
  std::string model_path;
  bool interrupted = false;
  double seconds = 0;
};

// Throws InputError naming c.file and /precision when a CPU with `features` on path `isa` cannot
// run c.precision (bf16 without AVX512-BF16, or with POSEMEND_ISA below avx512): a bf16 request
// is never run in fp32 behind the user's back. train_model checks this machine before writing.
void check_precision(const TrainConfig& c, const nn::CpuFeatures& features, nn::Isa isa);

// Trains into `out_dir` (created if needed): model.h5, metrics.csv, cv.json, config.json,
// train.log, checkpoint.h5 (removed when done). With `resume`, continues from checkpoint.h5.
// Throws InputError for bad data and std::runtime_error when the loss turns NaN or explodes
// (the last good checkpoint is kept).
// When `stop` is requested the trainer saves a checkpoint after the batch it is in and returns
// with `interrupted`.
// With `comm` (train --runner mpi; every rank calls this with the same arguments; out_dir and the
// data on a file system every rank sees): data-parallel training. Every global batch of
// batch_size rows is split into one contiguous slice per rank; the slices' gradients, each
// weighted by its share of the batch, are summed in rank order (not by MPI_Allreduce, whose order
// is unspecified) and every rank takes the same optimiser step, so the weights are the same bits
// on every rank and equal to one process's up to float summation order. Every rank validates on
// the whole validation set. Only rank 0 writes (the folder, checkpoints, log, model); the other
// ranks' summaries hold the folds and the MAE but no model path.
TrainSummary train_model(const TrainConfig& config, const std::string& data_path, const std::string& out_dir, bool resume,
                         bool progress, const StopToken& stop = {}, const MpiComm* comm = nullptr);

// The network input training gives row `row` of `d` in `epoch` (c.formulation.inputs() floats):
// the formulation's window over the row's own sequence, in the variant the row draws that epoch.
void training_input(const TrainConfig& c, const TrainingData& d, std::int64_t row, int epoch, float* out);

// The `state` attribute of a checkpoint (JSON text) decoded and checked as --resume does, against
// a fixed run (`config_dump`; 3 folds of 1,000 training rows, 10 epochs, batches of 32; see the
// definition); throws InputError naming `file` when --resume would refuse it. For the fuzz target
// tests/fuzz/fuzz_checkpoint.cpp.
void check_checkpoint_state(const std::string& state_json, const std::string& file, const std::string& config_dump);

}  // namespace posemend
