// client_options: how a client reaches and joins a resident — shared by the streaming client
// (net/client.h) and the lockstep client (net/lockstep_client.h)
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

#include "net/tls_mode.h"

namespace bipedlab::net {

struct ClientOptions {
  std::string host = "127.0.0.1";
  std::uint16_t port = 7450;
  std::string key;            // the shared key (raw bytes)
  bool controller = false;    // ask for the controller lease (the lockstep client always does)
  bool force = false;         // take the lease from a live controller
  bool ground_truth = false;  // receive the simulator's ground truth
  bool state_stream = true;   // receive a StateFrame every control step (lockstep: never)
  bool reconnect = false;     // reconnect with backoff (0.1 s doubling to 5 s) when dropped
  // heartbeat period (the controller's watchdog needs < 0.1 s); the lockstep client sends one
  // with every step instead; 0: no heartbeats at all (only targets keep a controller alive)
  double heartbeat_s = 0.05;
  std::string name = "bipedlab-client";
  // TLS 1.3 keyed by `key` (net/tls.h): kAuto unless the resolved address is loopback (the
  // resident's own rule), kOn always (a resident started with --tls), kOff never
  TlsMode tls = TlsMode::kAuto;
};

// the clock of the clients' deadlines and of the receive times they report
using Clock = std::chrono::steady_clock;

}  // namespace bipedlab::net
