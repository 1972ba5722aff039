// identify_params: the sim parameters `identify` can fit (docs/identify.md): each with its key in
// resources/robot/sim.json, its search box, whether the file keeps it as an integer, the step
// of its uncertainty's finite differences and the tolerance within which it counts as determined.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sim/sim_config.h"

namespace bipedlab {

struct IdentParam {
  const char* name;  // "strength_scale"
  const char* path;  // its place in sim.json, a JSON pointer: "/servo/strength_scale"
  double lo, hi;     // the search box
  bool integer;      // an integer in sim.json (rounded when set)
  double fd_step;    // finite-difference step of the uncertainty
  double tolerance;  // determined when its standard error is below this
  bool relative;     // the tolerance is relative to the value (else absolute)
  const char* doc;
};

// every identifiable parameter, in the order of the report
const std::vector<IdentParam>& ident_params();
// "strength_scale,compliance_slope" → the parameters; throws UsageError on an unknown or
// repeated name (naming it and the known ones)
std::vector<IdentParam> parse_ident_params(const std::string& list);
// the default list when --params is not given
std::string default_ident_params();

double get_param(const sim::SimConfig& c, const IdentParam& p);
void set_param(sim::SimConfig& c, const IdentParam& p, double v);  // rounds an integer one
// the overlay (JSON merge patch on sim.json) setting these parameters to these values
nlohmann::json param_overlay(const std::vector<IdentParam>& ps, const std::vector<double>& v);

}  // namespace bipedlab
