// resident_serving: what both serving residents (sim and dynamixel) take from the command line
// to serve — the server's address, key and transport security (--listen, --port, --key, --tls,
// --insecure) — and the real-time scheduling of their control loop and sender (--rt-priority,
// --rt-cpu, core/realtime.h)
#pragma once

#include <future>
#include <string>

#include "core/cli.h"
#include "core/resident_loop.h"
#include "net/server.h"

namespace bipedlab {

// the server's config from the arguments; loads (or creates) the key. UsageError on bad input,
// e.g. --insecure with --tls on
net::ServerConfig server_config(const Args& args, bool lockstep);

// SCHED_FIFO for the control loop (--rt-priority P, default 40; 0: normal scheduling) and the
// server's I/O thread, which sends the stream (P - 1), mlockall, and both on one CPU (--rt-cpu
// N; default the last CPU with real-time scheduling, -1: any)
class RealtimeSetup {
 public:
  RealtimeSetup(const Args& args, bool lockstep);
  // before loop.start() and the server's start(): the threads apply it first thing
  void install(ResidentLoop& loop, net::ServerConfig& cfg);
  // once both threads run: the one line saying what they got (waits up to 1 s for them)
  std::string summary();

 private:
  int priority_ = 0, cpu_ = -1;
  bool lockstep_ = false, installed_ = false;
  std::string memory_;
  std::promise<std::string> loop_got_, sender_got_;
};

}  // namespace bipedlab
