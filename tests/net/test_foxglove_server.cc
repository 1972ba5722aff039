// the Foxglove WebSocket server (net/foxglove_server.h) with a Beast client: the handshake's
// subprotocol, serverInfo and advertise, subscriptions, message data frames, read-only, and a
// client that stops reading losing messages instead of holding the publisher
#include <gtest/gtest.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>
#include <thread>

#include "net/foxglove_server.h"

namespace bipedlab::net {
namespace {

namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = boost::asio::ip::tcp;

// two channels; each snapshot gives one message on each, its data naming the channel and cycle
std::unique_ptr<FoxgloveServer> server(std::size_t max_queue = 128) {
  FoxgloveConfig cfg;
  cfg.port = 0;
  cfg.max_queue = max_queue;
  std::vector<FoxgloveChannel> ch = {
      {"/a", "json", "A", "jsonschema", "{}"},
      {"/b", "protobuf", "B", "protobuf", std::string("\x01\x02\x03", 3)}};
  auto s = std::make_unique<FoxgloveServer>(
      cfg, ch, [](const LoopSnapshot& snap, std::vector<FoxgloveMessage>& out) {
        out.push_back({0, 7, "a" + std::to_string(snap.raw.cycle)});
        out.push_back({1, 7, "b" + std::to_string(snap.raw.cycle)});
      });
  s->start();
  return s;
}

struct Client {
  boost::asio::io_context io;
  websocket::stream<tcp::socket> ws{io};
  std::string subprotocol;
  explicit Client(std::uint16_t port) {
    ws.next_layer().connect({boost::asio::ip::make_address("127.0.0.1"), port});
    ws.set_option(websocket::stream_base::decorator([](websocket::request_type& req) {
      req.set(beast::http::field::sec_websocket_protocol, "foxglove.websocket.v1");
    }));
    websocket::response_type res;
    ws.handshake(res, "127.0.0.1", "/");
    subprotocol = std::string(res[beast::http::field::sec_websocket_protocol]);
  }
  std::string read(bool* text = nullptr) {
    beast::flat_buffer b;
    ws.read(b);
    if (text) *text = ws.got_text();
    return beast::buffers_to_string(b.data());
  }
  void send(const nlohmann::json& j) { ws.write(boost::asio::buffer(j.dump())); }
};

TEST(FoxgloveServer, AdvertisesItsChannelsAndSendsTheSubscribedOnes) {
  auto srv = server();
  Client c(srv->port());
  EXPECT_EQ(c.subprotocol, "foxglove.websocket.v1");
  bool text = false;
  const nlohmann::json info = nlohmann::json::parse(c.read(&text));
  EXPECT_TRUE(text);
  EXPECT_EQ(info["op"], "serverInfo");
  const nlohmann::json adv = nlohmann::json::parse(c.read());
  ASSERT_EQ(adv["op"], "advertise");
  ASSERT_EQ(adv["channels"].size(), 2u);
  EXPECT_EQ(adv["channels"][1]["topic"], "/b");
  EXPECT_EQ(adv["channels"][1]["schema"], "AQID");  // base64 of the protobuf schema's bytes
  EXPECT_EQ(adv["channels"][0]["schema"], "{}");
  c.send({{"op", "subscribe"}, {"subscriptions", {{{"id", 5}, {"channelId", 1}}}}});
  c.send({{"op", "advertise"}, {"channels", nlohmann::json::array()}});  // read-only: refused
  // the subscription reaches the server's thread some time after: publish until one arrives
  std::atomic<bool> got{false};
  std::thread pub([&] {
    LoopSnapshot snap;
    for (int k = 0; k < 500 && !got; ++k) {
      snap.raw.cycle = std::uint64_t(k + 1);
      srv->publish(snap);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  const std::string m = c.read(&text);
  EXPECT_FALSE(text);
  ASSERT_GE(m.size(), 13u);
  EXPECT_EQ(m[0], '\x01');                                  // Message Data
  EXPECT_EQ(m.substr(1, 4), std::string("\x05\0\0\0", 4));  // subscription 5
  EXPECT_EQ(m.substr(5, 8), std::string("\x07\0\0\0\0\0\0\0", 8));
  EXPECT_EQ(m.substr(13, 1), "b");  // only channel /b
  got = true;
  pub.join();
  srv->stop();
  EXPECT_EQ(srv->stats().connections.load(), 1u);
  EXPECT_EQ(srv->stats().bad_requests.load(), 1u);
  EXPECT_GE(srv->stats().messages_sent.load(), 1u);
}

TEST(FoxgloveServer, AClientThatStopsReadingLosesMessages) {
  auto srv = server(16);
  Client c(srv->port());
  c.read();
  c.read();
  c.send({{"op", "subscribe"},
          {"subscriptions", {{{"id", 1}, {"channelId", 0}}, {{"id", 2}, {"channelId", 1}}}}});
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  LoopSnapshot snap;
  snap.raw.cycle = 1;
  // 6000 messages at once: more than the queue and the socket buffers hold unread; the
  // publisher never waits
  for (int k = 0; k < 3000; ++k) {
    srv->publish(snap);
    if (k % 50 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const std::uint64_t lost = srv->stats().messages_dropped + srv->stats().snapshots_dropped;
  srv->stop();
  EXPECT_GT(lost, 0u);
}

TEST(FoxgloveServer, Base64) {
  EXPECT_EQ(base64(""), "");
  EXPECT_EQ(base64("f"), "Zg==");
  EXPECT_EQ(base64("fo"), "Zm8=");
  EXPECT_EQ(base64("foo"), "Zm9v");
  EXPECT_EQ(base64("foobar"), "Zm9vYmFy");
}

TEST(FoxgloveServer, ABadAddressIsRefused) {
  FoxgloveConfig cfg;
  cfg.address = "nowhere";
  EXPECT_THROW(FoxgloveServer(cfg, {}, nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace bipedlab::net
