// finalist_commands: `bipedlab --headless finalists DIR` — a finished run's re-tested finalists
// written as policy files (jobs/finalists.h), to walk or evaluate the actors the selection passed
// over
#pragma once

#include "core/cli.h"

namespace bipedlab {

int cmd_finalists(const Args& args);

}  // namespace bipedlab
