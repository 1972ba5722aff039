// bipedlab: the desktop application of a supervised session; `--headless` runs its jobs from
// the command line (the desktop window comes with the app's issue).
#include <iostream>
#include <memory>

#include "app/embedded_robot.h"
#include "app/probe.h"
#include "core/cli.h"
#include "core/config.h"
#include "net/auth.h"

using namespace bipedlab;

namespace {
const char* kUsage = R"(usage: bipedlab --headless COMMAND [options]

Commands:
  probe [HOST:PORT]   observe a resident's state stream: rate, period jitter, dropped frames,
                      latency; without HOST:PORT, an embedded simulated robot is started
      --seconds N     how long to observe (default 5)

Options of every command:
  --key FILE          shared key file (default: ~/.config/bipedlab/key, created if missing)
  --report FILE       write the JSON report to FILE
  --json              print the JSON report on stdout as the last line
Exit status: 0 done, 1 runtime failure, 2 bad input.
)";

std::string load_key(const Args& args) {
  try {
    if (args.has("key")) return net::load_key(args.str("key", ""));
    return net::load_or_create_key(net::default_key_path());
  } catch (const std::exception& e) {
    throw UsageError(std::string("--key: ") + e.what());
  }
}

int cmd_probe(const Args& args) {
  const double seconds = args.number("seconds", 5.0, 0.1, 86400.0);
  net::ClientOptions opts;
  opts.key = load_key(args);
  opts.name = "bipedlab-probe";
  std::unique_ptr<EmbeddedRobot> embedded;
  if (args.positional().size() >= 2) {
    if (!net::parse_host_port(args.positional()[1], opts.host, opts.port))
      throw UsageError("probe: expected HOST:PORT, got '" + args.positional()[1] + "'");
  } else {
    embedded = std::make_unique<EmbeddedRobot>(opts.key, false);
    opts.port = embedded->port();
    std::cerr << "probe: started an embedded simulated robot on 127.0.0.1:" << opts.port
              << std::endl;
  }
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
}  // namespace

int main(int argc, char** argv) {
  try {
    Args args(argc, argv, {"headless", "json", "help"}, {"key", "report", "seconds"});
    if (args.flag("help")) {
      std::cout << kUsage;
      return 0;
    }
    if (!args.flag("headless"))
      throw UsageError("the desktop window is not built yet: use --headless COMMAND (see --help)");
    if (args.positional().empty()) throw UsageError("--headless needs a command (see --help)");
    const std::string& cmd = args.positional()[0];
    if (cmd == "probe") return cmd_probe(args);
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
