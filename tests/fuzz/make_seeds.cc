// make_fuzz_seeds DIR: writes a seed corpus of valid frames, one file per message type
#include <fstream>
#include <iostream>
#include <string>

#include "net/bipedlab.pb.h"
#include "net/frame.h"

using namespace bipedlab;
using namespace bipedlab::net;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_fuzz_seeds DIR" << std::endl;
    return 2;
  }
  const std::string dir = argv[1];
  auto put = [&](const std::string& name, MsgType t, const google::protobuf::Message& m) {
    std::ofstream(dir + "/" + name, std::ios::binary) << encode_frame(t, 1, m.SerializeAsString());
  };
  wire::Hello hello;
  hello.set_protocol_version(1);
  hello.set_client_name("seed");
  put("hello", MsgType::kHello, hello);
  wire::AuthResponse auth;
  auth.set_hmac(std::string(32, 'h'));
  put("auth", MsgType::kAuthResponse, auth);
  wire::Subscribe sub;
  sub.set_role(wire::ROLE_CONTROLLER);
  put("subscribe", MsgType::kSubscribe, sub);
  wire::ModeCommand mode;
  mode.set_mode(wire::MODE_GAIT);
  put("mode", MsgType::kModeCommand, mode);
  wire::JointTargets jt;
  for (int i = 0; i < 18; ++i) jt.add_q_rad(0.1 * i);
  jt.set_expiry(2.0);
  put("targets", MsgType::kJointTargets, jt);
  wire::LockstepStep ls;
  *ls.mutable_targets() = jt;
  put("step", MsgType::kLockstepStep, ls);
  wire::GaitUpload gu;
  gu.set_json(R"({"format":"bipedlab-gait","version":1,"name":"g","intervals":20,)"
              R"("interval_s":0.03,"postures_deg":{"p0":{},"p1":{"l_knee":20},"p2":{},)"
              R"("p3":{},"p4":{}}})");
  put("gait", MsgType::kGaitUpload, gu);
  wire::SimControl sc;
  sc.mutable_force()->set_body("torso");
  put("simcontrol", MsgType::kSimControl, sc);
  wire::FaultRecovery fr;
  fr.set_all_servos(true);
  put("recovery", MsgType::kFaultRecovery, fr);
  wire::StateFrame st;
  for (int i = 0; i < 18; ++i) st.add_servos()->set_present_position(512);
  put("state", MsgType::kStateFrame, st);
  wire::Heartbeat hb;
  std::ofstream(dir + "/two_frames", std::ios::binary)
      << encode_frame(MsgType::kHeartbeat, 1, hb.SerializeAsString())
      << encode_frame(MsgType::kModeCommand, 2, mode.SerializeAsString());
  return 0;
}
