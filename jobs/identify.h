// identify: fit chosen parameters of the simulated robot (resources/robot/sim.json) to a
// recorded identification routine (docs/identify.md) — the log's commands replayed on the
// simulator, CMA-ES (core/cmaes.h) over the parameters minimising the recorded-vs-simulated
// residuals of joint positions, loads, speeds, IMU and touch, each generation's candidates
// simulated on `threads` threads; then each parameter's standard error from the residuals'
// sensitivity at the fit, so that a parameter the routine does not determine is said so.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jobs/identify_log.h"
#include "jobs/identify_params.h"
#include "jobs/identify_replay.h"

namespace bipedlab {

struct IdentifyOptions {
  std::vector<IdentParam> params;
  int threads = 2;
  int max_evaluations = 240;
  std::uint64_t seed = 1;
  std::function<void(const std::string&)> progress;  // one line per generation
  // the simulations done so far against identify_budget(), after each generation
  std::function<void(int done, int budget)> simulations;
  // once set, the fit ends after the current generation (identify throws "stopped by the operator")
  const std::atomic<bool>* stop = nullptr;
};

// the simulations a fit with `opt` runs at most: the search's and the curvatures' (2n + 2 each)
int identify_budget(const IdentifyOptions& opt);

struct FittedParam {
  IdentParam param;
  double start = 0.0, fitted = 0.0;
  // the change, the others re-fitted, that raises the cost by 0.1 (docs/identify.md,
  // "Determinacy"); infinite when the routine does not move the residuals with it
  double halfwidth = 0.0;
  bool determined = false;
};

struct IdentifyResult {
  std::vector<FittedParam> params;
  Residuals before, after;  // at the start values and at the fit
  std::vector<RawState> sim_before, sim_after;
  Eigen::MatrixXd correlation;  // of the fitted parameters' errors
  int evaluations = 0;
  std::string stop;
  nlohmann::json overlay;  // the merge patch on sim.json with the fitted values
};

// fits opt.params starting from `base` (the sim config the fit starts from; its other values
// are kept); throws std::runtime_error when the replay fails at the start values
IdentifyResult identify(const IdentifyLog& log, const sim::SimConfig& base,
                        const RobotDescription& robot, std::shared_ptr<const sim::RobotModel> model,
                        const IdentifyOptions& opt);

// the report's JSON: parameters (start, fitted, halfwidth, determined), residuals before/after
// per signal, the lag, the fit's evaluations
nlohmann::json identify_report(const IdentifyResult& r);

}  // namespace bipedlab
