#include "train/trainer.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdarg>
#include <cstring>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <set>
#include <sstream>

#include "core/h5.h"
#include "core/json_config.h"
#include "core/error.h"
#include "mocap/limits.h"
#include "mocap/kinect17.h"
#include "mocap/noise.h"
#include "mocap/pose_csv.h"
#include "core/text.h"
#include "nn/threads.h"
#include "nn/train_step.h"
#include "train/folds.h"

namespace posemend {


namespace {
// A float default as the short decimal it was written as (0.001, not 0.0010000000474974513).
double dflt(float f) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.7g", static_cast<double>(f));
  return std::strtod(buf, nullptr);
}
}  // namespace

TrainConfig TrainConfig::from_json(const nlohmann::json* j, const std::string& file, ConfigReference* reference) {
  TrainConfig c;
  ConfigReference local;
  ConfigReference* ref = reference != nullptr ? reference : &local;
  const std::size_t first_entry = ref->entries.size();
  ConfigNode root(j, file, "", ref);
  read_network_sections(root, "model", c.model, c.formulation);
  {
    ConfigNode o = root.child("optimizer");
    c.optimizer = read_enum(o, "kind", c.optimizer, kOptimizerNames, "optimiser");
    c.lr = static_cast<float>(o.number("lr", dflt(c.lr), "base learning rate", 1e-9, 10));
    c.adam.beta1 = static_cast<float>(o.number("beta1", dflt(c.adam.beta1), "Adam: first-moment decay", 0, 0.999999));
    c.adam.beta2 = static_cast<float>(o.number("beta2", dflt(c.adam.beta2), "Adam: second-moment decay", 0, 0.999999999));
    c.adam.eps = static_cast<float>(o.number("eps", dflt(c.adam.eps), "Adam: denominator epsilon", 1e-12, 1));
    const float wd = static_cast<float>(o.number("weight_decay", 0.0, "decoupled (Adam) or L2 (SGD) weight decay", 0, 1));
    c.adam.weight_decay = wd;
    c.sgd.weight_decay = wd;
    c.sgd.momentum = static_cast<float>(o.number("momentum", dflt(c.sgd.momentum), "SGD: momentum", 0, 0.9999));
    o.finish();
  }
  {
    ConfigNode s = root.child("schedule");
    c.schedule = read_enum(s, "kind", c.schedule, kScheduleNames, "learning-rate schedule");
    c.step_epochs = static_cast<int>(s.integer("step_epochs", c.step_epochs, "step: epochs between decays", 1, 100000));
    c.gamma = static_cast<float>(s.number("gamma", dflt(c.gamma), "step: decay factor", 1e-6, 1));
    c.min_lr = static_cast<float>(s.number("min_lr", dflt(c.min_lr), "cosine and plateau: lowest learning rate", 0, 10));
    c.plateau_patience = static_cast<int>(s.integer("patience", c.plateau_patience, "plateau: epochs without improvement before a decay", 0, 100000));
    c.plateau_factor = static_cast<float>(s.number("factor", dflt(c.plateau_factor), "plateau: decay factor", 1e-6, 1));
    s.finish();
  }
  {
    ConfigNode l = root.child("loss");
    c.loss.kind = read_enum(l, "kind", c.loss.kind, kLossNames, "training loss (MAE is the paper's metric)");
    c.loss.huber_delta = static_cast<float>(l.number("huber_delta", dflt(c.loss.huber_delta), "huber: threshold", 1e-9, 1e9));
    c.joint_weights = l.numbers("joint_weights", {}, "empty, or 16 per-joint weights (torso .. right_ankle) on the loss");
    if (!c.joint_weights.empty() && c.joint_weights.size() != kFeatureJointCount)
      l.fail("joint_weights", "expected 16 weights (one per non-waist joint), got " + std::to_string(c.joint_weights.size()));
    for (double w : c.joint_weights)
      if (!(w >= 0) || !std::isfinite(w)) l.fail("joint_weights", "weights must be finite and >= 0");
    l.finish();
    if (!c.joint_weights.empty()) {
      c.loss.feature_weights.resize(kFeatureCount);
      for (int i = 0; i < kFeatureCount; ++i)
        c.loss.feature_weights[i] = static_cast<float>(c.joint_weights[static_cast<std::size_t>(i / kFeaturesPerJoint)]);
    }
  }
  c.batch_size = static_cast<int>(root.integer("batch_size", c.batch_size, "mini-batch size", 1, 1 << 20));
  c.epochs = static_cast<int>(root.integer("epochs", c.epochs, "most epochs per run", 1, 1000000));
  {
    ConfigNode e = root.child("early_stopping");
    c.patience = static_cast<int>(e.integer("patience", c.patience, "epochs without a validation improvement before stopping (0: off)", 0, 1000000));
    c.min_delta = e.number("min_delta", c.min_delta, "smallest validation MAE decrease that counts as an improvement", 0, 1e9);
    e.finish();
  }
  c.seed = static_cast<std::uint64_t>(root.integer("seed", static_cast<long>(c.seed), "seed of initialisation and shuffling", 0));
  c.threads = static_cast<int>(root.integer("threads", c.threads, "threads (0: all cores); runs are bit-identical for any count on AVX-512 builds, else for a fixed count", 0, limits::kMaxThreads));
  {
    ConfigNode d = root.child("data");
    c.input = read_enum(d, "input", c.input, kTrainInputNames,
                        "training input variant against the clean target (mix: a random variant per row and epoch; sensor: the "
                       "sensor noise, a file prepared with noise.model sensor; mix-sensor: mix and the sensor noise)");
    std::vector<std::string> splits{""};  // "": the data file's default
    splits.insert(splits.end(), kDataSplitNames.names.begin(), kDataSplitNames.names.end());
    const std::string split = d.choice("split", "", splits, "train/test split (empty: the data file's default)");
    if (!split.empty()) c.split = kDataSplitNames.parse(split);
    d.finish();
  }
  {
    ConfigNode v = root.child("cross_validation");
    c.folds = static_cast<int>(v.integer("folds", c.folds, "k folds over the training split (each validates on ~1/k)", 2, 1000));
    c.group = read_enum(v, "group", c.group, kFoldGroupNames,
                        "what a fold keeps together (frame: the paper's, leaks neighbouring frames)");
    c.final_model = read_enum(v, "final", c.final_model, kFinalModelNames,
                              "final model: retrained on the whole training split for the folds' mean best epoch, or the best fold's");
    v.finish();
  }
  c.explode_factor = root.number("explode_factor", c.explode_factor, "stop when an epoch's training loss exceeds this multiple of the first's", 1, 1e12);
  c.precision = read_enum(root, "precision", c.precision, kPrecisionNames,
                          "products of the training steps: fp32, or bf16 (bf16 inputs, fp32 accumulation, AVX512-BF16 CPUs only; "
                          "weights, Adam state, validation and the model file stay fp32)");
  root.finish();
  // The resolved config: every default, overlaid with what the file says.
  nlohmann::json resolved = ref->defaults(first_entry);
  if (j != nullptr) resolved.merge_patch(*j);
  c.resolved = std::move(resolved);
  c.file = file;
  return c;
}

