// foxglove_messages: the MCAP export's Foxglove messages — foxglove.FrameTransforms of a frame
// and foxglove.SceneUpdate of the robot's shapes (one entity per link, locked to its frame) —
// as protobuf (net/proto/foxglove.proto) or as JSON with their JSON Schemas
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/robot_tree.h"
#include "net/foxglove.pb.h"
#include "rec/robot_frames.h"

namespace bipedlab::rec {

class FoxgloveEncoder {
 public:
  // the serialized foxglove.FrameTransforms, every transform stamped `t_ns`
  const std::string& transforms_proto(const std::vector<FrameTf>& tfs, std::uint64_t t_ns);
  static nlohmann::json transforms_json(const std::vector<FrameTf>& tfs, std::uint64_t t_ns);

 private:
  foxglove::FrameTransforms msg_;
  std::string bytes_;
};

foxglove::SceneUpdate scene_update(const RobotTree& tree, std::uint64_t t_ns);
nlohmann::json scene_json(const RobotTree& tree, std::uint64_t t_ns);

// the JSON Schemas of the JSON encoding's foxglove.FrameTransforms and foxglove.SceneUpdate
nlohmann::json transforms_json_schema();
nlohmann::json scene_json_schema();

}  // namespace bipedlab::rec
