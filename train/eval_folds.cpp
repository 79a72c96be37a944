// Leave-subjects-out pooling of evaluate_models over folds (train/evaluate.h).
#include <cstdio>
#include <set>

#include "core/error.h"
#include "train/evaluate.h"

namespace posemend {

namespace {

using CellMap = std::map<std::string, Cell>;

// One of a method's cell maps pooled over the folds, noise by noise.
CellMap pool_maps(const std::vector<const CellMap*>& maps, const std::vector<std::pair<std::string, std::string>>& folds) {
  CellMap out;
  for (const auto& [noise, first] : *maps.front()) {
    std::vector<const Cell*> cells;
    for (std::size_t f = 0; f < maps.size(); ++f) {
      const auto it = maps[f]->find(noise);
      if (it == maps[f]->end())
        throw InputError({folds[f].first, 0, 0}, "this fold has no figures for '" + noise + "' where the first fold has them");
      cells.push_back(&it->second);
    }
    out[noise] = pool_cells(cells);
  }
  return out;
}

}  // namespace

EvalResult evaluate_folds(const std::vector<std::pair<std::string, std::string>>& data_and_model, const EvalConfig& config,
                          bool progress) {
  if (data_and_model.empty()) throw std::invalid_argument("evaluate_folds: no folds");
  std::vector<EvalResult> folds;
  for (const auto& [data, model] : data_and_model) {
    if (progress) std::fprintf(stderr, "evaluate: fold %zu/%zu: %s on %s\n", folds.size() + 1, data_and_model.size(), model.c_str(), data.c_str());
    folds.push_back(evaluate_models({model}, data, config, progress));
  }
  EvalResult res = folds.front();
  res.folds.clear();
  std::set<int> subjects;
  for (std::size_t f = 0; f < folds.size(); ++f) {
    const EvalResult& r = folds[f];
    const std::string& data = data_and_model[f].first;
    if (r.methods.size() != res.methods.size() || r.noises != res.noises)
      throw InputError({data, 0, 0}, "this fold evaluates other methods or test noises than the first fold (" + data_and_model[0].first + ")");
    res.folds.push_back({data, r.data_hash, data_and_model[f].second, r.test_subjects, r.test_rows});
    subjects.insert(r.test_subjects.begin(), r.test_subjects.end());
    if (f > 0) {
      res.data += ", " + r.data;
      res.test_rows += r.test_rows;
      res.test_sequences += r.test_sequences;
    }
  }
  res.test_subjects.assign(subjects.begin(), subjects.end());
  for (std::size_t i = 0; i < res.methods.size(); ++i) {
    MethodResult& m = res.methods[i];
    std::vector<const CellMap*> cells, deployment, kinect, hidden;
    for (std::size_t f = 0; f < folds.size(); ++f) {
      const MethodResult& o = folds[f].methods[i];
      if (o.kind != m.kind) throw InputError({data_and_model[f].first, 0, 0}, "method " + std::to_string(i + 1) + " differs from the first fold's (" + m.name + ")");
      if (o.name != m.name && m.name.find(" (per fold)") == std::string::npos) m.name += " (per fold)";
      cells.push_back(&o.cells);
      deployment.push_back(&o.deployment_cells);
      kinect.push_back(&o.kinect_cells);
      hidden.push_back(&o.kinect_hidden_cells);
    }
    if (m.kind == "model" || m.kind == "model-occluded-only") m.file = m.hash = "";  // one per fold: see res.folds
    m.cells = pool_maps(cells, data_and_model);
    m.deployment_cells = pool_maps(deployment, data_and_model);
    m.kinect_cells = pool_maps(kinect, data_and_model);
    m.kinect_hidden_cells = pool_maps(hidden, data_and_model);
  }
  return res;  // the Kinect frames and hidden joints are the same in every fold: the first fold's counts
}

}  // namespace posemend
