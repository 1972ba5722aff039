#include "app/command_help.h"

namespace bipedlab {

namespace {

const char* kHead = R"(usage: bipedlab [--connect HOST:PORT] [--key FILE]     the desktop window
       bipedlab --screenshot FILE.png [--after S]          a PNG of the window, then exit
       bipedlab --screenshot FILE.png --experiment CONFIG [--out DIR]
                                                           the experiment panel after a run
       bipedlab --replay FILE.blog [--screenshot F.png [--after S]]
                                                           replay a session log (S s into it)
       bipedlab --headless COMMAND [options]               jobs without a display
       bipedlab --headless COMMAND --help                  one command's options and an example

The desktop window operates the robot in a supervised session: connection, modes (F5 relax,
F6 home, F7 stand, F8 walk, Esc STOP from anywhere), servo table, live plots and a 3D view.
Without --connect it uses the saved address; an empty address starts the embedded simulated
robot. --screenshot starts the embedded robot, walks it for --after seconds (default 3) and
writes the whole window to FILE.png (needs a display: e.g. xvfb-run -a); with --stats it
prints the GUI thread's figures as JSON on stdout (CPU share, 3D frame rate, replot rate),
--series KEY,KEY,... chooses the plotted series (e.g. q/l_knee,gyro/x).
)";

const char* kRobotNote =
    R"(  fit-ip, walk and experiment use an embedded simulated robot in lockstep (--seed N, default
  1; --estimator FILE: its estimator config, default resources/robot/estimator.json;
  --realtime: in real time at 100 Hz, where the experiment's learner optimises in its own
  thread beside the control loop), or the resident at --connect HOST:PORT (real time unless it
  runs --lockstep); --gait FILE, --quiet; --sim-config FILE: the embedded robot's sim.json or a
  merge patch on it (e.g. identify --overlay's fit of your robot);
  the embedded robot's IMU is calibrated first (54 s of robot time); --record FILE.blog records
  the session (frames, commands, episode markers: docs/session-log.md);
  a robot without simulator resets (a real one, a resident --as-hardware) is stood up by its
  operator, asked before each episode and after each fall on the terminal, or by
  --operator-command CMD (run at each prompt; exit 0 continues: docs/operator.md)
)";

const char* kLogNote =
    R"(  A log cut short by a crash is read to its last whole record: one warning line says where it
  stops, and the command goes on with the valid part (exit 0).
)";

const char* kOptions = R"(
Options of every command:
  --key FILE          shared key file (default: ~/.config/bipedlab/key, created if missing)
  --tls auto|on|off   how a resident is reached (--connect, probe HOST:PORT): TLS 1.3 keyed by
                      the key file unless its address is loopback (auto), always (on: a resident
                      started with --tls on), never (off); docs/protocol.md
  --report FILE       write the JSON report to FILE
  --json              print the JSON report on stdout as the last line
Exit status: 0 done, 1 runtime failure, 2 bad input.
)";

