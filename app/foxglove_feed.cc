#include "app/foxglove_feed.h"

#include <chrono>

#include "net/convert.h"
#include "net/foxglove.pb.h"
#include "rec/foxglove_messages.h"
#include "rec/proto_schema.h"
#include "rec/robot_frames.h"

namespace bipedlab {

namespace {

net::FoxgloveChannel proto_channel(const std::string& topic,
                                   const google::protobuf::Descriptor* d) {
  return {topic, "protobuf", d->full_name(), "protobuf", rec::file_descriptor_set(d)};
}

// the encoder's state, owned by the encode function (used on the I/O thread only)
struct Encoder {
  Encoder(const RobotDescription& r, std::shared_ptr<const RobotTree> t, bool with_truth)
      : robot(&r), tree(std::move(t)), truth(with_truth), frames(*tree) {}
  const RobotDescription* robot;
  std::shared_ptr<const RobotTree> tree;
  bool truth;
  rec::RobotFrames frames;
  rec::FoxgloveEncoder fox;
  wire::StateFrame frame;
  std::uint64_t n = 0;

  void operator()(const LoopSnapshot& s, std::vector<net::FoxgloveMessage>& out) {
    const auto now = std::chrono::system_clock::now().time_since_epoch();
    const auto t = std::uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(now).count());
    frame.Clear();
    net::fill_state(s, *robot, truth, &frame);
    out.push_back({0, t, frame.SerializeAsString()});
    const bool fixed = n++ % 100 == 0;  // the fixed links and the shapes once a second
    out.push_back({1, t, fox.transforms_proto(frames.at(frame, fixed), t)});
    if (fixed) out.push_back({2, t, rec::scene_update(*tree, t).SerializeAsString()});
  }
};

}  // namespace

FoxgloveFeed foxglove_feed(const RobotDescription& robot, std::shared_ptr<const RobotTree> tree,
                           bool truth) {
  FoxgloveFeed f;
  f.channels = {proto_channel("/state", wire::StateFrame::descriptor()),
                proto_channel("/tf", foxglove::FrameTransforms::descriptor()),
                proto_channel("/scene", foxglove::SceneUpdate::descriptor())};
  auto enc = std::make_shared<Encoder>(robot, std::move(tree), truth);
  f.encode = [enc](const LoopSnapshot& s, std::vector<net::FoxgloveMessage>& out) {
    (*enc)(s, out);
  };
  return f;
}

}  // namespace bipedlab
