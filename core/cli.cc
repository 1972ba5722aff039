#include "core/cli.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>

namespace bipedlab {

Args::Args(int argc, char** argv, const std::set<std::string>& flags,
           const std::set<std::string>& options) {
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) != 0 || a.size() <= 2) {
      positional_.push_back(a);
      continue;
    }
    std::string name = a.substr(2), value;
    bool inline_value = false;
    auto eq = name.find('=');
    if (eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      inline_value = true;
    }
    if (flags.count(name)) {
      if (inline_value) throw UsageError("--" + name + ": takes no value");
      flags_.insert(name);
    } else if (options.count(name)) {
      if (!inline_value) {
        if (i + 1 >= argc) throw UsageError("--" + name + ": missing value");
        value = argv[++i];
      }
      values_[name] = value;
    } else {
      throw UsageError("unknown option --" + name + " (see --help)");
    }
  }
}

std::string Args::str(const std::string& name, const std::string& fallback) const {
  auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second;
}

double Args::number(const std::string& name, double fallback, double lo, double hi) const {
  auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  const char* s = it->second.c_str();
  char* end = nullptr;
  errno = 0;
  double v = std::strtod(s, &end);
  if (end == s || *end != '\0' || errno == ERANGE || !std::isfinite(v))
    throw UsageError("--" + name + ": expected a number, got '" + it->second + "'");
  if (v < lo || v > hi) {
    std::ostringstream m;
    m << "--" << name << ": expected a number in [" << lo << ", " << hi << "], got " << v;
    throw UsageError(m.str());
  }
  return v;
}

long long Args::integer(const std::string& name, long long fallback, long long lo,
                        long long hi) const {
  auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  const char* s = it->second.c_str();
  char* end = nullptr;
  errno = 0;
  long long v = std::strtoll(s, &end, 10);
  if (end == s || *end != '\0' || errno == ERANGE)
    throw UsageError("--" + name + ": expected an integer, got '" + it->second + "'");
  if (v < lo || v > hi)
    throw UsageError("--" + name + ": expected an integer in [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "], got " + std::to_string(v));
  return v;
}

std::string Args::choice(const std::string& name, const std::string& fallback,
                         const std::vector<std::string>& options) const {
  std::string v = str(name, fallback);
  std::string list;
  for (const auto& o : options) {
    if (o == v) return v;
    list += (list.empty() ? "" : ", ") + o;
  }
  throw UsageError("--" + name + ": unknown value '" + v + "' (expected one of: " + list + ")");
}

void emit_report(const nlohmann::json& report, const Args& args) {
  if (args.has("report")) {
    std::string path = args.str("report", "");
    std::string tmp = path + ".tmp";
    {
      std::ofstream out(tmp, std::ios::trunc);
      if (!out) throw std::runtime_error(path + ": cannot write the report");
      out << report.dump(2) << "\n";
      if (!out) throw std::runtime_error(path + ": cannot write the report");
    }
    // atomic replace: a reader never sees half a report
    if (std::rename(tmp.c_str(), path.c_str()) != 0)
      throw std::runtime_error(path + ": cannot write the report");
  }
  if (args.flag("json")) std::cout << report.dump() << std::endl;
}

}  // namespace bipedlab
