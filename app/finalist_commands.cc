#include "app/finalist_commands.h"

#include <filesystem>
#include <fstream>

#include "app/command_output.h"
#include "jobs/finalists.h"

namespace bipedlab {

namespace {

// "ep 90: tested 8.04 cm/s; re-tests 7.97, 7.21 cm/s, fell" (what the report says of it)
std::string describe(const FinalistPolicy& f) {
  std::string s = "ep " + std::to_string(f.episode) + ": tested " +
                  fmt(f.test.value("speed_cm_s", 0.0), 2) + " cm/s";
  if (f.retest.is_null()) return s + " (no re-test in report.json)";
  s += "; re-tests";
  const char* sep = " ";
  for (const auto& v : f.retest.value("speeds_cm_s", nlohmann::json::array())) {
    s += sep + fmt(v.get<double>(), 2);
    sep = ", ";
  }
  return s + " cm/s" + (f.retest.value("fell", false) ? ", fell" : "");
}

void write_policy(const nlohmann::json& policy, const std::string& path) {
  std::ofstream o(path);
  o << policy.dump() << "\n";
  if (!o) throw std::runtime_error(path + ": cannot write");
}

}  // namespace

int cmd_finalists(const Args& args) {
  if (args.positional().size() != 2)
    throw UsageError("finalists: expected one run directory (an experiment's --out)");
  const std::string dir = args.positional()[1];
  const std::vector<FinalistPolicy> fs = finalist_policies(dir);  // ConfigError: exit 2
  const std::string out = args.str("out", dir + "/finalists");
  std::filesystem::create_directories(out);
  nlohmann::json report = {{"command", "finalists"}, {"dir", dir}, {"out", out}};
  report["finalists"] = nlohmann::json::array();
  for (const FinalistPolicy& f : fs) {
    const std::string path = out + "/policy_ep" + std::to_string(f.episode) + ".json";
    write_policy(f.policy, path);
    say(args, describe(f) + " -> " + path);
    report["finalists"].push_back(
        {{"episode", f.episode}, {"policy", path}, {"test", f.test}, {"retest", f.retest}});
  }
  emit_report(report, args);
  return 0;
}

}  // namespace bipedlab
