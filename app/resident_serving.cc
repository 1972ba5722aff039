#include "app/resident_serving.h"

#include <chrono>
#include <iostream>
#include <thread>

#include "core/config.h"
#include "core/realtime.h"
#include "net/auth.h"

namespace bipedlab {

net::ServerConfig server_config(const Args& args, bool lockstep) {
  net::ServerConfig scfg;
  scfg.address = args.str("listen", "127.0.0.1");
  scfg.port = static_cast<std::uint16_t>(args.integer("port", 7450, 0, 65535));
  scfg.lockstep = lockstep;
  const std::string tls = args.choice("tls", "auto", {"auto", "on", "off"});
  scfg.insecure = args.flag("insecure");
  if (scfg.insecure && tls == "on") throw UsageError("--insecure: not with --tls on");
  scfg.tls = tls == "on"                     ? net::TlsMode::kOn
             : tls == "off" || scfg.insecure ? net::TlsMode::kOff
                                             : net::TlsMode::kAuto;
  scfg.log = [](const std::string& line) { std::cerr << "resident: " << line << std::endl; };
  const std::string key_path = args.str("key", net::default_key_path());
  bool created = false;
  try {
    scfg.key =
        args.has("key") ? net::load_key(key_path) : net::load_or_create_key(key_path, &created);
  } catch (const std::exception& e) {
    throw UsageError(std::string("--key: ") + e.what());
  }
  if (created) std::cerr << "resident: created a new key file " << key_path << std::endl;
  return scfg;
}

namespace {
// the default CPU of the real-time threads: the last one, when there are two or more (the loop
// hands each step to the sender: on one CPU, without a wake-up across CPUs or a migration)
int default_rt_cpu() {
  const unsigned n = std::thread::hardware_concurrency();
  return n >= 2 ? static_cast<int>(n) - 1 : -1;
}
}  // namespace

RealtimeSetup::RealtimeSetup(const Args& args, bool lockstep)
    : priority_(static_cast<int>(args.integer("rt-priority", 40, 0, 98))),
      cpu_(static_cast<int>(
          args.integer("rt-cpu", priority_ > 0 ? default_rt_cpu() : -1, -1, 1023))),
      lockstep_(lockstep) {}

void RealtimeSetup::install(ResidentLoop& loop, net::ServerConfig& cfg) {
  // lockstep has no loop thread and no period to hold
  if (lockstep_ || (priority_ == 0 && cpu_ < 0)) return;
  installed_ = true;
  if (priority_ > 0) memory_ = lock_memory();
  const int prio = priority_, cpu = cpu_;
  loop.set_thread_start(
      [this, prio, cpu] { loop_got_.set_value(make_thread_realtime(prio, cpu)); });
  cfg.on_io_thread = [this, prio, cpu] {
    sender_got_.set_value(make_thread_realtime(prio > 1 ? prio - 1 : prio, cpu));
  };
}

std::string RealtimeSetup::summary() {
  if (lockstep_) return "real-time: none in lockstep (no loop thread, no period)";
  if (!installed_) return "real-time: off (--rt-priority 0): normal scheduling";
  auto get = [](std::promise<std::string>& p) {
    auto f = p.get_future();
    return f.wait_for(std::chrono::seconds(1)) == std::future_status::ready ? f.get()
                                                                            : "not started";
  };
  std::string line = "real-time: control loop " + get(loop_got_) + ", sender " + get(sender_got_);
  if (priority_ > 0)
    line += memory_.empty() ? ", memory locked" : ", memory not locked (mlockall: " + memory_ + ")";
  return line;
}

}  // namespace bipedlab
