// libFuzzer target: the frame decoder and every message decoder of the wire protocol, with
// the server's own validation of the decoded commands
#include <cstddef>
#include <cstdint>

#include "core/config.h"
#include "core/gait.h"
#include "core/robot.h"
#include "net/bipedlab.pb.h"
#include "net/convert.h"
#include "net/frame.h"

using namespace bipedlab;
using namespace bipedlab::net;

namespace {
const RobotDescription& robot() {
  static RobotDescription r = RobotDescription::load(RobotDescription::default_path());
  return r;
}

template <class M>
bool parse(const Frame& f, M& m) {
  return m.ParseFromString(f.payload);
}

void decode(const Frame& f) {
  JointVector q;
  std::string why;
  switch (f.type) {
    case MsgType::kHello: {
      wire::Hello m;
      parse(f, m);
      break;
    }
    case MsgType::kServerInfo: {
      wire::ServerInfo m;
      parse(f, m);
      break;
    }
    case MsgType::kAuthResponse: {
      wire::AuthResponse m;
      parse(f, m);
      break;
    }
    case MsgType::kSubscribe: {
      wire::Subscribe m;
      parse(f, m);
      break;
    }
    case MsgType::kAck: {
      wire::Ack m;
      parse(f, m);
      break;
    }
    case MsgType::kError: {
      wire::Error m;
      parse(f, m);
      break;
    }
    case MsgType::kHeartbeat: {
      wire::Heartbeat m;
      parse(f, m);
      break;
    }
    case MsgType::kStateFrame: {
      wire::StateFrame m;
      parse(f, m);
      break;
    }
    case MsgType::kModeCommand: {
      wire::ModeCommand m;
      if (parse(f, m) && wire::ModeKind_IsValid(m.mode())) (void)from_wire(m.mode());
      break;
    }
    case MsgType::kJointTargets: {
      wire::JointTargets m;
      if (parse(f, m)) joints_from_wire(m.q_rad(), q, &why);
      break;
    }
    case MsgType::kPostureUpload: {
      wire::PostureUpload m;
      if (parse(f, m)) joints_from_wire(m.q_rad(), q, &why);
      break;
    }
    case MsgType::kGaitUpload: {
      wire::GaitUpload m;
      if (parse(f, m)) {
        try {
          Gait::parse(m.json(), "fuzz", robot());
        } catch (const ConfigError&) {
        }
      }
      break;
    }
    case MsgType::kServoWrite: {
      wire::ServoWrite m;
      parse(f, m);
      break;
    }
    case MsgType::kLockstepStep: {
      wire::LockstepStep m;
      if (parse(f, m) && m.has_targets()) joints_from_wire(m.targets().q_rad(), q, &why);
      break;
    }
    case MsgType::kSimControl: {
      wire::SimControl m;
      parse(f, m);
      break;
    }
    case MsgType::kFaultRecovery: {
      wire::FaultRecovery m;
      parse(f, m);
      break;
    }
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // the whole input as a stream, then in two chunks (the decoder is incremental)
  for (std::size_t split : {size, size / 2}) {
    FrameDecoder d;
    Frame f;
    d.feed(data, split);
    while (d.next(f)) decode(f);
    d.feed(data + split, size - split);
    while (d.next(f)) decode(f);
    d.finish();
  }
  return 0;
}
