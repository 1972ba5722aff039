// foxglove_feed: what the resident's Foxglove WebSocket server (--foxglove) streams — the
// channels of the MCAP export (docs/session-log.md): /state (bipedlab.wire.StateFrame),
// /tf (foxglove.FrameTransforms) and /scene (foxglove.SceneUpdate, once a second), encoded from
// the loop's snapshots on the server's I/O thread
#pragma once

#include <memory>
#include <vector>

#include "core/robot.h"
#include "core/robot_tree.h"
#include "net/foxglove_server.h"

namespace bipedlab {

struct FoxgloveFeed {
  std::vector<net::FoxgloveChannel> channels;
  net::FoxgloveEncode encode;
};

// `truth`: the frames carry the simulator's ground truth (world → torso from it)
FoxgloveFeed foxglove_feed(const RobotDescription& robot, std::shared_ptr<const RobotTree> tree,
                           bool truth);

}  // namespace bipedlab
