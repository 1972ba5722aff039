// probe: `bipedlab --headless probe [HOST:PORT]` — the state stream's rate, period jitter,
// dropped frames and latency, like `ros2 topic hz`.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "net/client.h"

namespace bipedlab {

struct ProbeResult {
  nlohmann::json report;
  bool ok = false;
  std::string error;
};

// observe a resident for `seconds` of wall clock
ProbeResult probe(const net::ClientOptions& opts, double seconds);

}  // namespace bipedlab
