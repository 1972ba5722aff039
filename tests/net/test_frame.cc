// the wire protocol's framing and messages: round trips and every bad-input case
#include <gtest/gtest.h>

#include <random>

#include "net/bipedlab.pb.h"
#include "net/frame.h"

using namespace bipedlab::net;
using bipedlab::wire::StateFrame;

namespace {
std::vector<Frame> decode_all(const std::string& bytes, FrameError* err = nullptr,
                              std::size_t chunk = 0) {
  FrameDecoder d;
  std::vector<Frame> out;
  Frame f;
  std::size_t step = chunk ? chunk : bytes.size();
  for (std::size_t i = 0; i < bytes.size(); i += step) {
    d.feed(bytes.data() + i, std::min(step, bytes.size() - i));
    while (d.next(f)) out.push_back(f);
  }
  d.finish();
  if (err) *err = d.error();
  return out;
}
}  // namespace

TEST(Frame, Crc32KnownVector) {
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(crc32("", 0), 0u);
}

TEST(Frame, HeaderIsExplicitLittleEndian) {
  std::string f = encode_frame(MsgType::kModeCommand, 0x01020304u, "xyz");
  ASSERT_EQ(f.size(), kHeaderSize + 3);
  EXPECT_EQ(f[0], 'B');
  EXPECT_EQ(f[1], 'L');
  EXPECT_EQ(f[2], 1);
  EXPECT_EQ(f[3], static_cast<char>(MsgType::kModeCommand));
  EXPECT_EQ(f[4], 0x04);  // seq, least significant byte first
  EXPECT_EQ(f[7], 0x01);
  EXPECT_EQ(f[8], 3);  // length
  EXPECT_EQ(f.substr(16), "xyz");
}

TEST(Frame, RoundTripWholeAndByteByByte) {
  std::string bytes;
  for (std::uint32_t i = 0; i < 20; ++i)
    bytes += encode_frame(static_cast<MsgType>(1 + i % kMaxMsgType), i,
                          std::string(i * 37, 'a' + static_cast<char>(i)));
  for (std::size_t chunk : {std::size_t(0), std::size_t(1), std::size_t(7), std::size_t(1000)}) {
    FrameError e;
    auto frames = decode_all(bytes, &e, chunk);
    EXPECT_EQ(e, FrameError::kNone);
    ASSERT_EQ(frames.size(), 20u) << chunk;
    for (std::uint32_t i = 0; i < 20; ++i) {
      EXPECT_EQ(frames[i].seq, i);
      EXPECT_EQ(static_cast<int>(frames[i].type), static_cast<int>(1 + i % kMaxMsgType));
      EXPECT_EQ(frames[i].payload.size(), i * 37);
    }
  }
  // the largest payload passes, one byte more is refused on encoding
  EXPECT_EQ(decode_all(encode_frame(MsgType::kGaitUpload, 1, std::string(kMaxPayload, 'x'))).size(),
            1u);
  EXPECT_THROW(encode_frame(MsgType::kGaitUpload, 1, std::string(kMaxPayload + 1, 'x')),
               std::length_error);
}

TEST(Frame, EveryBadInputIsDetected) {
  const std::string good = encode_frame(MsgType::kHeartbeat, 5, "hello");
  auto with = [&](std::size_t at, char v) {
    std::string b = good;
    b[at] = v;
    return b;
  };
  FrameError e;
  EXPECT_TRUE(decode_all(with(0, 'X'), &e).empty());
  EXPECT_EQ(e, FrameError::kBadMagic);
  EXPECT_TRUE(decode_all(with(1, 'X'), &e).empty());
  EXPECT_EQ(e, FrameError::kBadMagic);
  decode_all(with(2, 9), &e);
  EXPECT_EQ(e, FrameError::kBadVersion);
  decode_all(with(3, 0), &e);
  EXPECT_EQ(e, FrameError::kUnknownType);
  decode_all(with(3, static_cast<char>(200)), &e);
  EXPECT_EQ(e, FrameError::kUnknownType);
  decode_all(with(17, 'X'), &e);  // payload byte
  EXPECT_EQ(e, FrameError::kBadCrc);
  decode_all(with(5, 1), &e);  // sequence number is covered too
  EXPECT_EQ(e, FrameError::kBadCrc);
  std::string longer = good;
  put_u32(reinterpret_cast<std::uint8_t*>(longer.data()) + 8, kMaxPayload + 1);
  decode_all(longer, &e);
  EXPECT_EQ(e, FrameError::kTooLong);
  decode_all(good.substr(0, good.size() - 1), &e);
  EXPECT_EQ(e, FrameError::kTruncated);
  decode_all(good.substr(0, 5), &e);
  EXPECT_EQ(e, FrameError::kTruncated);
  // after an error the decoder stays failed: a good frame afterwards is not accepted
  FrameDecoder d;
  std::string bad = with(0, 'X');
  d.feed(bad.data(), bad.size());
  Frame f;
  EXPECT_FALSE(d.next(f));
  d.feed(good.data(), good.size());
  EXPECT_FALSE(d.next(f));
  EXPECT_EQ(d.error(), FrameError::kBadMagic);
}

