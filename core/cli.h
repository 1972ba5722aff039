// cli: the argument and report conventions shared by every headless command.
//   --report FILE writes the JSON report, --json prints it on stdout as the last line,
//   bad input is one line on stderr and exit status 2 (UsageError).
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace bipedlab {

// bad command-line input; the program prints what() and exits with status 2
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

constexpr int kExitBadInput = 2;

// a parsed command line: `--name value` options, `--flag` flags, positional words
class Args {
 public:
  // flags: the options that take no value; every other `--name` takes one
  Args(int argc, char** argv, const std::set<std::string>& flags,
       const std::set<std::string>& options);

  bool flag(const std::string& name) const { return flags_.count(name) > 0; }
  bool has(const std::string& name) const { return values_.count(name) > 0; }
  std::string str(const std::string& name, const std::string& fallback) const;
  double number(const std::string& name, double fallback, double lo, double hi) const;
  long long integer(const std::string& name, long long fallback, long long lo, long long hi) const;
  std::string choice(const std::string& name, const std::string& fallback,
                     const std::vector<std::string>& options) const;
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  std::map<std::string, std::string> values_;
  std::set<std::string> flags_;
  std::vector<std::string> positional_;
};

// write the report per the convention: to --report FILE (if given), and as the last stdout
// line with --json; throws std::runtime_error if the file cannot be written
void emit_report(const nlohmann::json& report, const Args& args);

}  // namespace bipedlab
