// foxglove_server: the resident's live view for Foxglove — a WebSocket server speaking the
// Foxglove WebSocket protocol (subprotocol foxglove.websocket.v1; Boost.Beast, one I/O thread).
// It advertises a fixed set of channels, sends each client the messages of the channels it
// subscribed to, and accepts nothing else: it is read-only, it takes no commands. The control
// loop never waits for it: publish() hands the snapshot over by post(); the snapshot is encoded
// on the I/O thread (only while someone subscribes), and a client whose send queue is full loses
// messages (counted) instead of slowing anyone down.
#pragma once

#include <atomic>
#include <boost/asio.hpp>
#include <cstdint>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "core/resident_loop.h"

namespace bipedlab::net {

struct FoxgloveChannel {
  std::string topic, encoding;               // e.g. "/state", "protobuf"
  std::string schema_name, schema_encoding;  // e.g. "bipedlab.wire.StateFrame", "protobuf"
  std::string schema;  // raw bytes (a FileDescriptorSet for protobuf: sent base64-encoded)
};

struct FoxgloveMessage {
  std::size_t channel = 0;  // index into the channels
  std::uint64_t time_ns = 0;
  std::string data;
};

// turns one snapshot into messages of the channels (on the server's I/O thread)
using FoxgloveEncode =
    std::function<void(const LoopSnapshot& s, std::vector<FoxgloveMessage>& out)>;

struct FoxgloveConfig {
  std::string address = "127.0.0.1";  // loopback by default
  std::uint16_t port = 8765;          // 0: any free port
  std::string name = "bipedlab-resident";
  std::size_t max_queue = 128;  // messages queued per client before messages are dropped
};

struct FoxgloveStats {
  std::atomic<std::uint64_t> connections{0}, messages_sent{0}, messages_dropped{0},
      snapshots_dropped{0}, bad_requests{0};
};

class FoxgloveServer {
 public:
  // throws std::invalid_argument for an address that is not one
  FoxgloveServer(FoxgloveConfig cfg, std::vector<FoxgloveChannel> channels, FoxgloveEncode encode);
  ~FoxgloveServer();
  // bind and start the I/O thread; throws std::runtime_error if the address cannot be bound
  void start();
  void stop();
  std::uint16_t port() const { return port_; }
  const FoxgloveStats& stats() const { return stats_; }
  // the loop's publisher: called on the loop thread after every step
  void publish(const LoopSnapshot& s);

 private:
  class Session;
  friend class Session;
  void accept();
  void deliver(const std::shared_ptr<const LoopSnapshot>& s);
  std::string advertise() const;

  FoxgloveConfig cfg_;
  std::vector<FoxgloveChannel> channels_;
  FoxgloveEncode encode_;
  boost::asio::io_context io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::thread thread_;
  std::uint16_t port_ = 0;
  FoxgloveStats stats_;
  std::set<std::shared_ptr<Session>> sessions_;  // I/O thread only
  std::vector<FoxgloveMessage> batch_;           // I/O thread only
  std::atomic<int> pending_{0};                  // snapshots posted, not yet delivered
  std::atomic<int> open_{0};                     // clients connected (read by publish())
  std::atomic<bool> started_{false};
};

// base64 (RFC 4648, with padding) of bytes: how the protocol carries binary schemas
std::string base64(const std::string& bytes);

}  // namespace bipedlab::net
