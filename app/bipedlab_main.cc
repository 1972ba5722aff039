// bipedlab: the desktop application of a supervised session (ui/, Qt); `--headless` runs its
// jobs from the command line without a display (no QApplication is made on that path).
#include <iostream>
#include <memory>

#include "app/command_help.h"
#include "app/fall_commands.h"
#include "app/finalist_commands.h"
#include "app/identify_commands.h"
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

// "unknown command 'X' (expected one of: probe, fit-ip, ...)"
std::string unknown_command(const std::string& cmd) {
  std::string list;
  for (const CommandHelp& c : headless_commands())
    list += (list.empty() ? "" : ", ") + std::string(c.name);
  return "unknown command '" + cmd + "' (expected one of: " + list + ")";
}

// --help: the program's, or with --headless COMMAND that command's; an unknown command is bad
// input whatever follows it
int help(const Args& args) {
  if (!args.flag("headless") || args.positional().empty()) {
    std::cout << program_usage();
    return 0;
  }
  const CommandHelp* c = find_command(args.positional()[0]);
  if (!c) throw UsageError(unknown_command(args.positional()[0]));
  std::cout << command_usage(*c);
  return 0;
}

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
  spec.tls = tls_arg(args);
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
  if (args.has("tls"))
    throw UsageError(
        "--tls: an option of --headless commands (the window reaches a resident with TLS unless "
        "it is on loopback)");
  return ui::run_gui(argc, argv, o);
}
}  // namespace

int main(int argc, char** argv) {
  try {
    Args args(argc, argv,
              {"headless", "json", "help", "stats", "quiet", "gait-mode", "force", "realtime",
               "override-estimator", "no-baseline"},
              {"key",
               "tls",
               "report",
               "seconds",
               "screenshot",
               "after",
               "connect",
               "series",
               "experiment",
               "out",
               "cycles",
               "state",
               "dataset",
               "method",
               "hidden",
               "mse",
               "max-epochs",
               "max-seconds",
               "lr",
               "kp",
               "kv",
               "policy",
               "duration",
               "seed",
               "hold",
               "hold-at",
               "hold-for",
               "gait",
               "horizon",
               "runs",
               "augment",
               "noise",
               "csv",
               "mcap",
               "mode",
               "estimator",
               "record",
               "resume",
               "checkpoint-every",
               "replay",
               "suite",
               "robots",
               "threads",
               "mcap-encoding",
               "mcap-compression",
               "params",
               "routine",
               "sim-config",
               "evaluations",
               "plot",
               "overlay",
               "operator-command",
               "protection",
               "side",
               "motions"});
    if (args.flag("help")) return help(args);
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
    if (cmd == "finalists") return cmd_finalists(args);
    if (cmd == "experiment") return cmd_experiment(args);
    if (cmd == "record") return cmd_record(args);
    if (cmd == "export") return cmd_export(args);
    if (cmd == "replay-estimator") return cmd_replay_estimator(args);
    if (cmd == "log-info") return cmd_log_info(args);
    if (cmd == "config-keys") return cmd_config_keys(args);
    if (cmd == "falls") return cmd_falls(args);
    if (cmd == "getup") return cmd_getup(args);
    if (cmd == "identify-routine") return cmd_identify_routine(args);
    if (cmd == "identify")
      return cmd_identify(args,
                          [](const PlotSpec& spec, const std::string& path, std::string* why) {
                            return ui::save_plot_png(spec, path, why);
                          });
    if (cmd == "sweep")
      return cmd_sweep(args, [](const PlotSpec& spec, const std::string& path, std::string* why) {
        return ui::save_plot_png(spec, path, why);
      });
    throw UsageError(unknown_command(cmd));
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