const std::vector<CommandHelp> kCommands = {
    {"probe",
     R"(  probe [HOST:PORT]   observe a resident's state stream: rate, period jitter, dropped frames,
                      latency; without HOST:PORT, an embedded simulated robot is started
      --seconds N     how long to observe (default 5)
)",
     "bipedlab --headless probe 127.0.0.1:7000 --seconds 10 --json"},
    {"fit-ip",
     R"(  fit-ip --out DIR    record the initial gait, fit the inverse-prediction policy (thesis §5.3)
                      and write DIR/dataset.json, policy.json, fit.json, mse.csv/png,
                      pca.csv/png; a policy that misses the MSE target never replaces one
                      already in DIR (it goes to policy.unconverged.json)
      --cycles N      walking cycles recorded per run (default 3)  --runs N (3)
      --state reduced|full  reduced (default): x_r of eq. 5.4, 21 features; full: the 47-dim state
      --dataset FILE  fit on a recorded dataset instead of recording
      --horizon K     fit u_{t+K} = g(x_t) (τ of thesis §3.2; default 2; 1: eq. 5.4)
      --augment N --noise S  N noisy copies of each state, noise S × the feature's std (4, 0.1)
      --method rprop|adam  --hidden N (100)  --mse X (1 servo unit²)  --max-epochs N
      --max-seconds S --lr X (adam)  --kp X --kv X (PD attractor of eq. 5.10; 0: off)
)",
     "bipedlab --headless fit-ip --out out/fit --cycles 3 --runs 3", true},
    {"walk", R"(  walk --policy FILE  walk with a policy in external mode and measure the speed
      --gait-mode     walk the initial gait instead (the resident's gait mode)
      --duration S    seconds of walking (default 60)
      --runs N        walk N times (1-100), walk k from --seed + k·2^32: the report's speed_cm_s
                      is the mean over the walks, speed_sd_cm_s their spread, falls and
                      distance_m summed, walks[] each walk
      --hold BODY     sim: hold BODY (e.g. l_foot) for --hold-for S (1) at --hold-at S (10)
      a policy walks with the estimator it learned with (kept in the file); --estimator FILE
      with another is refused unless --override-estimator
)",
     "bipedlab --headless walk --policy out/run/policy_optimized.json --duration 60 --runs 5",
     true},
    {"evaluate",
     R"(  evaluate --policy FILE | --gait-mode   walk over simulated robots × an evaluation suite's
                      conditions (sim config overlays: friction, masses, servos, battery,
                      calibration offsets, IMU biases, pushes; walks of 10, 60, 300 s) and
                      report per condition speed ± s.e., falls per walking hour, walks without
                      a fall, time to first fall, heading and lateral drift, cost of transport
      --suite FILE    the suite (default resources/eval/robustness.json)
      --robots N      robots (seeds --seed, --seed + 1, ...; default: the suite's)
      --threads N     walks at once (default 2)   --no-baseline: not the initial gait beside
      --out DIR       DIR/evaluation.json, evaluation.csv, evaluation.png
)",
     "bipedlab --headless evaluate --policy out/run/policy_optimized.json --robots 10 --out "
     "out/eval"},
    {"finalists",
     R"(  finalists DIR       a finished run's re-tested finalists as policy files: DIR/finalists/
                      policy_epN.json (the run's policy_optimized.json with finalist N's actor),
                      to walk or evaluate the actors the selection passed over; --out OUTDIR
)",
     "bipedlab --headless finalists out/run --json"},
    {"experiment",
     R"(  experiment FILE --out DIR   the whole pipeline (thesis §5.2-5.5): record, fit, check, learn
                      (actor-critic with experience replay), evaluate 10 s and 60 s walks; writes
                      DIR/report.json, episodes.csv, learning_curve.png, before_after.png,
                      pca.png, policy_initial.json, policy_optimized.json and DIR/experiment.db
                      (runs, episodes, checkpoints: docs/experiment-db.md); configs:
                      resources/experiments/*.json; --force overwrites a previous run in DIR,
                      --seed N overrides the config's
      --checkpoint-every S  a checkpoint after an episode once S seconds of wall clock have
                      passed since the previous one (default 5; 0: after every episode); the
                      first and the learning's last are always written; the results do not
                      depend on it, a crash loses at most S seconds and the interrupted episode
  experiment --resume DIR [FILE]   continue DIR's interrupted run from its last checkpoint on
                      a fresh robot (lost: the episodes since it); FILE and --seed, when given,
                      must equal the stored ones; --checkpoint-every S as above
)",
     "bipedlab --headless experiment resources/experiments/quick.json --out out/quick --seed 1",
     true},
    {"config-keys",
     R"(  config-keys         every key of an experiment config with its type, range, default and
                      meaning, as a Markdown table (--json: as a report)
)",
     "bipedlab --headless config-keys > keys.md"},
    {"record",
     R"(  record --out FILE.blog  record a session: every StateFrame, the commands sent, mode changes
      --duration S    seconds of robot time (default 10)
      --mode M        none|relax|home|stand|gait|stop|calibrate: the mode to command (default
                      gait on the embedded robot; none with --connect: observe only)
      --connect HOST:PORT  a resident (default: an embedded simulated robot, lockstep, --seed N)
      --realtime      the embedded robot in real time instead of lockstep
)",
     "bipedlab --headless record --out walk.blog --duration 20 --mode gait"},
    {"export",
     R"(  export LOG --csv FILE.csv | --mcap FILE.mcap   CSV (one row per frame, PlotJuggler column
                      names) and/or MCAP for Foxglove: indexed zstd chunks, the robot's
                      transforms and shapes (/tf, /scene) and its URDF (docs/session-log.md)
      --mcap-encoding E   protobuf (the wire messages, default) or json
      --mcap-compression C  zstd (default) or none
)",
     "bipedlab --headless export walk.blog --csv walk.csv --mcap walk.mcap"},
    {"replay-estimator",
     R"(  replay-estimator LOG  re-run the estimator over the log's raw sensor data and compare with the
                      recorded estimates (and the ground truth if logged); --estimator FILE
)",
     "bipedlab --headless replay-estimator walk.blog --estimator "
     "resources/robot/estimator-rolling.json --json"},
    {"log-info", R"(  log-info LOG        the log's header, record counts and where it ends
)",
     "bipedlab --headless log-info walk.blog"},
    {"falls",
     R"(  falls               push the embedded simulated robot over (standing and walking, forward,
                      left, back, right: 12-20 N on the torso for 0.1 s) and measure the servo
                      loads and joint speeds of the impact with and without the fall protection
                      (docs/falls.md)
      --runs N        falls per setting (default 10)  --seed N (1)
      --protection on|off|both  which settings (default both)
)",
     "bipedlab --headless falls --runs 10 --seed 1 --json"},
    {"getup",
     R"(  getup               push the standing embedded simulated robot forward or backward, let it
                      settle, run the getup mode and judge it on the ground truth (upright within
                      10°, both feet down for 1 s): the success rate per side (docs/falls.md)
      --runs N        tries per side (default 10)  --seed N (1)
      --side front|back|both  which falls (default both)
      --motions DIR   getup_front.json and getup_back.json from DIR (default resources/motions)
)",
     "bipedlab --headless getup --runs 10 --seed 1 --side both"},
    {"identify-routine",
     R"(  identify-routine --out FILE.blog  record the identification routine (a hold, arm steps and
                      sweeps in the air, squats and sways, steps of the gait: 19 s) for identify
      --routine FILE  the routine (default resources/identify/routine.json)
      --connect HOST:PORT  a resident (default: an embedded simulated robot, lockstep, --seed N)
      --sim-config FILE  the embedded robot's sim.json, or a merge patch on it
      --realtime      the embedded robot in real time instead of lockstep
)",
     "bipedlab --headless identify-routine --out routine.blog"},
    {"identify",
     R"(  identify LOG        fit the simulator's parameters to a recorded routine: replay its servo
                      commands on the sim, CMA-ES on the residuals of joint positions, loads,
                      speeds, IMU and touch; standard errors, poorly determined parameters said
                      (docs/identify.md)
      --params LIST   of strength_scale, strength_arms|hips|knees|ankles (a joint group's, on
                      top of strength_scale), compliance_slope, punch, speed_lag_s,
                      friction_scale, mass_scale, joint_damping_scale, joint_friction_scale
                      (the gears' losses), overload_time_s (default strength_scale,
                      compliance_slope,speed_lag_s,friction_scale,mass_scale)
      --out FILE      the whole sim.json with the fitted values (bipedlab-resident --sim-config)
      --overlay FILE  only the fitted values, a merge patch on sim.json (an evaluation condition)
      --plot FILE.png recorded vs simulated joint traces   --sim-config FILE: the start values
      --threads N     simulations at once (default 2)   --evaluations N (default 240)
      --routine FILE  the routine the log was recorded with
)",
     "bipedlab --headless identify routine.blog --out sim-fit.json --json"},
    {"sweep",
     R"(  sweep FILE --out DIR  the configurations × seeds of a sweep file, as experiments, across the
                      Open MPI ranks: mpirun -np N bipedlab --headless sweep FILE --out DIR
                      (as root add --allow-run-as-root); rank 0 hands out the jobs and writes
                      DIR/runs/CONFIG/seed-K/ (an experiment's files), DIR/sweep.json (mean ±
                      std per configuration) and DIR/sweep.png, sweep_improvement.png;
                      --force overwrites a previous sweep in DIR, --quiet (docs/sweep.md)
)",
     "mpirun -np 2 bipedlab --headless sweep resources/sweeps/archive/twelfth_round.json --out "
     "out/sweep"},
};

bool is_log_command(const std::string& n) {
  return n == "export" || n == "replay-estimator" || n == "log-info";
}

}  // namespace

const std::vector<CommandHelp>& headless_commands() { return kCommands; }

const CommandHelp* find_command(const std::string& name) {
  for (const CommandHelp& c : kCommands)
    if (name == c.name) return &c;
  return nullptr;
}

std::string program_usage() {
  std::string s = std::string(kHead) + "\nCommands:\n";
  for (const CommandHelp& c : kCommands) {
    s += c.text;
    if (std::string(c.name) == "experiment") s += kRobotNote;
    if (std::string(c.name) == "log-info") s += kLogNote;
  }
  return s + kOptions;
}

std::string command_usage(const CommandHelp& c) {
  std::string s = "usage: bipedlab --headless " + std::string(c.name) + " ...\n\n" + c.text;
  if (c.robot) s += "\nThe robot:\n" + std::string(kRobotNote);
  if (is_log_command(c.name)) s += "\n" + std::string(kLogNote);
  s += "\nExample:\n  " + std::string(c.example) + "\n";
  return s + kOptions;
}

}  // namespace bipedlab