TEST(Frame, RandomCorruptionNeverYieldsAWrongFrame) {
  // a flipped bit anywhere is caught (CRC over header and payload) or decodes to nothing
  std::mt19937 rng(1);
  const std::string good = encode_frame(MsgType::kJointTargets, 77, std::string(300, 'q'));
  for (int k = 0; k < 2000; ++k) {
    std::string b = good;
    std::size_t at = rng() % b.size();
    b[at] = static_cast<char>(b[at] ^ (1 << (rng() % 8)));
    FrameError e;
    auto frames = decode_all(b, &e);
    EXPECT_TRUE(frames.empty()) << "bit flip at " << at << " accepted";
    EXPECT_NE(e, FrameError::kNone);
  }
}

TEST(Messages, EveryMessageRoundTrips) {
  using namespace bipedlab::wire;
  std::vector<std::pair<MsgType, std::unique_ptr<google::protobuf::Message>>> msgs;
  auto hello = std::make_unique<Hello>();
  hello->set_protocol_version(1);
  hello->set_client_name("t");
  msgs.emplace_back(MsgType::kHello, std::move(hello));
  auto info = std::make_unique<ServerInfo>();
  info->set_nonce(std::string(32, '\x07'));
  info->set_session_id(99);
  info->add_capabilities("lockstep");
  msgs.emplace_back(MsgType::kServerInfo, std::move(info));
  auto auth = std::make_unique<AuthResponse>();
  auth->set_hmac(std::string(32, '\x01'));
  msgs.emplace_back(MsgType::kAuthResponse, std::move(auth));
  auto sub = std::make_unique<Subscribe>();
  sub->set_role(ROLE_CONTROLLER);
  sub->set_ground_truth(true);
  msgs.emplace_back(MsgType::kSubscribe, std::move(sub));
  auto ack = std::make_unique<Ack>();
  ack->set_ack_seq(12);
  msgs.emplace_back(MsgType::kAck, std::move(ack));
  auto err = std::make_unique<Error>();
  err->set_code(ERR_LEASE_HELD);
  err->set_text("x");
  msgs.emplace_back(MsgType::kError, std::move(err));
  auto hb = std::make_unique<Heartbeat>();
  hb->set_client_time_us(123);
  msgs.emplace_back(MsgType::kHeartbeat, std::move(hb));
  auto st = std::make_unique<StateFrame>();
  st->set_cycle(5);
  for (int i = 0; i < 18; ++i) st->add_servos()->set_present_position(static_cast<unsigned>(i));
  st->mutable_truth()->set_fallen(true);
  msgs.emplace_back(MsgType::kStateFrame, std::move(st));
  auto mode = std::make_unique<ModeCommand>();
  mode->set_mode(MODE_GAIT);
  msgs.emplace_back(MsgType::kModeCommand, std::move(mode));
  auto jt = std::make_unique<JointTargets>();
  for (int i = 0; i < 18; ++i) jt->add_q_rad(0.01 * i);
  jt->set_expiry(1.5);
  msgs.emplace_back(MsgType::kJointTargets, std::move(jt));
  auto pu = std::make_unique<PostureUpload>();
  pu->add_q_rad(1);
  msgs.emplace_back(MsgType::kPostureUpload, std::move(pu));
  auto gu = std::make_unique<GaitUpload>();
  gu->set_json("{}");
  msgs.emplace_back(MsgType::kGaitUpload, std::move(gu));
  auto sw = std::make_unique<ServoWrite>();
  sw->set_joint(3);
  sw->set_set_torque_limit(true);
  sw->set_torque_limit(512);
  msgs.emplace_back(MsgType::kServoWrite, std::move(sw));
  auto ls = std::make_unique<LockstepStep>();
  ls->set_steps(1);
  msgs.emplace_back(MsgType::kLockstepStep, std::move(ls));
  auto sc = std::make_unique<SimControl>();
  sc->mutable_force()->set_body("torso");
  sc->mutable_force()->mutable_force()->set_x(3);
  msgs.emplace_back(MsgType::kSimControl, std::move(sc));
  auto fr = std::make_unique<FaultRecovery>();
  fr->set_joint(13);
  msgs.emplace_back(MsgType::kFaultRecovery, std::move(fr));
  ASSERT_EQ(msgs.size(), static_cast<std::size_t>(kMaxMsgType));
  std::string bytes;
  for (std::size_t i = 0; i < msgs.size(); ++i)
    bytes += encode_frame(msgs[i].first, static_cast<std::uint32_t>(i),
                          msgs[i].second->SerializeAsString());
  auto frames = decode_all(bytes);
  ASSERT_EQ(frames.size(), msgs.size());
  for (std::size_t i = 0; i < msgs.size(); ++i) {
    EXPECT_EQ(frames[i].type, msgs[i].first);
    std::unique_ptr<google::protobuf::Message> back(msgs[i].second->New());
    ASSERT_TRUE(back->ParseFromString(frames[i].payload)) << type_name(frames[i].type);
    EXPECT_EQ(back->SerializeAsString(), msgs[i].second->SerializeAsString())
        << type_name(frames[i].type);
  }
}
