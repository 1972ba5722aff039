// session: the connection to one robot — the embedded simulated robot, started in-process, or
// a resident at HOST:PORT. Opening never blocks the GUI thread: the embedded robot starts and
// the client connects on a worker thread; afterwards the client library reconnects on its own
// and the GUI polls the link state (poll(), every tick). Frames reach the GUI through the
// StateFeed (the one place where data crosses threads).
#pragma once

#include <QObject>
#include <QString>
#include <chrono>
#include <cstdint>
#include <future>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "core/robot.h"
#include "jobs/embedded_robot.h"
#include "jobs/open_robot.h"
#include "net/client.h"
#include "ui/feed.h"
#include "ui/recording.h"

namespace bipedlab::ui {

// where to connect and how
struct Endpoint {
  std::string address;       // HOST:PORT; empty: the embedded simulated robot
  std::string key_file;      // empty: the default key file (created if missing)
  bool controller = true;    // ask for the controller lease
  bool force = false;        // take the lease from a live controller
  bool ground_truth = true;  // ask for the simulator's ground truth (a real robot has none)
};

// the link, as the operator sees it
enum class Link {
  kOff,       // not connected, not trying
  kStarting,  // starting the embedded robot / first connection attempt
  kLive,      // connected and subscribed
  kRetrying,  // unreachable or dropped: the client reconnects with backoff
  kFailed,    // refused (key, lease, bad address): no retry until the operator acts
};
const char* link_name(Link l);

class Session : public QObject {
  Q_OBJECT

 public:
  explicit Session(QObject* parent = nullptr);
  ~Session() override;

  // start connecting and return at once; false (and message()) on bad input found at once
  bool open(const Endpoint& ep);
  // disconnect (returns at once; the client closes on a worker thread)
  void close();
  // GUI thread, every tick: take the worker's result, follow the client's state; emits
  // changed() when the link, the role or the message change
  void poll();

  Link link() const { return link_; }
  // one line for the operator: what the link is doing and why
  QString message() const { return message_; }
  // this client holds the controller lease
  bool controller() const { return link_ == Link::kLive && controller_; }
  const Endpoint& endpoint() const { return ep_; }
  // "127.0.0.1:7450" or "embedded sim (127.0.0.1:port)"
  QString where() const;
  std::uint64_t reconnects() const;
  net::Client* client() { return client_.get(); }
  std::shared_ptr<net::Client> shared_client() { return client_; }
  wire::ServerInfo server_info() const { return info_; }
  // the in-process simulated robot, when it runs (tests reach its backend through it)
  EmbeddedRobot* embedded() { return embedded_.get(); }
  const RobotDescription& robot() const { return robot_; }
  std::shared_ptr<StateFeed> feed() const { return feed_; }
  // the session's recording (ui/recording.h): while a recorder is set, the client's I/O thread
  // records every frame it receives, the commands below are recorded as they are sent, and
  // each new link records the robot's ServerInfo
  std::shared_ptr<RecorderSlot> recording() const { return recording_; }
  // set (or clear: nullptr) the recorder; the robot's ServerInfo goes in at once when live
  void set_recorder(std::shared_ptr<rec::SessionRecorder> r);

  // commands (the controller only); false with the reason in message() otherwise
  bool send_mode(wire::ModeKind m);
  bool send_servo_write(const wire::ServoWrite& w);
  bool send_sim_control(const wire::SimControl& c);
  bool send_posture(const JointVector& q);
  bool send_gait(const std::string& json);
  // STOP from any state: as the controller, at once; as an observer or while the link is
  // down, take the lease (force) and stop as soon as the link is live
  void emergency_stop();

 signals:
  void changed();

 private:
  struct Opened {
    std::unique_ptr<EmbeddedRobot> robot;  // started by the worker (embedded only)
    std::shared_ptr<net::Client> client;
    bool ok = false;
    bool fatal = false;  // refused at once: the client does not retry
    std::string error;
  };
  void set_state(Link l, const QString& msg);
  void retire(std::shared_ptr<net::Client> c);  // close a client off the GUI thread

  RobotDescription robot_;
  Endpoint ep_;
  std::shared_ptr<StateFeed> feed_;
  std::shared_ptr<RecorderSlot> recording_;
  std::unique_ptr<EmbeddedRobot> embedded_;
  std::shared_ptr<net::Client> client_;
  std::future<Opened> pending_;
  std::vector<std::thread> retired_;  // clients closing (joined in the destructor)
  wire::ServerInfo info_;
  Link link_ = Link::kOff;
  QString message_ = "not connected";
  bool controller_ = false;
  bool fatal_ = false;
  bool was_live_ = false;
  bool stop_when_live_ = false;
  std::string last_error_;
  std::uint64_t last_reconnects_ = 0;
  std::chrono::steady_clock::time_point last_attempt_{};
};

}  // namespace bipedlab::ui
