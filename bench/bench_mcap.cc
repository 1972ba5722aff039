// bench_mcap: the MCAP export of a session log in each encoding and compression, against the
// baseline of the export before chunks (JSON, uncompressed, no robot transforms): bytes and
// CPU seconds per hour of session, as ratios to the baseline. bench/run records the log.
//   bench_mcap --log FILE.blog [--out DIR] [--json]
#include <sys/stat.h>

#include <cstdio>
#include <ctime>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "core/urdf.h"
#include "rec/export.h"
#include "rec/mcap_check.h"
#include "sim/mj_model.h"
#include "sim/robot_tree_mjcf.h"

using namespace bipedlab;

namespace {

struct Variant {
  const char* name;
  const char* encoding;
  const char* compression;
  bool robot;
};

double cpu_seconds() { return double(std::clock()) / CLOCKS_PER_SEC; }

std::uint64_t file_size(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? std::uint64_t(st.st_size) : 0;
}

// robot seconds from the first to the last frame of the log
double session_seconds(const std::string& log_path) {
  rec::LogReader log(log_path);
  rec::LogRecord r;
  double t0 = -1, t1 = 0;
  while (log.next(r))
    if (r.kind() == rec::RecordType::kState && std::isfinite(r.robot_time)) {
      if (t0 < 0) t0 = r.robot_time;
      t1 = r.robot_time;
    }
  return t0 < 0 ? 0.0 : t1 - t0 + 0.01;
}

}  // namespace

int main(int argc, char** argv) {
  std::string log_path, out_dir = "/tmp";
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--log" && i + 1 < argc)
      log_path = argv[++i];
    else if (a == "--out" && i + 1 < argc)
      out_dir = argv[++i];
    else if (a == "--json")
      json = true;
    else {
      std::cerr << "bench_mcap: unknown argument " << a << " (--log FILE [--out DIR] [--json])\n";
      return 2;
    }
  }
  if (log_path.empty()) {
    std::cerr << "bench_mcap: give --log FILE.blog\n";
    return 2;
  }
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  const auto model = sim::RobotModel::load(sim::RobotModel::default_path(), robot);
  const RobotTree tree = sim::robot_tree(*model);
  const std::string urdf = write_urdf(tree, model->path());
  const double hours = session_seconds(log_path) / 3600.0;
  const Variant variants[] = {{"baseline: json, uncompressed, no robot", "json", "none", false},
                              {"json, uncompressed, robot", "json", "none", true},
                              {"json, zstd, robot", "json", "zstd", true},
                              {"protobuf, uncompressed, robot", "protobuf", "none", true},
                              {"protobuf, zstd, robot (the default)", "protobuf", "zstd", true}};
  nlohmann::json report = {{"log", log_path},
                           {"log_bytes", file_size(log_path)},
                           {"session_hours", hours},
                           {"variants", nlohmann::json::array()}};
  double base_bytes = 0, base_cpu = 0;
  std::printf("%-40s %12s %10s %12s %10s %8s\n", "MCAP export", "MB/hour", "x base", "cpu s/hour",
              "x base", "valid");
  for (const Variant& v : variants) {
    rec::McapExportOptions o;
    o.encoding = v.encoding;
    o.mcap.compression = std::string(v.compression) == "none" ? "" : v.compression;
    if (v.robot) {
      o.robot = &tree;
      o.urdf = urdf;
    }
    const std::string out = out_dir + "/bench_mcap.mcap";
    rec::LogReader log(log_path);
    const double c0 = cpu_seconds();
    const rec::ExportResult r = rec::export_mcap(log, out, o);
    const double cpu = cpu_seconds() - c0;
    const double bytes = double(file_size(out));
    const bool valid = rec::check_mcap(out).ok;
    std::remove(out.c_str());
    if (base_bytes == 0) {
      base_bytes = bytes;
      base_cpu = cpu;
    }
    std::printf("%-40s %12.1f %10.3f %12.2f %10.3f %8s\n", v.name, bytes / hours / 1e6,
                bytes / base_bytes, cpu / hours, cpu / base_cpu, valid ? "yes" : "NO");
    report["variants"].push_back({{"name", v.name},
                                  {"encoding", v.encoding},
                                  {"compression", v.compression},
                                  {"robot", v.robot},
                                  {"messages", r.messages},
                                  {"bytes", bytes},
                                  {"bytes_per_hour", bytes / hours},
                                  {"cpu_seconds", cpu},
                                  {"cpu_seconds_per_hour", cpu / hours},
                                  {"bytes_ratio", bytes / base_bytes},
                                  {"cpu_ratio", cpu / base_cpu},
                                  {"valid", valid}});
  }
  std::printf("(session log: %.1f MB/hour; goals: <= 500 MB/hour and <= 10 s/hour on one core)\n",
              double(file_size(log_path)) / hours / 1e6);
  if (json) std::cout << report.dump() << std::endl;
  return 0;
}
