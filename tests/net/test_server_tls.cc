// transport security: TLS 1.3 with the key's PSK (net/tls.h) — a wrong key refused at the
// handshake, a plain client against a TLS listener, a TLS session streaming at 100 Hz and
// stepping in lockstep, openssl's own client with the PSK, an address that is not loopback,
// and the resident's refusal to serve plainly off loopback
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <ifaddrs.h>
#include <netinet/in.h>

#include <array>
#include <cstdio>
#include <fstream>

#include "jobs/embedded_robot.h"
#include "net/client.h"
#include "net/lockstep_client.h"
#include "net/tls.h"
#include "tests/net/raw_peer.h"

using namespace bipedlab;
using namespace bipedlab::net;
using namespace bipedlab::net::test;

namespace {

EmbeddedServing forced_tls() {
  EmbeddedServing s;
  s.tls = TlsMode::kOn;
  return s;
}

EmbeddedRobot tls_robot(bool lockstep, const EmbeddedServing& serving = forced_tls()) {
  return EmbeddedRobot(kKey, lockstep, 1, 0, "", nlohmann::json::object(), nullptr, serving);
}

ClientOptions tls_opts(std::uint16_t port, bool controller = false) {
  ClientOptions o = opts(port, controller);
  o.tls = TlsMode::kOn;
  return o;
}

// an IPv4 address of this machine that is not loopback ("" when it has none)
std::string non_loopback_address() {
  ifaddrs* all = nullptr;
  if (getifaddrs(&all) != 0) return "";
  std::string found;
  for (ifaddrs* a = all; a && found.empty(); a = a->ifa_next) {
    if (!a->ifa_addr || a->ifa_addr->sa_family != AF_INET) continue;
    char text[INET_ADDRSTRLEN];
    const auto* in = reinterpret_cast<const sockaddr_in*>(a->ifa_addr);
    if (inet_ntop(AF_INET, &in->sin_addr, text, sizeof text) && !is_loopback(text)) found = text;
  }
  freeifaddrs(all);
  return found;
}

std::string hex(const std::string& bytes) {
  static const char* d = "0123456789abcdef";
  std::string out;
  for (unsigned char c : bytes) out += std::string{d[c >> 4], d[c & 15]};
  return out;
}

// what `openssl s_client` prints for a handshake with this PSK (stdin empty: it quits after)
std::string s_client(std::uint16_t port, const std::string& psk_hex) {
  const std::string cmd = "openssl s_client -connect 127.0.0.1:" + std::to_string(port) +
                          " -tls1_3 -psk " + psk_hex + " -psk_identity bipedlab </dev/null 2>&1";
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return out;
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  pclose(p);
  return out;
}

// 2 s of the stream: its rate in Hz
double stream_rate(Client& c) {
  wire::StateFrame s;
  if (!c.wait_state(0, s, 2.0)) return 0;
  const std::uint64_t n0 = c.frames_received();
  const auto t0 = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return static_cast<double>(c.frames_received() - n0) / dt;
}

}  // namespace

TEST(ServerTls, AWrongKeyIsRefusedAtTheHandshake) {
  EmbeddedRobot robot = tls_robot(false);
  ClientOptions o = tls_opts(robot.port());
  o.key = std::string(32, 'x');
  Client c(o);
  EXPECT_FALSE(c.connect(3.0));
  EXPECT_NE(c.error().find("TLS handshake failed"), std::string::npos) << c.error();
  LockstepClient l(o);
  EXPECT_FALSE(l.connect(3.0));
  EXPECT_NE(l.error().find("TLS handshake"), std::string::npos) << l.error();
  EXPECT_TRUE(eventually([&] { return robot.server().stats().tls_failures == 2; }, 2.0));
  // refused before the protocol: no HMAC was ever checked
  EXPECT_EQ(robot.server().stats().auth_failures, 0u);
  EXPECT_TRUE(eventually([&] { return robot.server().clients() == 0; }, 2.0));
}

TEST(ServerTls, APlainClientGetsNothingButAClosedConnection) {
  EmbeddedRobot robot = tls_robot(false);
  Raw r(robot.port());
  wire::Hello h;
  h.set_protocol_version(1);
  r.send(MsgType::kHello, h);
  const auto t0 = std::chrono::steady_clock::now();
  Frame f;
  EXPECT_FALSE(r.next(f, 3.0)) << "a protocol frame reached a plain client";
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.5);
  EXPECT_TRUE(eventually([&] { return robot.server().stats().tls_failures == 1; }, 2.0));
  // a plain client of the library, the same
  ClientOptions o = opts(robot.port());
  o.tls = TlsMode::kOff;
  Client c(o);
  EXPECT_FALSE(c.connect(3.0));
}

