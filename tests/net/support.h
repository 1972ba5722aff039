// support: what the server tests share — a key and client options for a loopback resident
#pragma once

#include <string>

#include "net/client_options.h"

namespace bipedlab::net::test {

inline const std::string kKey(32, '\x5a');

inline ClientOptions opts(std::uint16_t port, bool controller = false) {
  ClientOptions o;
  o.port = port;
  o.key = kKey;
  o.controller = controller;
  return o;
}

}  // namespace bipedlab::net::test
