// server: the resident's TCP server (Boost.Asio, one I/O thread). It authenticates clients,
// keeps the controller lease, turns commands into loop commands and streams the loop's state.
// The control loop never waits for it: snapshots are handed over by post(), and a client
// whose send queue is full loses frames (counted) instead of slowing anyone down.
#pragma once

#include <atomic>
#include <boost/asio.hpp>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "core/resident_loop.h"
#include "core/robot.h"
#include "net/tls.h"
#include "net/transport.h"

namespace bipedlab::net {

struct ServerConfig {
  std::string address = "127.0.0.1";  // loopback by default; --listen exposes it
  std::uint16_t port = 7450;          // 0: any free port
  std::string key;                    // the shared key (raw bytes)
  std::string backend = "sim";
  bool lockstep = false;
  double auth_timeout_s = 2.0;      // unauthenticated connections are closed after this
  double frame_timeout_s = 2.0;     // a frame begun must be complete within this
  double max_expiry_ahead_s = 1.0;  // targets' expiry at most this after the robot time
  std::size_t max_queue = 64;       // frames queued per client before frames are dropped
  // TLS 1.3 with the key's PSK (net/tls.h): kAuto for every connection not over loopback,
  // kOn for all, kOff for none — refused by start() on a non-loopback address unless insecure
  TlsMode tls = TlsMode::kAuto;
  bool insecure = false;  // serve plain off loopback (said through `log` on every connection)
  std::function<void(const std::string&)> log;  // the server's notices (none: silent)
  std::function<void()> on_io_thread;           // run first on the I/O thread (its scheduling)
};

struct ServerStats {
  std::atomic<std::uint64_t> connections{0}, auth_failures{0}, bad_frames{0}, bad_messages{0},
      frames_sent{0}, frames_dropped{0}, commands{0}, refused{0}, tls_connections{0},
      tls_failures{0};
};

class Server {
 public:
  Server(ServerConfig cfg, ResidentLoop& loop, const RobotDescription& robot);
  ~Server();

  // bind and start the I/O thread; throws std::runtime_error if the address cannot be bound,
  // std::invalid_argument if it is not loopback and the config has neither TLS nor insecure
  void start();
  // close every connection and stop the I/O thread
  void stop();
  std::uint16_t port() const { return port_; }
  const ServerStats& stats() const { return stats_; }
  std::size_t clients() const;

  // the loop's publisher: called on the loop thread after every step
  void publish(const LoopSnapshot& s);

  // serve one connection on `t` (on the I/O thread): what accept() does with each socket. With
  // io_context(), a harness drives sessions without sockets or the I/O thread (the session
  // fuzzer: start() is not called, and the harness runs the io_context itself)
  void adopt(std::shared_ptr<Transport> t);
  boost::asio::io_context& io_context() { return io_; }

 private:
  class Session;
  friend class Session;
  void accept();
  void broadcast(const std::shared_ptr<const LoopSnapshot>& s, const Session* except);
  void remove(Session* s);

  ServerConfig cfg_;
  ResidentLoop& loop_;
  const RobotDescription& robot_;
  boost::asio::io_context io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::thread thread_;
  std::uint16_t port_ = 0;
  ServerStats stats_;
  std::set<std::shared_ptr<Session>> sessions_;  // I/O thread only
  std::weak_ptr<Session> controller_;            // I/O thread only
  mutable std::mutex count_mu_;
  std::size_t count_ = 0;
  std::unique_ptr<boost::asio::ssl::context> tls_;  // null with TlsMode::kOff
  std::atomic<double> robot_time_{0.0};  // the newest step's robot time (targets' expiry bound)
  std::atomic<bool> started_{false};     // read by the loop thread in publish()
};

}  // namespace bipedlab::net