TEST(ServerTls, ATlsClientCompletesTheSessionAndStreamsAt100Hz) {
  EmbeddedRobot robot = tls_robot(false);
  Client c(tls_opts(robot.port(), true));
  ASSERT_TRUE(c.connect()) << c.error();
  EXPECT_TRUE(c.is_controller());
  EXPECT_GT(stream_rate(c), 95.0);
  std::string why;
  EXPECT_TRUE(c.wait_reply(c.send_mode(wire::MODE_STAND), 2.0, &why)) << why;
  EXPECT_EQ(robot.server().stats().tls_connections, 1u);
}

TEST(ServerTls, ALockstepClientStepsOverTls) {
  EmbeddedRobot robot = tls_robot(true);
  LockstepClient c(tls_opts(robot.port()));
  ASSERT_TRUE(c.connect()) << c.error();
  const std::uint32_t seq = c.send_mode(wire::MODE_GAIT);
  wire::StateFrame s;
  for (int k = 0; k < 100; ++k) ASSERT_TRUE(c.step(nullptr, 0, s)) << c.error();
  EXPECT_TRUE(c.reply(seq));
  EXPECT_EQ(s.mode(), wire::MODE_GAIT);
  EXPECT_NEAR(s.time(), 1.0, 0.02);
}

TEST(ServerTls, OpensslSClientCompletesATls13HandshakeWithThePsk) {
  if (std::system("command -v openssl >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "no openssl program (Debian's openssl package)";
  EmbeddedRobot robot = tls_robot(false);
  const std::string good = s_client(robot.port(), hex(tls_psk(kKey)));
  EXPECT_NE(good.find("TLSv1.3"), std::string::npos) << good;
  EXPECT_EQ(good.find("Cipher is (NONE)"), std::string::npos) << good;
  const std::string bad = s_client(robot.port(), hex(tls_psk(std::string(32, 'q'))));
  EXPECT_NE(bad.find("Cipher is (NONE)"), std::string::npos) << bad;
}

TEST(ServerTls, ANonLoopbackAddressIsTlsByDefaultAndLoopbackIsNot) {
  const std::string addr = non_loopback_address();
  if (addr.empty())
    GTEST_SKIP() << "no non-loopback IPv4 address (covered by TLS forced on loopback)";
  EmbeddedServing serving;  // the defaults: TLS off loopback only
  serving.address = "0.0.0.0";
  EmbeddedRobot robot = tls_robot(false, serving);
  ClientOptions o = opts(robot.port());
  o.host = addr;  // kAuto: TLS, as the server decides for this peer
  Client remote(o);
  ASSERT_TRUE(remote.connect()) << remote.error();
  EXPECT_GT(stream_rate(remote), 95.0);
  EXPECT_EQ(robot.server().stats().tls_connections, 1u);
  // a plain peer on that address gets nothing
  Raw plain(robot.port(), addr);
  plain.send(MsgType::kHello, wire::Hello());
  Frame f;
  EXPECT_FALSE(plain.next(f, 3.0));
  // on loopback the same server speaks plain (the local tools and the Python example)
  Client local(opts(robot.port()));
  ASSERT_TRUE(local.connect()) << local.error();
  EXPECT_EQ(robot.server().stats().tls_connections, 1u);
}

TEST(ServerTls, PlainServingOffLoopbackNeedsInsecure) {
  EmbeddedServing plain;
  plain.address = "0.0.0.0";
  plain.tls = TlsMode::kOff;
  EXPECT_THROW(tls_robot(false, plain), std::invalid_argument);
  plain.insecure = true;
  EmbeddedRobot robot = tls_robot(false, plain);
  ClientOptions o = opts(robot.port());
  o.tls = TlsMode::kOff;
  const std::string addr = non_loopback_address();
  if (!addr.empty()) o.host = addr;
  Client c(o);
  EXPECT_TRUE(c.connect()) << c.error();
  EXPECT_EQ(robot.server().stats().tls_connections, 0u);
}
