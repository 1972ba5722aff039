// command_output: the headless commands' progress lines on stderr and their number format
#pragma once

#include <cstdio>
#include <iostream>
#include <string>

#include "core/cli.h"

namespace bipedlab {

// one progress line "bipedlab: LINE" on stderr, unless --quiet
inline void say(const Args& args, const std::string& line) {
  if (!args.flag("quiet")) std::cerr << "bipedlab: " << line << std::endl;
}

// v with `digits` decimals
inline std::string fmt(double v, int digits = 3) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

}  // namespace bipedlab
