// identify_output: what a fit (jobs/identify.h) is shown and saved as — a parameter's values as
// text, the whole sim.json with the fitted values (`identify --out`), the recorded-vs-simulated
// traces (`identify --plot`). Shared by the headless command and the desktop app.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "core/plot_spec.h"
#include "core/robot.h"
#include "jobs/identify.h"

namespace bipedlab {

// a value with 4 decimals ("0.0800")
std::string ident_value_text(double v);
// "0.0800 ± 0.0050", "0.0800 ± inf"
std::string ident_fitted_text(const FittedParam& p);

// the whole sim.json (resources/robot/sim.json, `base_overlay` on it) with the fitted values; its
// comment lists each value ± its half-width (the resident's --sim-config takes it as it is)
nlohmann::json fitted_sim_file(const nlohmann::json& base_overlay, const IdentifyResult& r,
                               const std::string& log);

// recorded and simulated (at the start values and at the fit) angles of the left elbow and knee
// over the routine's frames
PlotSpec identify_trace_plot(const IdentifyLog& log, const IdentifyResult& r,
                             const RobotDescription& robot);

}  // namespace bipedlab
