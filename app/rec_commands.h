// rec_commands: the headless commands of session logs (docs/session-log.md) —
//   bipedlab --headless record --out FILE.blog [--duration S] [--connect HOST:PORT]
//            [--mode none|relax|home|stand|gait|stop|calibrate] [--realtime] [--seed N]
//   bipedlab --headless export LOG [--csv FILE.csv] [--mcap FILE.mcap]
//   bipedlab --headless replay-estimator LOG [--estimator FILE]
//   bipedlab --headless log-info LOG
// each with --report FILE / --json; bad input exits 2 with one line on stderr. A log cut short
// (a crash) is not bad input: its valid part is used, one warning line says where it stops.
#pragma once

#include "core/cli.h"

namespace bipedlab {

int cmd_record(const Args& args);
int cmd_export(const Args& args);
int cmd_replay_estimator(const Args& args);
int cmd_log_info(const Args& args);

}  // namespace bipedlab
