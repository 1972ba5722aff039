// bipedlab: the desktop application of a supervised session (ui/, Qt); `--headless` runs its
// jobs from the command line without a display (no QApplication is made on that path).
#include <iostream>
#include <memory>

#include "app/policy_commands.h"
#include "app/rec_commands.h"
#include "core/cli.h"
#include "core/config.h"
#include "jobs/experiment_config.h"
#include "jobs/open_robot.h"
#include "jobs/probe.h"
#include "jobs/sweep.h"
#include "net/auth.h"
#include "net/client.h"
#include "ui/gui.h"
#include "ui/plot_png.h"

using namespace bipedlab;

namespace {
const char* kUsage = R"(usage: bipedlab [--connect HOST:PORT] [--key FILE]     the desktop window
       bipedlab --screenshot FILE.png [--after S]          a PNG of the window, then exit
       bipedlab --screenshot FILE.png --experiment CONFIG [--out DIR]
                                                           the experiment panel after a run
       bipedlab --replay FILE.blog [--screenshot F.png [--after S]]
                                                           replay a session log (S s into it)
       bipedlab --headless COMMAND [options]               jobs without a display

The desktop window operates the robot in a supervised session: connection, modes (F5 relax,
F6 home, F7 stand, F8 walk, Esc STOP from anywhere), servo table, live plots and a 3D view.
Without --connect it uses the saved address; an empty address starts the embedded simulated
robot. --screenshot starts the embedded robot, walks it for --after seconds (default 3) and
writes the whole window to FILE.png (needs a display: e.g. xvfb-run -a); with --stats it
prints the GUI thread's figures as JSON on stdout (CPU share, 3D frame rate, replot rate),
--series KEY,KEY,... chooses the plotted series (e.g. q/l_knee,gyro/x).

Commands:
  probe [HOST:PORT]   observe a resident's state stream: rate, period jitter, dropped frames,
                      latency; without HOST:PORT, an embedded simulated robot is started
      --seconds N     how long to observe (default 5)
  fit-ip --out DIR    record the initial gait, fit the inverse-prediction policy (thesis §5.3)
                      and write DIR/dataset.json, policy.json, fit.json, mse.csv/png,
                      pca.csv/png; a policy that misses the MSE target never replaces one
                      already in DIR (it goes to policy.unconverged.json)
      --cycles N      walking cycles recorded per run (default 3)  --runs N (3)   --state reduced|full (default
      reduced: x_r of eq. 5.4, 21 features; full: the 47-dim state)
      --dataset FILE  fit on a recorded dataset instead of recording
      --horizon K     fit u_{t+K} = g(x_t) (τ of thesis §3.2; default 2; 1: eq. 5.4)
      --augment N --noise S  N noisy copies of each state, noise S × the feature's std (4, 0.1)
      --method rprop|adam  --hidden N (100)  --mse X (1 servo unit²)  --max-epochs N
      --max-seconds S --lr X (adam)  --kp X --kv X (PD attractor of eq. 5.10; 0: off)
  walk --policy FILE  walk with a policy in external mode and measure the speed
      --gait-mode     walk the initial gait instead (the resident's gait mode)
      --duration S    seconds of walking (default 60)
      --runs N        walk N times (1-100), walk k from --seed + k·2^32: the report's speed_cm_s
                      is the mean over the walks, speed_sd_cm_s their spread, falls and
                      distance_m summed, walks[] each walk
      --hold BODY     sim: hold BODY (e.g. l_foot) for --hold-for S (1) at --hold-at S (10)
      a policy walks with the estimator it learned with (kept in the file); --estimator FILE
      with another is refused unless --override-estimator
  evaluate --policy FILE | --gait-mode   walk over simulated robots × an evaluation suite's
                      conditions (sim config overlays: friction, masses, servos, battery,
                      calibration offsets, IMU biases, pushes; walks of 10, 60, 300 s) and
                      report per condition speed ± s.e., falls per walking hour, walks without
                      a fall, time to first fall, heading and lateral drift, cost of transport
      --suite FILE    the suite (default resources/eval/robustness.json)
      --robots N      robots (seeds --seed, --seed + 1, ...; default: the suite's)
      --threads N     walks at once (default 2)   --no-baseline: not the initial gait beside
      --out DIR       DIR/evaluation.json, evaluation.csv, evaluation.png
  experiment FILE --out DIR   the whole pipeline (thesis §5.2-5.5): record, fit, check, learn
                      (actor-critic with experience replay), evaluate 10 s and 60 s walks; writes
                      DIR/report.json, episodes.csv, learning_curve.png, before_after.png,
                      pca.png, policy_initial.json, policy_optimized.json and DIR/experiment.db
                      (runs, episodes, a checkpoint after every episode: docs/experiment-db.md);
                      configs: resources/experiments/*.json; --force overwrites a previous run
                      in DIR, --seed N overrides the config's
  config-keys         every key of an experiment config with its type, range, default and
                      meaning, as a Markdown table (--json: as a report)
  experiment --resume DIR [FILE]   continue DIR's interrupted run from its last checkpoint on
                      a fresh robot (at most the interrupted episode is lost); FILE and --seed,
                      when given, must equal the stored ones
  fit-ip, walk and experiment use an embedded simulated robot in lockstep (--seed N, default 1;
  --estimator FILE: its estimator config, default resources/robot/estimator.json;
  --realtime: in real time at 100 Hz, where the experiment's learner optimises in its own
  thread beside the control loop), or the resident at --connect HOST:PORT (real time unless it
  runs --lockstep); --gait FILE, --quiet;
  the embedded robot's IMU is calibrated first (54 s of robot time); --record FILE.blog records
  the session (frames, commands, episode markers: docs/session-log.md)

Options of every command:
  --key FILE          shared key file (default: ~/.config/bipedlab/key, created if missing)
  --report FILE       write the JSON report to FILE
  --json              print the JSON report on stdout as the last line
Exit status: 0 done, 1 runtime failure, 2 bad input.
)";

int cmd_config_keys(const Args& args) {
  if (args.positional().size() > 1)
    throw UsageError("config-keys: unexpected argument '" + args.positional()[1] + "'");
  const std::vector<ConfigKeyDoc> keys = ExperimentConfig::keys();
  if (!args.flag("json")) std::cout << config_keys_markdown(keys);
  nlohmann::json report = {{"command", "config-keys"}, {"keys", nlohmann::json::array()}};
  for (const ConfigKeyDoc& k : keys)
    report["keys"].push_back({{"key", k.key},
                              {"type", k.type},
                              {"range", k.range},
                              {"default", k.fallback},
                              {"doc", k.doc}});
  emit_report(report, args);
  return 0;
}

int cmd_probe(const Args& args) {
  if (args.has("connect")) throw UsageError("probe: give the address as probe HOST:PORT");
  if (args.has("estimator"))
    throw UsageError("--estimator: not for probe (walk, fit-ip, experiment and record take it)");
  const double seconds = args.number("seconds", 5.0, 0.1, 86400.0);
  RobotSpec spec;
  spec.key = load_key_arg(args);
  spec.client_name = "bipedlab-probe";
  spec.lockstep = false;
  if (args.positional().size() >= 2) {
    spec.connect = args.positional()[1];
    std::string host;
    std::uint16_t port = 0;
    if (!net::parse_host_port(spec.connect, host, port))
      throw UsageError("probe: expected HOST:PORT, got '" + spec.connect + "'");
  }
  RobotHandle robot = start_robot(spec);
  const net::ClientOptions& opts = robot.client;
  if (robot.embedded)
    std::cerr << "probe: started an embedded simulated robot on 127.0.0.1:" << opts.port
              << std::endl;
  std::cerr << "probe: observing " << opts.host << ":" << opts.port << " for " << seconds << " s"
            << std::endl;
  ProbeResult r = probe(opts, seconds);
  if (!r.ok) {
    std::cerr << "probe: " << r.error << std::endl;
    return 1;
  }
  const auto& j = r.report;
  std::cerr << "probe: " << j["frames"] << " frames, " << j["rate_hz"].get<double>()
            << " Hz, jitter p50 " << j["jitter_p50_ms"].get<double>() << " ms p99 "
            << j["jitter_p99_ms"].get<double>() << " ms max " << j["jitter_max_ms"].get<double>()
            << " ms, dropped " << j["dropped"] << ", latency p50 "
            << j["latency_p50_ms"].get<double>() << " ms" << std::endl;
  emit_report(j, args);
  return 0;
}
// the desktop window: options checked here, before any QApplication exists
int gui(const Args& args, int argc, char** argv) {
  ui::GuiOptions o;
  o.after_s = args.number("after", 3.0, 0.1, 600.0);
  for (const char* opt : {"after", "series"})
    if (args.has(opt) && !args.has("screenshot"))
      throw UsageError(std::string("--") + opt + ": only with --screenshot");
  if (args.flag("stats") && !args.has("screenshot"))
    throw UsageError("--stats: only with --screenshot");
  o.stats = args.flag("stats");
  o.series = args.str("series", "");
  if (args.has("experiment")) {
    if (!args.has("screenshot")) throw UsageError("--experiment: only with --screenshot");
    o.experiment = args.str("experiment", "");
    if (o.experiment.empty()) throw UsageError("--experiment: expected a config file");
    o.out = args.str("out", "");
  } else if (args.has("out")) {
    throw UsageError("--out: an option of --headless commands (or of --experiment)");
  }
  if (args.has("replay")) {
    o.replay = args.str("replay", "");
    if (o.replay.empty()) throw UsageError("--replay: expected a session log file");
    if (args.has("experiment") || args.has("connect"))
      throw UsageError("--replay: not with --experiment or --connect (a replay has no robot)");
  }
  if (args.has("screenshot")) {
    o.screenshot = args.str("screenshot", "");
    if (o.screenshot.empty()) throw UsageError("--screenshot: expected a file name");
  }
  if (args.has("connect")) {
    std::string host;
    std::uint16_t port = 0;
    o.address = args.str("connect", "");
    if (!net::parse_host_port(o.address, host, port))
      throw UsageError("--connect: expected HOST:PORT, got '" + o.address + "'");
    o.have_address = true;
  }
  if (args.has("key")) {
    load_key_arg(args);  // a bad key file is bad input here too
    o.key_file = args.str("key", "");
    o.have_key_file = true;
  }
  if (args.has("report") || args.has("seconds") || args.flag("json"))
    throw UsageError("--report, --seconds and --json are options of --headless commands");
  return ui::run_gui(argc, argv, o);
}
}  // namespace

int main(int argc, char** argv) {
  try {
    Args args(argc, argv,
              {"headless", "json", "help", "stats", "quiet", "gait-mode", "force", "realtime",
               "override-estimator", "no-baseline"},
              {"key",     "report",     "seconds", "screenshot", "after",       "connect",
               "series",  "experiment", "out",     "cycles",     "state",       "dataset",
               "method",  "hidden",     "mse",     "max-epochs", "max-seconds", "lr",
               "kp",      "kv",         "policy",  "duration",   "seed",        "hold",
               "hold-at", "hold-for",   "gait",    "horizon",    "runs",        "augment",
               "noise",   "csv",        "mcap",    "mode",       "estimator",   "record",
               "resume",  "replay",     "suite",   "robots",     "threads"});
    if (args.flag("help")) {
      std::cout << kUsage << rec_commands_usage() << sweep_usage();
      return 0;
    }
    if (!args.flag("headless")) return gui(args, argc, argv);
    if (args.flag("stats")) throw UsageError("--stats: only with --screenshot");
    for (const char* o : {"screenshot", "after", "series", "experiment", "replay"})
      if (args.has(o)) throw UsageError(std::string("--") + o + ": only for the desktop window");
    if (args.positional().empty()) throw UsageError("--headless needs a command (see --help)");
    const std::string& cmd = args.positional()[0];
    if (cmd == "probe") return cmd_probe(args);
    if (cmd == "fit-ip") return cmd_fit_ip(args);
    if (cmd == "walk") return cmd_walk(args);
    if (cmd == "evaluate") return cmd_evaluate(args);
    if (cmd == "experiment") return cmd_experiment(args);
    if (cmd == "record") return cmd_record(args);
    if (cmd == "export") return cmd_export(args);
    if (cmd == "replay-estimator") return cmd_replay_estimator(args);
    if (cmd == "log-info") return cmd_log_info(args);
    if (cmd == "config-keys") return cmd_config_keys(args);
    if (cmd == "sweep")
      return cmd_sweep(args, [](const PlotSpec& spec, const std::string& path, std::string* why) {
        return ui::save_plot_png(spec, path, why);
      });
    throw UsageError("unknown command '" + cmd + "' (see --help)");
  } catch (const UsageError& e) {
    std::cerr << "bipedlab: " << e.what() << std::endl;
    return kExitBadInput;
  } catch (const ConfigError& e) {
    std::cerr << "bipedlab: " << e.what() << std::endl;
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "bipedlab: " << e.what() << std::endl;
    return 1;
  }
}
