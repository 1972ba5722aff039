// export: a session log to the ecosystem's tools — CSV with PlotJuggler-style column names
// (one row per StateFrame) and MCAP (rec/export_mcap.cc: protobuf or JSON channels, zstd
// chunks, indexes, the robot's transforms and shapes) that Foxglove opens
// (docs/session-log.md lists the columns and channels).
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/robot_tree.h"
#include "net/bipedlab.pb.h"
#include "rec/mcap.h"
#include "rec/session_log.h"

namespace bipedlab::rec {

struct ExportResult {
  std::uint64_t records = 0;     // valid records read from the log
  std::uint64_t frames = 0;      // StateFrames among them (CSV rows)
  std::uint64_t bad_frames = 0;  // state records whose payload did not parse (skipped)
  std::uint64_t messages = 0;    // MCAP messages written
  std::map<std::string, std::uint64_t> per_channel;  // MCAP: topic → messages
  LogStop stop;  // where the log ended (stop.clean: a whole log)
  std::uint64_t log_size = 0;
  nlohmann::json to_json() const;
};

// joint names of a log: the header's "joints", else the canonical names
std::vector<std::string> log_joint_names(const LogHeader& header);

// the CSV's columns for a log whose frames do (or do not) carry the ground truth
std::vector<std::string> csv_columns(const std::vector<std::string>& joints, bool truth);

// read the log to its end (or its first bad record) and write the CSV; throws
// std::runtime_error when the output cannot be written
ExportResult export_csv(LogReader& log, const std::string& out_path);
struct McapExportOptions {
  std::string encoding = "protobuf";  // "protobuf" (the wire messages) or "json"
  McapOptions mcap;                   // chunk compression and size
  // the robot: /tf (foxglove.FrameTransforms) of every frame and /scene (foxglove.SceneUpdate)
  // when set; its URDF (when not empty) as the attachment robot.urdf
  const RobotTree* robot = nullptr;
  std::string urdf;
  int fixed_tf_every = 100;  // frames between two repeats of the fixed links' transforms
};

// the same into an MCAP file; JSON channels and their JSON Schemas are in mcap_schemas(); throws
// std::invalid_argument for an encoding or compression it does not know, std::runtime_error
// when the output cannot be written
ExportResult export_mcap(LogReader& log, const std::string& out_path,
                         const McapExportOptions& options = {});

// "mode", "joint_targets", ... of a command record type ("" for other types)
std::string command_name(std::uint8_t type);
// a command record's protobuf as JSON (protobuf's JSON mapping); null when it does not parse
nlohmann::json command_json(const LogRecord& r);

// topic → JSON Schema of the MCAP export's channels
std::map<std::string, nlohmann::json> mcap_schemas(const std::vector<std::string>& joints);
// the JSON messages of one frame, topic → message (/servos, /imu, /touch, /estimate, /truth
// when present, /status)
std::map<std::string, nlohmann::json> frame_messages(const wire::StateFrame& f,
                                                     const std::vector<std::string>& joints);

}  // namespace bipedlab::rec
