// the protocol's rules that docs/protocol.md states and an independent client checked: targets'
// expiry, heartbeats, the protocol version, one Hello, increasing sequence numbers, a peer
// stalled mid-frame, bad_frames counting every rejected frame, unguessable session ids
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "jobs/embedded_robot.h"
#include "net/client.h"
#include "net/convert.h"
#include "tests/net/raw_peer.h"

using namespace bipedlab;
using namespace bipedlab::net;
using namespace bipedlab::net::test;

namespace {

// an authenticated controller, with the robot in external mode (its Ack read)
void join_as_controller(Raw& r) {
  ASSERT_TRUE(r.authenticate());
  wire::Subscribe s;
  s.set_role(wire::ROLE_CONTROLLER);
  r.send(MsgType::kSubscribe, s);
  Frame f;
  ASSERT_TRUE(r.next(f));
  ASSERT_EQ(f.type, MsgType::kAck);
}

wire::JointTargets targets(double expiry, bool set_expiry = true) {
  wire::JointTargets t;
  for (int i = 0; i < kNumJoints; ++i) t.add_q_rad(0.0);
  if (set_expiry) t.set_expiry(expiry);
  return t;
}

std::uint64_t bad_frames(EmbeddedRobot& robot) { return robot.server().stats().bad_frames; }

}  // namespace

TEST(Server, TargetsWithoutAFiniteExpiryInRangeAreABadMessage) {
  EmbeddedRobot robot(kKey, true);  // lockstep: the robot time stays 0 until stepped
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    const char* name;
    wire::JointTargets t;
  };
  const Case cases[] = {{"missing", targets(0, false)}, {"zero", targets(0.0)},
                        {"negative", targets(-1.0)},    {"NaN", targets(std::nan(""))},
                        {"+inf", targets(inf)},         {"more than 1 s ahead", targets(1.5)}};
  for (const Case& c : cases) {
    Raw r(robot.port());
    join_as_controller(r);
    const std::uint64_t bad0 = bad_frames(robot);
    r.send(MsgType::kJointTargets, c.t);
    const auto errs = r.until_closed();
    const std::string text = closing_text(errs, wire::ERR_BAD_MESSAGE);
    EXPECT_NE(text.find("expiry"), std::string::npos) << c.name << ": '" << text << "'";
    EXPECT_TRUE(eventually([&] { return bad_frames(robot) == bad0 + 1; }, 2.0)) << c.name;
  }
  // an expiry within the bound is taken (no Error, the connection stays)
  Raw r(robot.port());
  join_as_controller(r);
  r.send(MsgType::kJointTargets, targets(0.9));
  Frame f;
  EXPECT_FALSE(r.next(f, 0.3));  // nothing: targets are not acknowledged one by one
  EXPECT_TRUE(r.sock.is_open());
  wire::Heartbeat hb;
  r.send(MsgType::kHeartbeat, hb);
  EXPECT_FALSE(r.next(f, 0.2));
  EXPECT_EQ(robot.server().clients(), 1u);
}

TEST(Server, HeartbeatsAreNeverAnswered) {
  EmbeddedRobot robot(kKey, false);
  Raw r(robot.port());
  join_as_controller(r);
  wire::Heartbeat hb;
  r.send(MsgType::kHeartbeat, hb);
  const std::uint32_t hb_seq = r.last_seq;
  wire::ModeCommand m;
  m.set_mode(wire::MODE_STAND);
  r.send(MsgType::kModeCommand, m);
  const std::uint32_t mode_seq = r.last_seq;
  // the first reply is the mode command's Ack; nothing ever answers the heartbeat
  Frame f;
  ASSERT_TRUE(r.next(f, 3.0));
  ASSERT_EQ(f.type, MsgType::kAck);
  wire::Ack a;
  ASSERT_TRUE(a.ParseFromString(f.payload));
  EXPECT_EQ(a.ack_seq(), mode_seq);
  EXPECT_NE(a.ack_seq(), hb_seq);
  // an observer's heartbeat is taken too, and not answered either
  Raw o(robot.port());
  ASSERT_TRUE(o.authenticate());
  o.send(MsgType::kHeartbeat, hb);
  EXPECT_FALSE(o.next(f, 0.3));
  EXPECT_EQ(robot.server().clients(), 2u);
}