namespace {

// ---- output: a log that goes to stdout and train.log ----
class Log {
 public:
  // Disabled (an MPI rank other than 0): writes nothing, opens no file.
  explicit Log(const std::string& path, bool enabled = true) : enabled_(enabled) {
    if (enabled_) file_.open(path, std::ios::app);
  }
  void line(const std::string& s) {
    if (!enabled_) return;
    std::printf("%s\n", s.c_str());
    std::fflush(stdout);
    file_ << s << '\n';
    file_.flush();
  }

 private:
  bool enabled_ = true;
  std::ofstream file_;
};


std::string duration_text(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const long t = std::lround(s);
  if (t >= 3600) return strprintf("%ldh%02ldm", t / 3600, (t / 60) % 60);
  if (t >= 60) return strprintf("%ldm%02lds", t / 60, t % 60);
  return strprintf("%lds", t);
}

// ---- the schedule, rebuilt from the config and replayed from the history on resume ----
nn::LrSchedule make_schedule(const TrainConfig& c, int epochs) {
  if (c.schedule == ScheduleKind::kStep) return nn::StepLr{c.lr, c.step_epochs, c.gamma};
  if (c.schedule == ScheduleKind::kCosine) return nn::CosineLr{c.lr, c.min_lr, epochs};
  if (c.schedule == ScheduleKind::kPlateau) {
    nn::PlateauLr p;
    p.base = c.lr;
    p.patience = c.plateau_patience;
    p.factor = c.plateau_factor;
    p.min_lr = c.min_lr;
    return p;
  }
  return nn::ConstantLr{c.lr};
}

nn::Optimizer make_optimizer(const TrainConfig& c, nn::Index n) {
  if (c.optimizer == OptimizerKind::kSgd) return nn::Sgd(n, c.sgd);
  return nn::Adam(n, c.adam);
}

// ---- the state of a run, saved after every epoch ----
struct RunState {
  std::string stage;                 // "fold" or "final"
  int fold = 0;
  int epoch = 0;                     // epochs completed
  int best_epoch = 0;
  double best_val = std::numeric_limits<double>::infinity();
  int bad_epochs = 0;
  std::vector<EpochMetrics> metrics;
  nn::Vector params, best_params, m, v;
  std::int64_t steps = 0;
  std::vector<FoldResult> folds_done;
  double first_train_loss = 0;
};

void save_checkpoint(const std::string& path, const RunState& s, const std::string& config_dump) {
  const std::string tmp = temporary_path_for(path);
  try {
    h5::File f = h5::File::create(tmp);
    nlohmann::json st = {{"stage", s.stage},       {"fold", s.fold},           {"epoch", s.epoch},   {"best_epoch", s.best_epoch},
                         {"best_val", std::isfinite(s.best_val) ? s.best_val : -1.0}, {"bad_epochs", s.bad_epochs},
                         {"steps", s.steps},       {"first_train_loss", s.first_train_loss}, {"config", config_dump}};
    nlohmann::json metrics = nlohmann::json::array();
    for (const auto& e : s.metrics) metrics.push_back({e.epoch, e.train_loss, std::isfinite(e.val_loss) ? e.val_loss : -1.0, e.lr, e.seconds});
    st["metrics"] = metrics;
    nlohmann::json folds = nlohmann::json::array();
    for (const auto& r : s.folds_done) folds.push_back({r.fold, r.train_rows, r.val_rows, r.best_epoch, r.best_val_mae, r.seconds});
    st["folds_done"] = folds;
    f.set_attribute("/", "format", std::string("posemend-checkpoint"));
    f.set_attribute("/", "state", st.dump());
    auto vec = [](const nn::Vector& x) { return std::vector<float>(x.data(), x.data() + x.size()); };
    f.write("/params", vec(s.params), {static_cast<hsize_t>(s.params.size())});
    f.write("/best_params", vec(s.best_params), {static_cast<hsize_t>(s.best_params.size())});
    f.write("/m", vec(s.m), {static_cast<hsize_t>(s.m.size())});
    f.write("/v", vec(s.v), {static_cast<hsize_t>(s.v.size())});
    f.close();  // checked: a file that failed to flush is never renamed into place
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  commit_temporary_file(tmp, path);
}

// What a checkpoint of this config on this data may hold: everything load_checkpoint checks
// the state against.
struct CheckpointExpect {
  std::string config_dump;
  int folds = 0, epochs = 0, batch_size = 1, patience = 0;
  bool retrain = true, adam = true;
  nn::Index parameter_count = 0;
  long train_rows = 0;                // the whole training split
  std::vector<long> val_rows;         // per fold
};

// Reads the checkpoint's JSON state field by field, each checked for type, range and consistency
// with the config and the data, so that a hand edit or a file cut short by a full disk is a
// located error (`checkpoint.h5 (state): /fold: expected an integer in [0, 2], got 99`) before
// anything uses it.
class StateReader {
 public:
  StateReader(const nlohmann::json& st, std::string source) : st_(st), source_(std::move(source)) {
    if (!st_.is_object()) throw InputError({source_, 0, 0}, "/: expected an object, got " + printable(st_.dump(), 80));
  }
  [[noreturn]] void fail(const std::string& path, const std::string& message) const {
    throw InputError({source_, 0, 0}, path + ": " + message);
  }
  const nlohmann::json& at(const std::string& key) {
    read_.insert(key);
    if (!st_.contains(key)) fail("/" + key, "missing (the checkpoint is damaged: remove it to start afresh)");
    return st_.at(key);
  }
  long integer(const std::string& path, const nlohmann::json& v, long min, long max) const {
    if (!v.is_number_integer() || (v.is_number_unsigned() && v.get<std::uint64_t>() > static_cast<std::uint64_t>(max)) ||
        v.get<long>() < min || v.get<long>() > max)
      fail(path, "expected an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " + printable(v.dump(), 80));
    return v.get<long>();
  }
  long integer(const std::string& key, long min, long max) { return integer("/" + key, at(key), min, max); }
  // A finite number >= 0, or -1 standing for "none" when `none_ok` (how non-finite values are saved).
  double number(const std::string& path, const nlohmann::json& v, bool none_ok) const {
    const bool ok = v.is_number() && std::isfinite(v.get<double>()) && (v.get<double>() >= 0 || (none_ok && v.get<double>() == -1.0));
    if (!ok) fail(path, std::string("expected a finite number >= 0") + (none_ok ? " (or -1: none)" : "") + ", got " + printable(v.dump(), 80));
    return v.get<double>();
  }
  double number(const std::string& key, bool none_ok) { return number("/" + key, at(key), none_ok); }
  // An array of `n` rows, each an array of `width` values.
  const nlohmann::json& table(const std::string& key, std::size_t n, std::size_t width, const std::string& what) {
    const nlohmann::json& v = at(key);
    if (!v.is_array() || v.size() != n)
      fail("/" + key, "expected an array of " + std::to_string(n) + " " + what + ", got " +
                          (v.is_array() ? std::to_string(v.size()) + " entries" : printable(v.dump(), 80)));
    for (std::size_t i = 0; i < n; ++i)
      if (!v[i].is_array() || v[i].size() != width)
        fail("/" + key + "/" + std::to_string(i), "expected an array of " + std::to_string(width) + " values, got " + printable(v[i].dump(), 80));
    return v;
  }
  void finish() const {
    for (auto it = st_.begin(); it != st_.end(); ++it)
      if (read_.count(it.key()) == 0) fail("/" + it.key(), "unknown key (the checkpoint is damaged or from another version)");
  }

 private:
  const nlohmann::json& st_;
  std::string source_;
  std::set<std::string> read_;
};

// The final model's epochs: the folds' mean best epoch (at least 1).
int final_epochs_of(const std::vector<FoldResult>& folds) {
  double epochs = 0;
  for (const auto& r : folds) epochs += r.best_epoch;
  return std::max(1, static_cast<int>(std::lround(epochs / static_cast<double>(std::max<std::size_t>(1, folds.size())))));
}

RunState read_checkpoint_state(const nlohmann::json& st, const std::string& source, const CheckpointExpect& x) {
  StateReader in(st, source);
  const nlohmann::json& config = in.at("config");
  if (!config.is_string()) in.fail("/config", "expected a string, got " + printable(config.dump(), 80));
  if (config.get_ref<const std::string&>() != x.config_dump)
    throw InputError({source, 0, 0}, "/config: the checkpoint was made with another config or data; resume with the same config and data (or start afresh)");
  RunState s;
  const nlohmann::json& stage = in.at("stage");
  if (!stage.is_string() || (stage != "fold" && !(x.retrain && stage == "final")))
    in.fail("/stage", std::string("expected ") + (x.retrain ? "\"fold\" or \"final\"" : "\"fold\" (the config's final model is best-fold)") +
                          ", got " + printable(stage.dump(), 80));
  s.stage = stage.get<std::string>();
  const bool final = s.stage == "final";
  s.fold = static_cast<int>(final ? in.integer("fold", x.folds, x.folds) : in.integer("fold", 0, x.folds - 1));
  // The folds done: one per earlier fold, in order, of this data's fold sizes.
  const nlohmann::json& done = in.table("folds_done", static_cast<std::size_t>(s.fold), 6, "fold results (one per finished fold)");
  for (std::size_t i = 0; i < done.size(); ++i) {
    const std::string p = "/folds_done/" + std::to_string(i) + "/";
    const auto& r = done[i];
    FoldResult f;
    f.fold = static_cast<int>(in.integer(p + "0", r[0], static_cast<long>(i), static_cast<long>(i)));
    const long val = x.val_rows[i];
    f.train_rows = in.integer(p + "1", r[1], x.train_rows - val, x.train_rows - val);
    f.val_rows = in.integer(p + "2", r[2], val, val);
    f.best_epoch = static_cast<int>(in.integer(p + "3", r[3], 1, x.epochs));
    f.best_val_mae = in.number(p + "4", r[4], false);
    f.seconds = in.number(p + "5", r[5], false);
    s.folds_done.push_back(f);
  }
  const int max_epochs = final ? final_epochs_of(s.folds_done) : x.epochs;
  s.epoch = static_cast<int>(in.integer("epoch", 0, max_epochs));
  s.best_epoch = static_cast<int>(s.epoch == 0 ? in.integer("best_epoch", 0, 0) : in.integer("best_epoch", final ? s.epoch : 1, s.epoch));
  const double best_val = in.number("best_val", true);
  s.best_val = best_val < 0 ? std::numeric_limits<double>::infinity() : best_val;
  s.bad_epochs = static_cast<int>(in.integer("bad_epochs", 0, x.patience > 0 ? std::min(s.epoch, x.patience) : s.epoch));
  const long run_rows = final ? x.train_rows : x.train_rows - x.val_rows[static_cast<std::size_t>(s.fold)];
  const long batches = (run_rows + x.batch_size - 1) / x.batch_size;
  s.steps = in.integer("steps", s.epoch * batches, s.epoch * batches);
  s.first_train_loss = in.number("first_train_loss", false);
  const nlohmann::json& metrics = in.table("metrics", static_cast<std::size_t>(s.epoch), 5, "epochs (one per epoch done)");
  for (std::size_t i = 0; i < metrics.size(); ++i) {
    const std::string p = "/metrics/" + std::to_string(i) + "/";
    const auto& e = metrics[i];
    EpochMetrics m;
    m.epoch = static_cast<int>(in.integer(p + "0", e[0], static_cast<long>(i) + 1, static_cast<long>(i) + 1));
    m.train_loss = in.number(p + "1", e[1], false);
    const double val = in.number(p + "2", e[2], true);
    m.val_loss = val < 0 ? std::nan("") : val;
    m.lr = in.number(p + "3", e[3], false);
    m.seconds = in.number(p + "4", e[4], false);
    s.metrics.push_back(m);
  }
  in.finish();
  return s;
}

// Reads one parameter-sized vector of the checkpoint: `n` finite values (`n` < 0: none or P).
nn::Vector read_checkpoint_vector(const h5::File& f, const std::string& name, nn::Index n, bool non_negative) {
  const std::vector<float> x = f.read_float(name);
  if (static_cast<nn::Index>(x.size()) != n)
    throw InputError({f.path(), 0, 0}, "object '" + name + "': " + std::to_string(x.size()) + " values, the model and its optimiser need " +
                                           std::to_string(n) + " (the checkpoint is damaged: remove it to start afresh)");
  for (std::size_t i = 0; i < x.size(); ++i)
    if (!std::isfinite(x[i]) || (non_negative && x[i] < 0))
      throw InputError({f.path(), 0, 0}, "object '" + name + "': value " + std::to_string(i) + " is " + strprintf("%g", static_cast<double>(x[i])) +
                                             (non_negative ? ", expected a finite number >= 0" : ", expected a finite number"));
  return nn::Vector(Eigen::Map<const nn::Vector>(x.data(), static_cast<nn::Index>(x.size())));
}

// Reads and validates the whole checkpoint (never writes it). Throws InputError naming the file
// and the JSON path or object.
RunState load_checkpoint(const std::string& path, const CheckpointExpect& x) {
  const h5::File f = h5::File::open_read(path);
  if (!f.has_attribute("/", "format") || f.string_attribute("/", "format") != "posemend-checkpoint")
    throw InputError({path, 0, 0}, "not a posemend checkpoint");
  if (!f.has_attribute("/", "state")) throw InputError({path, 0, 0}, "attribute 'state' is missing (the checkpoint is damaged)");
  RunState s = read_checkpoint_state(parse_json_text(f.string_attribute("/", "state"), path + " (state)"), path + " (state)", x);
  const nn::Index p = x.parameter_count;
  s.params = read_checkpoint_vector(f, "/params", p, false);
  s.best_params = read_checkpoint_vector(f, "/best_params", p, false);
  // The optimiser's state exists once an epoch is done: Adam's two moments, SGD's momentum.
  s.m = read_checkpoint_vector(f, "/m", s.epoch > 0 ? p : 0, false);
  s.v = read_checkpoint_vector(f, "/v", s.epoch > 0 && x.adam ? p : 0, true);
  return s;
}

// ---- one training run (a fold, or the final model) ----
struct Rows {
  std::vector<std::int64_t> train, val;
};

const std::vector<float>& input_variant(const TrainingData& d, TrainInput input, std::int64_t row, int epoch,
                                        std::uint64_t seed) {
  if (input == TrainInput::kOcclusions) return d.occlusions;
  if (input == TrainInput::kDisplacements) return d.displacements;
  if (input == TrainInput::kBoth) return d.both;
  if (input == TrainInput::kSensor) return d.sensor;
  noise_rng::Generator g(noise_rng::key(seed, static_cast<std::uint64_t>(row), 77, static_cast<std::uint64_t>(epoch)));
  const auto k = g.below(input == TrainInput::kMixSensor ? 4 : 3);
  return k == 0 ? d.occlusions : k == 1 ? d.displacements : k == 2 ? d.both : d.sensor;
}

void gather(const TrainingData& d, const std::vector<float>& source, const std::int64_t* rows, nn::Index n, nn::Matrix& out) {
  out.resize(kFeatureCount, n);
  for (nn::Index c = 0; c < n; ++c) std::memcpy(out.col(c).data(), d.row(source, rows[c]), sizeof(float) * kFeatureCount);
}

}  // namespace

void training_input(const TrainConfig& c, const TrainingData& d, std::int64_t r, int epoch, float* out) {
  const Formulation& f = c.formulation;
  const std::vector<float>& src = input_variant(d, c.input, r, epoch, c.seed);
  if (f.is_paper()) {
    std::memcpy(out, d.row(src, r), sizeof(float) * kFeatureCount);
    return;
  }
  const auto s = static_cast<std::size_t>(d.sequence[static_cast<std::size_t>(r)]);
  const long first = d.sequence_first[s];
  const std::vector<std::uint16_t>& masks = f.residual() ? d.masks_of(src) : d.no_occlusion;
  window_input(f, d.row(src, first), masks.data() + first, d.sequence_rows[s], r - first, out);
}

namespace {

// A batch as the formulation's network and head take it: in (formulation inputs x n; row r's
// window over its own sequence, in the variant row r draws), and for the residual head x (the
// row's own features) and observed (its observed-feature mask), and the clean target.
struct Batch {
  nn::Matrix in, x, observed, target;
};

void fill_batch(const TrainConfig& c, const TrainingData& d, const std::int64_t* rows, nn::Index n, int epoch, Batch& b) {
  const Formulation& f = c.formulation;
  b.in.resize(f.inputs(), n);
  if (f.residual()) {
    b.x.resize(kFeatureCount, n);
    b.observed.resize(kFeatureCount, n);
  }
  for (nn::Index k = 0; k < n; ++k) {
    const std::int64_t r = rows[k];
    training_input(c, d, r, epoch, b.in.col(k).data());
    if (!f.residual()) continue;
    const std::vector<float>& src = input_variant(d, c.input, r, epoch, c.seed);
    std::memcpy(b.x.col(k).data(), d.row(src, r), sizeof(float) * kFeatureCount);
    observed_features(d.masks_of(src)[static_cast<std::size_t>(r)], b.observed.col(k).data());
  }
  gather(d, d.clean, rows, n, b.target);
}

// The batch's loss, its gradient in model.grads.
double batch_gradient(nn::Model& model, nn::Workspace& ws, nn::HeadScratch& hs, const TrainConfig& c, const Batch& b) {
  const nn::ScopedPrecision products(c.precision);  // validation (batch_mae) stays fp32
  if (!c.formulation.residual()) return nn::batch_gradient(model, ws, c.loss, b.in, b.target);
  return nn::batch_gradient(model, ws, c.loss, c.formulation.head(), hs, b.in, b.x, b.observed, b.target);
}

// What one optimiser step works on: the model, its optimiser and the buffers, and with `comm`
// (train --runner mpi, more than one rank) the ranks that share every batch.
struct StepContext {
  nn::Model& model;
  nn::Optimizer& opt;
  nn::Workspace ws;
  nn::HeadScratch head;
  Batch batch;
  const MpiComm* comm = nullptr;
};

// One optimiser step on the global batch `rows` (n rows); returns its loss times n. Alone: the
// batch's gradient. With more than one rank: this rank's contiguous slice [n r / N, n (r+1) / N)
// (the slices tile the batch, none overlaps), its gradient weighted by its share of the batch,
// summed over the ranks in rank order (MpiComm::sum_in_rank_order: the same bits on every rank),
// then the same step on every rank. *stop enters as this rank's stop request and leaves as
// whether any rank asked (agreed by all, in the same collective as the loss).
double global_batch_step(StepContext& s, const TrainConfig& c, const TrainingData& d, const std::int64_t* rows, nn::Index n, int epoch,
                         float lr, bool* stop) {
  if (s.comm == nullptr || s.comm->size() == 1) {
    fill_batch(c, d, rows, n, epoch, s.batch);
    const double value = batch_gradient(s.model, s.ws, s.head, c, s.batch);
    nn::step(s.opt, s.model.params, s.model.grads, lr);
    return value * static_cast<double>(n);
  }
  const nn::Index ranks = s.comm->size(), r = s.comm->rank();
  const nn::Index lo = n * r / ranks, hi = n * (r + 1) / ranks;
  double shared[2] = {0.0, *stop ? 1.0 : 0.0};  // the slice's loss times its rows; stop requests
  if (hi > lo) {
    fill_batch(c, d, rows + lo, hi - lo, epoch, s.batch);
    shared[0] = batch_gradient(s.model, s.ws, s.head, c, s.batch) * static_cast<double>(hi - lo);
    s.model.grads *= static_cast<float>(static_cast<double>(hi - lo) / static_cast<double>(n));
  } else {
    s.model.grads.setZero();  // a last batch smaller than the ranks
  }
  s.comm->sum_in_rank_order(s.model.grads.data(), static_cast<std::size_t>(s.model.grads.size()));
  s.comm->sum_in_rank_order(shared, 2);
  nn::step(s.opt, s.model.params, s.model.grads, lr);
  *stop = shared[1] > 0;
  return shared[0];
}

double batch_mae(const nn::Model& model, nn::Workspace& ws, const TrainConfig& c, const Batch& b) {
  nn::LossSpec mae;
  if (!c.formulation.residual()) return nn::evaluate(model, ws, mae, b.in, b.target);
  nn::Matrix y(kFeatureCount, b.in.cols());
  nn::predict(model, ws, c.formulation.head(), b.in, b.x, b.observed, y);
  return nn::loss_value(mae, y, b.target);
}

double validation_mae(const nn::Model& model, nn::Workspace& ws, const TrainingData& d, const TrainConfig& c,
                      const std::vector<std::int64_t>& rows) {
  if (rows.empty()) return std::nan("");
  double sum = 0;
  const nn::Index chunk = 4096;
  Batch b;
  for (std::size_t first = 0; first < rows.size(); first += chunk) {
    const auto n = static_cast<nn::Index>(std::min<std::size_t>(chunk, rows.size() - first));
    // Validation uses a fixed variant choice (epoch 0) so that epochs are comparable.
    fill_batch(c, d, rows.data() + first, n, 0, b);
    sum += batch_mae(model, ws, c, b) * static_cast<double>(n);
  }
  return sum / static_cast<double>(rows.size());
}

// The residual formulation's input (infer/formulation.h): every loaded variant with its occluded
// features held at their last observed value, sequence by sequence. Throws InputError when a
// variant's occlusion masks are missing.
void hold_training_variants(TrainingData& d, const Formulation& f) {
  for (std::vector<float>* v : {&d.occlusions, &d.displacements, &d.both, &d.sensor}) {
    if (v->empty()) continue;
    const std::vector<std::uint16_t>& masks = d.masks_of(*v);
    for (std::size_t s = 0; s < d.sequence_first.size(); ++s) {
      const long first = d.sequence_first[s];
      if (first < 0) continue;
      float* rows = v->data() + static_cast<std::size_t>(first) * kFeatureCount;
      hold_occluded(rows, masks.data() + first, d.sequence_rows[s], rows, f);
    }
  }
}

// The model's z-scores from a run's training rows (inputs: the training variant, epoch 0). The
// paper's formulation fits both on the features (as it always has); a window repeats the
// per-frame statistics for each of its frames; the residual head's corrections are scaled by
// their root mean square over observed features (mean 0: no correction is the neutral output).
void fit_model_zscore(const TrainConfig& c, const TrainingData& d, const std::vector<std::int64_t>& rows, nn::Model& model) {
  const Formulation& f = c.formulation;
  const auto n = static_cast<nn::Index>(rows.size());
  nn::Matrix frame(f.frame_inputs(), n), target;
  for (nn::Index i = 0; i < n; ++i) {
    const std::int64_t r = rows[static_cast<std::size_t>(i)];
    const std::vector<float>& src = input_variant(d, c.input, r, 0, c.seed);
    const std::uint16_t mask = f.residual() ? d.masks_of(src)[static_cast<std::size_t>(r)] : 0;
    frame_input(f, d.row(src, r), mask, frame.col(i).data());
  }
  gather(d, d.clean, rows.data(), n, target);
  if (f.is_paper()) return nn::fit_zscore(model, frame, target);
  auto& in = std::get<nn::ZScore>(model.layers.front());
  auto& out = std::get<nn::ZScore>(model.layers.back());
  const nn::ZScoreOptions options;
  nn::ZScore zf, zt;
  nn::fit(zf, frame, options.min_std);
  nn::fit(zt, target, options.min_std);
  // The visibility flags stay 0/1: z-scored, a joint the training noise rarely hides would turn
  // its flag into tens of standard deviations where another noise hides it often.
  zf.mean.tail(f.frame_inputs() - kFeatureCount).setZero();
  zf.std.tail(f.frame_inputs() - kFeatureCount).setOnes();
  in.mean = zf.mean.replicate(f.window, 1);
  in.std = zf.std.replicate(f.window, 1);
  if (!f.residual()) {
    out.mean = zt.mean;
    out.std = zt.std;
    return;
  }
  // Both head outputs are offsets from the (held) input: mean 0, scaled by the root mean square
  // of what they must add, the value offset over occluded features, the correction over observed ones.
  std::vector<double> sq(2 * kFeatureCount, 0.0), count(2 * kFeatureCount, 0.0);
  float observed[kFeatureCount];
  for (nn::Index i = 0; i < n; ++i) {
    const std::int64_t r = rows[static_cast<std::size_t>(i)];
    observed_features(d.masks_of(input_variant(d, c.input, r, 0, c.seed))[static_cast<std::size_t>(r)], observed);
    for (int k = 0; k < kFeatureCount; ++k) {
      const double e = static_cast<double>(target(k, i)) - static_cast<double>(frame(k, i));
      const auto slot = static_cast<std::size_t>(observed[k] > 0.0f ? kFeatureCount + k : k);
      sq[slot] += e * e;
      count[slot] += 1.0;
    }
  }
  out.mean = nn::Vector::Zero(2 * kFeatureCount);
  out.std.resize(2 * kFeatureCount);
  for (std::size_t k = 0; k < sq.size(); ++k) {
    const double rms = count[k] > 0 ? std::sqrt(sq[k] / count[k]) : 0.0;
    out.std[static_cast<nn::Index>(k)] = std::max(options.min_std, static_cast<float>(rms));
  }
}

struct Progress {
  bool enabled = false, tty = false;
  std::string label;
  void update(long done, long total, double elapsed, double samples_per_s) {
    if (!enabled || !tty) return;
    const int width = 30;
    const int filled = total > 0 ? static_cast<int>(width * done / total) : 0;
    const double eta = samples_per_s > 0 ? static_cast<double>(total - done) / samples_per_s : -1;
    std::fprintf(stderr, "\r%s [%s%s] %3d%% %8.0f samples/s  %s elapsed, ETA %s   ", label.c_str(), std::string(static_cast<std::size_t>(filled), '#').c_str(),
                 std::string(static_cast<std::size_t>(width - filled), '.').c_str(), total > 0 ? static_cast<int>(100 * done / total) : 0,
                 samples_per_s, duration_text(elapsed).c_str(), duration_text(eta).c_str());
    std::fflush(stderr);
  }
  void clear() {
    if (enabled && tty) std::fprintf(stderr, "\r%*s\r", 110, "");
  }
};

struct RunOutcome {
  nn::Model model;       // the best weights (or the last, when there is no validation)
  RunState state;
  bool interrupted = false;
};

// The batches of one epoch in its seeded order; returns the sum of the batches' loss times their
// rows, and sets *interrupted (after the batch it is in) when a stop was requested.
double train_epoch(StepContext& s, const TrainConfig& c, const TrainingData& d, const Rows& rows, const RunState& state, int epoch,
                   float lr, Progress& progress, const StopToken& stop_token, bool* interrupted) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto n_train = static_cast<std::int64_t>(rows.train.size());
  const std::int64_t batches = (n_train + c.batch_size - 1) / c.batch_size;
  const auto perm = seeded_permutation(n_train, c.seed, (static_cast<std::uint64_t>(state.fold + 1) << 32) ^
                                                            static_cast<std::uint64_t>(epoch) ^ (state.stage == "final" ? 0xf1ULL << 48 : 0));
  std::vector<std::int64_t> batch_rows(static_cast<std::size_t>(c.batch_size));
  double loss_sum = 0;
  for (std::int64_t b = 0; b < batches; ++b) {
    const std::int64_t first = b * c.batch_size;
    const auto n = static_cast<nn::Index>(std::min<std::int64_t>(c.batch_size, n_train - first));
    for (nn::Index k = 0; k < n; ++k)
      batch_rows[static_cast<std::size_t>(k)] = rows.train[static_cast<std::size_t>(perm[static_cast<std::size_t>(first + k)])];
    bool stop = stop_token.requested();
    loss_sum += global_batch_step(s, c, d, batch_rows.data(), n, epoch, lr, &stop);
    if ((b & 15) == 0) {
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      progress.update(first + n, n_train, el, el > 0 ? static_cast<double>(first + n) / el : 0);
    }
    if (stop) {
      *interrupted = true;
      break;
    }
  }
  return loss_sum;
}

// Writes the checkpoint on the rank that writes (rank 0, or the only process).
void save_checkpoint_if(bool writer, const std::string& path, const RunState& s, const std::string& config_dump) {
  if (writer) save_checkpoint(path, s, config_dump);
}

// Trains one run; resumes from `state` when it is not fresh. Saves a checkpoint after every
// epoch (and on interruption) when `comm` is null or this is rank 0. Returns with the best model.
RunOutcome run(const TrainConfig& c, const TrainingData& d, const Rows& rows, int max_epochs, RunState state,
               const std::string& checkpoint, const std::string& config_dump, Log& log, Progress& progress, const StopToken& stop_token,
               const MpiComm* comm) {
  const bool writer = comm == nullptr || comm->rank() == 0;
  RunOutcome out;
  nn::ModelSpec spec = c.model;
  spec.seed = c.seed + static_cast<std::uint64_t>(state.stage == "final" ? 1000 : state.fold);
  nn::Model model = nn::build_model(spec);
  if (spec.zscore) fit_model_zscore(c, d, rows.train, model);
  nn::Optimizer opt = make_optimizer(c, model.parameter_count());
  if (state.epoch > 0) {
    model.params = state.params;
    std::visit([&](auto& o) {
      using T = std::decay_t<decltype(o)>;
      if constexpr (std::is_same_v<T, nn::Adam>) o.restore(state.m, state.v, state.steps);
      else o.restore(state.m, state.steps);
    }, opt);
  } else {
    state.best_params = model.params;
    state.params = model.params;
    save_checkpoint_if(writer, checkpoint, state, config_dump);  // a good state to fall back on from the start
  }
  nn::LrSchedule schedule = make_schedule(c, max_epochs);
  double last_val = std::nan("");
  for (const auto& e : state.metrics) {  // replay the schedule's state
    nn::learning_rate(schedule, e.epoch - 1, last_val);
    last_val = e.val_loss;
  }
  StepContext step{model, opt, {}, {}, {}, comm};
  const auto n_train = static_cast<std::int64_t>(rows.train.size());
  // A run that stopped early and was interrupted before its fold was recorded stays stopped.
  const bool stopped_early = c.patience > 0 && state.bad_epochs >= c.patience;
  for (int epoch = state.epoch; epoch < max_epochs && !stopped_early; ++epoch) {
    const float lr = nn::learning_rate(schedule, epoch, last_val);
    const auto t0 = std::chrono::steady_clock::now();
    bool interrupted = false;
    const double loss_sum = train_epoch(step, c, d, rows, state, epoch, lr, progress, stop_token, &interrupted);
    if (interrupted) {
      // Interrupted: keep the state at the start of this epoch (the epoch is redone on resume).
      progress.clear();
      save_checkpoint_if(writer, checkpoint, state, config_dump);
      log.line(strprintf("interrupted in epoch %d: checkpoint saved (%s); continue with --resume", epoch + 1, checkpoint.c_str()));
      out.interrupted = true;
      out.state = state;
      return out;
    }
    const double train_loss = loss_sum / static_cast<double>(n_train);
    // Every rank validates on the whole set: the weights are the same bits on every rank, so
    // are the MAE and the early-stopping decisions.
    const double val = validation_mae(model, step.ws, d, c, rows.val);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    progress.clear();
    if (!std::isfinite(train_loss) || (state.first_train_loss > 0 && train_loss > c.explode_factor * state.first_train_loss)) {
      throw std::runtime_error(strprintf("%s%d, epoch %d: training loss %s (first epoch %.6g): the run diverged; the last good checkpoint "
                                   "is kept in %s (lower the learning rate and --resume, or start afresh)",
                                   state.stage == "final" ? "final model" : "fold ", state.stage == "final" ? 0 : state.fold + 1,
                                   epoch + 1, std::isfinite(train_loss) ? strprintf("%.6g exploded", train_loss).c_str() : "is not a number",
                                   state.first_train_loss, checkpoint.c_str()));
    }
    if (epoch == 0) state.first_train_loss = train_loss;
    state.metrics.push_back({epoch + 1, train_loss, val, static_cast<double>(lr), secs});
    last_val = val;
    bool stop = false;
    if (std::isfinite(val)) {
      if (val < state.best_val - c.min_delta) {
        state.best_val = val;
        state.best_epoch = epoch + 1;
        state.best_params = model.params;
        state.bad_epochs = 0;
      } else if (c.patience > 0 && ++state.bad_epochs >= c.patience) {
        stop = true;
      }
    } else {
      state.best_params = model.params;
      state.best_epoch = epoch + 1;
    }
    log.line(strprintf("  %s epoch %3d/%d  train %.5f  val %s  lr %.2e  %.1fs  %.0f samples/s%s", progress.label.c_str(), epoch + 1, max_epochs,
                 train_loss, std::isfinite(val) ? strprintf("%.5f", val).c_str() : "-", static_cast<double>(lr), secs,
                 static_cast<double>(n_train) / secs, stop ? "  (early stop)" : ""));
    state.epoch = epoch + 1;
    state.params = model.params;
    std::visit([&](auto& o) {
      using T = std::decay_t<decltype(o)>;
      if constexpr (std::is_same_v<T, nn::Adam>) {
        state.m = o.first_moment();
        state.v = o.second_moment();
      } else {
        state.m = o.momentum_buffer();
        state.v = nn::Vector();
      }
      state.steps = o.steps();
    }, opt);
    save_checkpoint_if(writer, checkpoint, state, config_dump);
    if (stop) break;
  }
  model.params = state.best_params;
  out.model = std::move(model);
  out.state = std::move(state);
  return out;
}

void write_metrics_csv(const std::string& path, const std::vector<std::pair<std::string, std::vector<EpochMetrics>>>& runs) {
  std::string s = "run,epoch,train_loss,val_loss,lr,seconds\n";
  for (const auto& [name, ms] : runs)
    for (const auto& e : ms)
      s += strprintf("%s,%d,%.8g,%s,%.6g,%.4f\n", name.c_str(), e.epoch, e.train_loss, std::isfinite(e.val_loss) ? strprintf("%.8g", e.val_loss).c_str() : "",
               e.lr, e.seconds);
  write_file_atomically(path, s);
}

// The training rows of the data's split and the group (trial, subject or row) of each.
struct TrainingRows {
  std::vector<std::int64_t> rows, groups;
  std::size_t group_count = 0;
};

TrainingRows training_rows(const TrainConfig& c, const TrainingData& d) {
  TrainingRows t;
  for (long r = 0; r < d.rows; ++r) {
    if (d.test[static_cast<std::size_t>(r)] != 0) continue;
    t.rows.push_back(r);
    t.groups.push_back(c.group == FoldGroup::kTrial     ? d.sequence[static_cast<std::size_t>(r)]
                      : c.group == FoldGroup::kSubject ? d.subject[static_cast<std::size_t>(r)]
                                                       : r);
  }
  std::vector<std::int64_t> g = t.groups;
  std::sort(g.begin(), g.end());
  t.group_count = static_cast<std::size_t>(std::unique(g.begin(), g.end()) - g.begin());
  return t;
}

CheckpointExpect checkpoint_expect(const TrainConfig& c, const std::string& config_dump, const std::vector<int>& fold_of) {
  CheckpointExpect x;
  x.config_dump = config_dump;
  x.folds = c.folds;
  x.epochs = c.epochs;
  x.batch_size = c.batch_size;
  x.patience = c.patience;
  x.retrain = c.final_model == FinalModel::kRetrain;
  x.adam = c.optimizer == OptimizerKind::kAdam;
  x.parameter_count = nn::build_model(c.model).parameter_count();
  x.train_rows = static_cast<long>(fold_of.size());
  x.val_rows.assign(static_cast<std::size_t>(c.folds), 0);
  for (int k : fold_of) ++x.val_rows[static_cast<std::size_t>(k)];
  return x;
}

// The finished run's files: model.h5 with its metadata (the pipeline the features were made with,
// and how the model was trained), metrics.csv and cv.json.
void write_run_outputs(const TrainConfig& c, const TrainingData& d, const std::string& data_path, const std::string& out_dir,
                       const std::vector<std::pair<std::string, std::vector<EpochMetrics>>>& all_metrics, ModelFile& mf,
                       TrainSummary& summary) {
  mf.pipeline = model_pipeline_to_json({d.pipeline, d.fps});
  std::time_t now = std::time(nullptr);
  char when[32];
  std::strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  // save_model adds the build's git revision (infer/build_info.h).
  mf.training = {{"config", c.resolved}, {"seed", c.seed}, {"data", data_path}, {"data_hash", d.hash},
                 {"created", when}, {"cv_mean_val_mae", summary.cv_mean}, {"cv_std_val_mae", summary.cv_std},
                 {"final", std::string(kFinalModelNames.name(c.final_model))}};
  summary.model_path = out_dir + "/model.h5";
  save_model(summary.model_path, mf);
  write_metrics_csv(out_dir + "/metrics.csv", all_metrics);
  nlohmann::json cv = {{"folds", nlohmann::json::array()}, {"mean_val_mae", summary.cv_mean}, {"std_val_mae", summary.cv_std},
                       {"group", std::string(kFoldGroupNames.name(c.group))}, {"k", c.folds},
                       {"final", std::string(kFinalModelNames.name(c.final_model))}, {"final_epochs", summary.final_epochs}};
  for (const auto& r : summary.folds)
    cv["folds"].push_back({{"fold", r.fold + 1}, {"train_rows", r.train_rows}, {"val_rows", r.val_rows}, {"best_epoch", r.best_epoch},
                           {"best_val_mae", r.best_val_mae}, {"seconds", r.seconds}});
  write_file_atomically(out_dir + "/cv.json", cv.dump(2) + "\n");
}

// What a run reads and checks before it writes anything into the run folder: the data, the
// training rows and their folds (every fold must validate on at least one group).
struct RunInputs {
  TrainingData d;
  std::string config_dump;  // the resolved config and the data's hash, as the checkpoint records them
  TrainingRows rows;
  std::vector<int> fold_of;
};

RunInputs read_run_inputs(const TrainConfig& c, const std::string& data_path) {
  std::vector<std::string> variants;
  if (c.input == TrainInput::kMix) variants = {"occlusions", "displacements", "both"};
  else if (c.input == TrainInput::kMixSensor) variants = {"occlusions", "displacements", "both", "sensor"};
  else variants = {std::string(kTrainInputNames.name(c.input))};  // a single variant's name is the data file's
  RunInputs in{read_training_data(data_path, variants, c.split), "", {}, {}};
  if (c.formulation.residual()) hold_training_variants(in.d, c.formulation);
  in.config_dump = c.resolved.dump() + "|" + in.d.hash;
  in.rows = training_rows(c, in.d);
  const TrainingRows& tr = in.rows;
  if (tr.group_count < static_cast<std::size_t>(c.folds))
    throw InputError({c.file, 0, 0}, strprintf("/cross_validation/folds: %d folds need at least %d groups, but the training split of %s has %zu %s%s "
                                               "(lower the folds, or group by a finer unit)",
                                               c.folds, c.folds, data_path.c_str(), tr.group_count,
                                               c.group == FoldGroup::kFrame ? "row" : std::string(kFoldGroupNames.name(c.group)).c_str(), tr.group_count == 1 ? "" : "s"));
  if (tr.rows.size() < static_cast<std::size_t>(c.folds) * 2)
    throw InputError({data_path, 0, 0}, strprintf("%zu training rows are too few for %d folds", tr.rows.size(), c.folds));
  in.fold_of = assign_folds(tr.groups, c.folds, c.seed);
  return in;
}

// What the folds and the final model share while they train.
struct TrainRun {
  const TrainConfig& c;
  const RunInputs& in;
  const std::string& out_dir;
  const std::string& checkpoint;
  Log& log;
  Progress& progress;
  const StopToken& stop;
  const MpiComm* comm;  // train --runner mpi: the ranks sharing every batch; null: alone
  std::vector<std::pair<std::string, std::vector<EpochMetrics>>> all_metrics;
  bool writer() const { return comm == nullptr || comm->rank() == 0; }
};

// A fresh state for `stage` (fold k, or "final" with k = folds) unless `state` is already that
// stage's (a resumed run's).
void enter_stage(RunState& state, const char* stage, int k) {
  if (state.stage == stage && state.fold == k) return;
  RunState fresh;
  fresh.stage = stage;
  fresh.fold = k;
  fresh.folds_done = state.folds_done;
  state = fresh;
}

// Keeps fold r's model in OUT/best_fold.h5 when it is the best fold so far (final_model best-fold).
void keep_if_best_fold(const TrainRun& t, const RunState& state, const FoldResult& r, const RunOutcome& o) {
  const bool best = std::all_of(state.folds_done.begin(), state.folds_done.end() - 1,
                                [&](const FoldResult& x) { return r.best_val_mae <= x.best_val_mae; });
  if (!best) return;
  ModelFile mf;
  mf.spec = t.c.model;
  mf.formulation = t.c.formulation;
  mf.model = o.model;
  mf.metrics = o.state.metrics;
  save_model(t.out_dir + "/best_fold.h5", mf);
}

// The cross-validation folds from state's on; false when interrupted (the checkpoint is saved).
bool run_folds(TrainRun& t, RunState& state) {
  const TrainConfig& c = t.c;
  const std::vector<std::int64_t>& train_rows = t.in.rows.rows;
  for (int k = state.stage == "fold" ? state.fold : c.folds; k < c.folds; ++k) {
    Rows rows;
    for (std::size_t i = 0; i < train_rows.size(); ++i) (t.in.fold_of[i] == k ? rows.val : rows.train).push_back(train_rows[i]);
    enter_stage(state, "fold", k);
    t.progress.label = strprintf("fold %d/%d", k + 1, c.folds);
    const auto t0 = std::chrono::steady_clock::now();
    RunOutcome o = run(c, t.in.d, rows, c.epochs, state, t.checkpoint, t.in.config_dump, t.log, t.progress, t.stop, t.comm);
    if (o.interrupted) return false;
    if (!std::isfinite(o.state.best_val))
      throw std::runtime_error(strprintf("fold %d/%d: the validation MAE was not finite in any epoch (%zu validation rows): the run failed; the "
                                         "last checkpoint is kept in %s",
                                         k + 1, c.folds, rows.val.size(), t.checkpoint.c_str()));
    FoldResult r{k, static_cast<long>(rows.train.size()), static_cast<long>(rows.val.size()), o.state.best_epoch, o.state.best_val,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()};
    t.log.line(strprintf("fold %d/%d: best validation MAE %.5f at epoch %d (%ld train / %ld validation rows)", k + 1, c.folds, r.best_val_mae,
                         r.best_epoch, r.train_rows, r.val_rows));
    state = o.state;
    state.folds_done.push_back(r);
    t.all_metrics.emplace_back(strprintf("fold%d", k + 1), o.state.metrics);
    if (c.final_model == FinalModel::kBestFold && t.writer()) keep_if_best_fold(t, state, r, o);
  }
  return true;
}

// The folds' mean and sample standard deviation of the best validation MAE, logged.
void summarise_folds(const RunState& state, Log& log, TrainSummary& summary) {
  summary.folds = state.folds_done;
  double mean = 0, var = 0;
  for (const auto& r : summary.folds) mean += r.best_val_mae;
  mean /= static_cast<double>(summary.folds.size());
  for (const auto& r : summary.folds) var += (r.best_val_mae - mean) * (r.best_val_mae - mean);
  summary.cv_mean = mean;
  summary.cv_std = summary.folds.size() > 1 ? std::sqrt(var / static_cast<double>(summary.folds.size() - 1)) : 0.0;
  log.line(strprintf("cross-validation: validation MAE %.5f +- %.5f over %zu folds", summary.cv_mean, summary.cv_std, summary.folds.size()));
}

// The final model into mf: retrained on every training row for the folds' mean best epoch, or
// the best fold's; false when interrupted.
bool final_model(TrainRun& t, RunState& state, TrainSummary& summary, ModelFile& mf) {
  mf.spec = t.c.model;
  mf.formulation = t.c.formulation;
  if (t.c.final_model == FinalModel::kBestFold) {
    if (!t.writer()) return true;  // only rank 0 keeps (and writes) the model
    ModelFile best = load_model(t.out_dir + "/best_fold.h5");
    mf.model = std::move(best.model);
    mf.metrics = best.metrics;
    std::filesystem::remove(t.out_dir + "/best_fold.h5");
    return true;
  }
  summary.final_epochs = final_epochs_of(summary.folds);
  if (state.stage != "final") enter_stage(state, "final", t.c.folds);
  Rows rows;
  rows.train = t.in.rows.rows;
  t.progress.label = "final";
  t.log.line(strprintf("final model: retraining on all %zu training rows for %d epochs (the folds' mean best epoch)", rows.train.size(),
                       summary.final_epochs));
  RunOutcome o = run(t.c, t.in.d, rows, summary.final_epochs, state, t.checkpoint, t.in.config_dump, t.log, t.progress, t.stop, t.comm);
  if (o.interrupted) return false;
  mf.model = std::move(o.model);
  mf.metrics = o.state.metrics;
  t.all_metrics.emplace_back("final", o.state.metrics);
  return true;
}

}  // namespace

