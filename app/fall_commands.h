// fall_commands: `bipedlab --headless falls` (seeded pushes of the simulated robot: servo loads
// and joint speeds of its falls with and without the fall protection) and `bipedlab --headless
// getup` (the get-up motions' success rate per side), docs/falls.md; each prints a table, writes
// --report FILE, prints the report as the last stdout line with --json; bad input exits 2.
#pragma once

#include "core/cli.h"

namespace bipedlab {

int cmd_falls(const Args& args);
int cmd_getup(const Args& args);

}  // namespace bipedlab