TEST(Server, HelloWithAnotherProtocolVersionGetsAClearError) {
  EmbeddedRobot robot(kKey, false);
  for (std::uint32_t v : {0u, 2u, 255u}) {
    Raw r(robot.port());
    wire::Hello h;
    h.set_protocol_version(v);
    r.send(MsgType::kHello, h);
    Frame f;
    ASSERT_TRUE(r.next(f)) << v;
    ASSERT_EQ(f.type, MsgType::kError) << v << ": no ServerInfo for another version";
    wire::Error e;
    ASSERT_TRUE(e.ParseFromString(f.payload));
    EXPECT_EQ(e.code(), wire::ERR_UNSUPPORTED_VERSION);
    EXPECT_TRUE(e.closing());
    EXPECT_NE(e.text().find("version " + std::to_string(v)), std::string::npos) << e.text();
    EXPECT_NE(e.text().find("speaks version 1"), std::string::npos) << e.text();
    EXPECT_TRUE(r.until_closed().empty());  // then the close
  }
}

TEST(Server, ASecondHelloIsRefusedBeforeAndAfterAuthentication) {
  EmbeddedRobot robot(kKey, false);
  wire::Hello h;
  h.set_protocol_version(1);
  Raw before(robot.port());
  before.send(MsgType::kHello, h);
  before.send(MsgType::kHello, h);
  auto errs = before.until_closed();
  EXPECT_NE(closing_text(errs, wire::ERR_BAD_MESSAGE).find("second Hello"), std::string::npos);
  Raw after(robot.port());
  ASSERT_TRUE(after.authenticate());
  after.send(MsgType::kHello, h);
  errs = after.until_closed();
  EXPECT_NE(closing_text(errs, wire::ERR_BAD_MESSAGE).find("second Hello"), std::string::npos);
}

TEST(Server, SequenceNumbersMustIncrease) {
  EmbeddedRobot robot(kKey, false);
  wire::Heartbeat hb;
  for (std::uint32_t again : {10u, 9u}) {  // repeated, then lower
    Raw r(robot.port());
    ASSERT_TRUE(r.authenticate());
    r.send(MsgType::kHeartbeat, hb, 10);
    r.send(MsgType::kHeartbeat, hb, again);
    const std::string text = closing_text(r.until_closed(), wire::ERR_BAD_SEQUENCE);
    EXPECT_NE(text.find("after 10"), std::string::npos) << again << ": '" << text << "'";
  }
  // before authentication too: a replayed Hello's number
  Raw r(robot.port());
  wire::Hello h;
  h.set_protocol_version(1);
  r.send(MsgType::kHello, h, 5);
  wire::AuthResponse a;
  r.send(MsgType::kAuthResponse, a, 5);
  EXPECT_TRUE(has_code(r.until_closed(), wire::ERR_BAD_SEQUENCE));
  // gaps are fine: only increasing is asked
  Raw g(robot.port());
  ASSERT_TRUE(g.authenticate());
  g.send(MsgType::kHeartbeat, hb, 100);
  g.send(MsgType::kHeartbeat, hb, 1000);
  Frame f;
  EXPECT_FALSE(g.next(f, 0.3));
  EXPECT_TRUE(eventually([&] { return robot.server().clients() == 1; }, 2.0));
}

