// experiment_output: the files of an experiment run (jobs/experiment.h), written by one
// implementation for the headless `experiment` command and the app's experiment panel —
// report.json, episodes.csv, the two policies and the plots — and the plots themselves as
// PlotSpecs (learning curve, before/after distance, PCA of the recorded dataset).
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/plot_spec.h"
#include "jobs/experiment.h"
#include "rec/session_recorder.h"

namespace bipedlab {

// a learning episode's end as a session log's marker (docs/session-log.md): its return, steps,
// fall and speed, its mean reward and learning time in `extra`
rec::EpisodeMarker episode_marker(const EpisodeRecord& e);

// `dir` holds a previous run (its report.json)
bool holds_previous_run(const std::string& dir);
// create `dir` (its parent must exist); false with the reason
bool make_run_dir(const std::string& dir, std::string* why);

// the average reward per step of each episode with its std as error bars (thesis Fig 5.6)
PlotSpec learning_curve_plot(const std::vector<EpisodeRecord>& episodes);
// forward distance over time of the initial and the optimized policy (thesis Figs 5.8-5.9)
PlotSpec before_after_plot(const WalkResult& initial, const WalkResult& optimized);
// the dataset's states on their first two principal components (thesis Fig 5.3), and the
// first state PC against the first action PC
PlotSpec pca_state_plot(const PcaResult& pca);
PlotSpec pca_action_plot(const PcaResult& pca);

// renders a plot to a PNG (the ui layer's QCustomPlot renderer); false with the reason
using PlotWriter = std::function<bool(const PlotSpec&, const std::string& path, std::string*)>;

// a finished run's files in `dir`: report.json (`report`), episodes.csv, policy_initial.json,
// policy_optimized.json, learning_curve.png, before_after.png and, with the recorded dataset,
// pca.png; returns the paths written, a file that could not be written goes to *problems
std::vector<std::string> write_experiment_outputs(const ExperimentResult& r,
                                                  const nlohmann::json& report,
                                                  const std::string& dir, const PlotWriter& plot,
                                                  std::vector<std::string>* problems);

}  // namespace bipedlab
