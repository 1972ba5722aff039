// identify_commands: `bipedlab --headless identify-routine` (record the identification routine
// on a robot) and `bipedlab --headless identify LOG` (fit the simulator to it), docs/identify.md;
// each with --report FILE / --json; bad input exits 2 with one line on stderr.
#pragma once

#include "core/cli.h"
#include "jobs/experiment_output.h"

namespace bipedlab {

int cmd_identify_routine(const Args& args);
int cmd_identify(const Args& args, const PlotWriter& png);

}  // namespace bipedlab