TEST(Server, AnAuthenticatedPeerStalledMidFrameIsClosedAfterTwoSeconds) {
  EmbeddedRobot robot(kKey, false);
  const std::string hb =
      encode_frame(MsgType::kHeartbeat, 50, wire::Heartbeat().SerializeAsString());
  const std::string hb2 = encode_frame(MsgType::kHeartbeat, 51, "");
  // frames that arrive in pieces but keep coming are fine: each piece completes a frame
  Raw slow(robot.port());
  ASSERT_TRUE(slow.authenticate());
  slow.send_bytes(hb.substr(0, 7));
  std::this_thread::sleep_for(std::chrono::milliseconds(1300));
  slow.send_bytes(hb.substr(7) + hb2.substr(0, 5));
  std::this_thread::sleep_for(std::chrono::milliseconds(1300));
  slow.send_bytes(hb2.substr(5));
  Frame f;
  EXPECT_FALSE(slow.next(f, 0.2));
  EXPECT_EQ(robot.server().clients(), 1u);
  // a frame begun and never finished: the Error and the close after 2 s
  Raw r(robot.port());
  ASSERT_TRUE(r.authenticate());
  const std::uint64_t bad0 = bad_frames(robot);
  const auto t0 = std::chrono::steady_clock::now();
  r.send_bytes(hb.substr(0, 10));
  const auto errs = r.until_closed(5.0);
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(has_code(errs, wire::ERR_FRAME_TIMEOUT));
  EXPECT_GT(waited, 1.9);
  EXPECT_LT(waited, 3.5);
  EXPECT_TRUE(eventually([&] { return bad_frames(robot) == bad0 + 1; }, 2.0));
}

TEST(Server, BadFramesCountsEveryRejectedFrameOnce) {
  EmbeddedRobot robot(kKey, false);
  wire::ModeCommand m;
  m.set_mode(wire::MODE_RELAX);
  const std::string unparsable("\xff\xff\xff", 3);
  struct Case {
    const char* name;
    bool authenticate;
    std::string bytes;
  };
  const Case cases[] = {
      {"Subscribe that does not parse", true, encode_frame(MsgType::kSubscribe, 3, unparsable)},
      {"ModeCommand that does not parse", true, encode_frame(MsgType::kModeCommand, 3, unparsable)},
      {"Hello that does not parse", false, encode_frame(MsgType::kHello, 1, unparsable)},
      {"a command before authentication", false,
       encode_frame(MsgType::kModeCommand, 1, m.SerializeAsString())},
      {"a command from an observer", true,
       encode_frame(MsgType::kModeCommand, 3, m.SerializeAsString())},
      {"a repeated sequence number", true, encode_frame(MsgType::kHeartbeat, 2, "")},
      {"a server message from a client", true, encode_frame(MsgType::kStateFrame, 3, "")},
      {"bad CRC", true, encode_frame(MsgType::kHeartbeat, 3, "x").replace(16, 1, "y")}};
  for (const Case& c : cases) {
    const std::uint64_t bad0 = bad_frames(robot);
    Raw r(robot.port());
    if (c.authenticate) {
      ASSERT_TRUE(r.authenticate()) << c.name;
    }
    r.send_bytes(c.bytes);
    EXPECT_FALSE(r.until_closed().empty()) << c.name;
    EXPECT_TRUE(eventually([&] { return robot.server().clients() == 0; }, 2.0)) << c.name;
    EXPECT_EQ(bad_frames(robot), bad0 + 1) << c.name;
  }
  // and the stream's Counters say so
  Client c(opts(robot.port()));
  ASSERT_TRUE(c.connect()) << c.error();
  wire::StateFrame s;
  ASSERT_TRUE(c.wait_state(0, s, 2.0));
  EXPECT_EQ(s.counters().bad_frames(), bad_frames(robot));
  EXPECT_GE(s.counters().bad_frames(), std::size(cases));
}

TEST(Server, SessionIdsAreNotACounter) {
  EmbeddedRobot robot(kKey, false);
  std::vector<std::uint64_t> ids;
  for (int k = 0; k < 4; ++k) {
    Client c(opts(robot.port()));
    ASSERT_TRUE(c.connect()) << c.error();
    ids.push_back(c.server_info().session_id());
  }
  for (std::size_t i = 0; i < ids.size(); ++i) {
    EXPECT_GT(ids[i], 1ull << 32) << "64 random bits: below 2^32 once in 4 billion";
    for (std::size_t j = 0; j < i; ++j) {
      EXPECT_NE(ids[i], ids[j]);
      EXPECT_GT(ids[i] > ids[j] ? ids[i] - ids[j] : ids[j] - ids[i], 1000u);
    }
  }
}
