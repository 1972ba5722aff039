// finalists: the re-tested finalists of a finished experiment run as policy files that walk and
// evaluate like the shipped one (docs/learning.md, "Re-test"). The selection ships one actor or
// the initial policy; the others, often the fast ones that fell in a re-test, are kept in the
// run's newest checkpoint (experiment.db). Each file is the run's policy_optimized.json — its
// inverse-prediction policy, estimator, state and action definitions, steering and gate — with
// the finalist's actor in place of the selected one.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace bipedlab {

struct FinalistPolicy {
  int episode = 0;        // the test after this learning episode
  nlohmann::json test;    // its test (as report.json's tests list them)
  nlohmann::json retest;  // its entry of report.json's retest (null: none there)
  nlohmann::json policy;  // the policy file
};

// the finalists of DIR's newest run, best tested first. Throws ConfigError naming DIR (bad
// input: no finished run there, a run without re-tested finalists) or db::DbError (a database
// it cannot read)
std::vector<FinalistPolicy> finalist_policies(const std::string& dir);

}  // namespace bipedlab