void check_checkpoint_state(const std::string& state_json, const std::string& file, const std::string& config_dump) {
  // A fixed run for the fuzz target: 3 folds of a 1,000-row training split, 10 epochs, batches of
  // 32, patience 3, Adam, a final model retrained; the state is checked against it as --resume
  // checks a real one against its config and data.
  CheckpointExpect x;
  x.config_dump = config_dump;
  x.folds = 3;
  x.epochs = 10;
  x.batch_size = 32;
  x.patience = 3;
  x.parameter_count = 100;
  x.train_rows = 1000;
  x.val_rows = {333, 333, 334};
  (void)read_checkpoint_state(parse_json_text(state_json, file + " (state)"), file + " (state)", x);
}

void check_precision(const TrainConfig& c, const nn::CpuFeatures& features, nn::Isa isa) {
  const std::string why = nn::precision_unavailable(c.precision, features, isa);
  if (!why.empty()) {
    throw InputError({c.file, 0, 0}, "/precision: \"" + std::string(kPrecisionNames.name(c.precision)) + "\": " + why +
                                         " (use \"fp32\" on this machine)");
  }
}

TrainSummary train_model(const TrainConfig& c, const std::string& data_path, const std::string& out_dir, bool resume, bool progress_on,
                         const StopToken& stop, const MpiComm* comm) {
  const bool writer = comm == nullptr || comm->rank() == 0;
  const auto t_start = std::chrono::steady_clock::now();
  check_precision(c, nn::cpu_features(), nn::active_isa());
  // nn's count (nn/threads.h), for the rest of the process as OpenMP's was; 0 keeps the default.
  if (c.threads > 0) nn::set_threads(c.threads);
  const std::string checkpoint = out_dir + "/checkpoint.h5";
  if (!resume && std::filesystem::exists(checkpoint))
    throw InputError({checkpoint, 0, 0}, "a checkpoint of an unfinished run is here: continue it with --resume, or remove it");
  if (resume && !std::filesystem::exists(checkpoint)) throw InputError({checkpoint, 0, 0}, "--resume: no checkpoint to resume from");
  // Everything that can be checked is checked before anything is written into the run folder.
  const RunInputs in = read_run_inputs(c, data_path);
  RunState state;
  state.stage = "fold";
  if (resume) {
    state = load_checkpoint(checkpoint, checkpoint_expect(c, in.config_dump, in.fold_of));
    if (c.final_model == FinalModel::kBestFold && !state.folds_done.empty() && !std::filesystem::exists(out_dir + "/best_fold.h5"))
      throw InputError({out_dir + "/best_fold.h5", 0, 0}, "missing: the best fold's model so far, which --resume of a best-fold run needs");
  }
  // Every rank has read and checked its inputs (and the checkpoint) before rank 0 writes any.
  if (comm != nullptr) comm->barrier();
  if (writer) {
    std::filesystem::create_directories(out_dir);
    write_file_atomically(out_dir + "/config.json", c.resolved.dump(2) + "\n");
  }
  Log log(out_dir + "/train.log", writer);
  if (comm != nullptr && comm->size() > 1)
    log.line(strprintf("data-parallel on %d MPI ranks: each takes a slice of every batch of %d rows; gradients summed in rank order",
                       comm->size(), c.batch_size));
  if (resume) {
    log.line(strprintf("resuming: %s %d, %d epochs done", state.stage.c_str(), state.fold + 1, state.epoch));
  } else {
    log.line(strprintf("posemend train: %s, %ld rows (%zu training, split %s), input %s, %s, %d folds grouped by %s", data_path.c_str(), in.d.rows,
                       in.rows.rows.size(), in.d.split.c_str(), std::string(kTrainInputNames.name(c.input)).c_str(), c.formulation.describe().c_str(), c.folds,
                       std::string(kFoldGroupNames.name(c.group)).c_str()));
  }
  log.line(strprintf("precision %s: %s", std::string(kPrecisionNames.name(c.precision)).c_str(),
                     c.precision == nn::Precision::bf16 ? "bf16 products with fp32 accumulation (AVX512-BF16), fp32 weights and Adam state"
                                                        : "fp32 products"));
  Progress progress;
  progress.enabled = progress_on && writer;
  progress.tty = ::isatty(2) != 0;
  TrainSummary summary;
  TrainRun t{c, in, out_dir, checkpoint, log, progress, stop, comm, {}};
  ModelFile mf;
  if (!run_folds(t, state)) {
    summary.interrupted = true;
    return summary;
  }
  summarise_folds(state, log, summary);
  if (!final_model(t, state, summary, mf)) {
    summary.interrupted = true;
    return summary;
  }
  if (!writer) return summary;  // rank 0 writes the model and the run's files
  write_run_outputs(c, in.d, data_path, out_dir, t.all_metrics, mf, summary);
  std::filesystem::remove(checkpoint);
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  log.line(strprintf("wrote %s (%ld parameters) in %s", summary.model_path.c_str(), static_cast<long>(mf.model.parameter_count()),
                     duration_text(summary.seconds).c_str()));
  return summary;
}

}  // namespace posemend
