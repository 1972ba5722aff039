#include "ui/session.h"

#include "net/auth.h"

namespace bipedlab::ui {

namespace {
constexpr double kConnectTimeoutS = 3.0;
// a refusal the client does not retry shows as "server: ..." and no new attempts for longer
// than the longest backoff (5 s)
constexpr auto kNoRetryAfter = std::chrono::seconds(7);

bool starts_with(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }

// the client's error text, said for the operator
QString explain(const std::string& err) {
  QString e = QString::fromStdString(err);
  if (e.contains("authentication failed")) return e + " — check the key file";
  if (e.contains("controller lease"))
    return "another client holds the controller lease — connect as observer, or tick "
           "\"take over\"";
  return e;
}
}  // namespace

const char* link_name(Link l) {
  switch (l) {
    case Link::kOff:
      return "off";
    case Link::kStarting:
      return "connecting";
    case Link::kLive:
      return "live";
    case Link::kRetrying:
      return "reconnecting";
    case Link::kFailed:
      return "refused";
  }
  return "?";
}

Session::Session(QObject* parent)
    : QObject(parent),
      robot_(RobotDescription::load(RobotDescription::default_path())),
      feed_(std::make_shared<StateFeed>()),
      recording_(std::make_shared<RecorderSlot>()) {}

Session::~Session() {
  // wait for an opening in flight (bounded by the connect timeout), then close everything
  if (pending_.valid()) {
    Opened r = pending_.get();
    if (r.client) r.client->close();
    if (r.robot && !embedded_) embedded_ = std::move(r.robot);
  }
  if (client_) client_->close();
  client_.reset();
  for (auto& t : retired_) t.join();
  embedded_.reset();
}

void Session::retire(std::shared_ptr<net::Client> c) {
  if (!c) return;
  // close() joins the client's I/O thread, which may sit in a name lookup: not on the GUI thread
  retired_.emplace_back([c] { c->close(); });
}

void Session::set_state(Link l, const QString& msg) {
  if (l == link_ && msg == message_) return;  // the message names the role
  link_ = l;
  message_ = msg;
  emit changed();
}

QString Session::where() const {
  if (ep_.address.empty()) {
    if (embedded_) return QString("embedded sim (127.0.0.1:%1)").arg(embedded_->port());
    return "embedded sim";
  }
  return QString::fromStdString(ep_.address);
}

std::uint64_t Session::reconnects() const { return client_ ? client_->reconnects() : 0; }

bool Session::open(const Endpoint& ep) {
  close();
  ep_ = ep;
  net::ClientOptions opts;
  opts.name = "bipedlab-app";
  opts.controller = ep.controller;
  opts.force = ep.force;
  opts.ground_truth = ep.ground_truth;
  opts.reconnect = true;
  if (!ep.address.empty() && !net::parse_host_port(ep.address, opts.host, opts.port)) {
    set_state(Link::kFailed,
              QString("bad address '%1': expected HOST:PORT (or empty for the embedded robot)")
                  .arg(QString::fromStdString(ep.address)));
    return false;
  }
  try {
    opts.key = ep.key_file.empty() ? net::load_or_create_key(net::default_key_path())
                                   : net::load_key(ep.key_file);
  } catch (const std::exception& e) {
    set_state(Link::kFailed, QString("key: %1").arg(e.what()));
    return false;
  }
  // a remote robot: the embedded one is no longer needed
  if (!ep.address.empty() && embedded_) {
    auto* r = embedded_.release();
    retired_.emplace_back([r] { delete r; });
  }
  const bool start_robot = ep.address.empty() && !embedded_;
  if (ep.address.empty() && embedded_) opts.port = embedded_->port();
  // every connection its own feed: a closing client's last frames never mix in
  feed_ = std::make_shared<StateFeed>();
  fatal_ = false;
  was_live_ = false;
  controller_ = false;
  last_error_.clear();
  last_reconnects_ = 0;
  last_attempt_ = std::chrono::steady_clock::now();
  info_.Clear();
  auto feed = feed_;
  auto recording = recording_;
  pending_ = std::async(std::launch::async, [opts, start_robot, feed, recording]() mutable {
    Opened r;
    if (start_robot) {
      try {
        RobotSpec spec;  // the app's own robot: real time, seed 1, the default estimator
        spec.key = opts.key;
        spec.lockstep = false;
        RobotHandle h = bipedlab::start_robot(spec);
        r.robot = std::move(h.embedded);
        opts.port = h.client.port;
      } catch (const std::exception& e) {
        r.error = std::string("the embedded robot did not start: ") + e.what();
        r.fatal = true;
        return r;
      }
    }
    r.client = std::make_shared<net::Client>(opts);
    // the I/O thread: into the recording (every frame), then to the GUI
    r.client->on_state([feed, recording](const wire::StateFrame& f, net::Clock::time_point t) {
      if (auto rec = recording->get()) rec->state(f);
      feed->push(f, t);
    });
    const auto t0 = std::chrono::steady_clock::now();
    r.ok = r.client->connect(kConnectTimeoutS);
    if (!r.ok) {
      r.error = r.client->error();
      // with reconnect on, connect() returns before its timeout only when refused for good
      r.fatal = std::chrono::steady_clock::now() - t0 <
                std::chrono::duration<double>(kConnectTimeoutS * 0.9);
    }
    return r;
  });
  set_state(Link::kStarting, start_robot ? QString("starting the embedded simulated robot…")
                                         : QString("connecting to %1…").arg(where()));
  return true;
}

void Session::close() {
  if (pending_.valid()) {
    // an opening in flight: let a worker wait for it and close what it opened
    auto fut = std::make_shared<std::future<Opened>>(std::move(pending_));
    retired_.emplace_back([fut] {
      Opened r = fut->get();
      if (r.client) r.client->close();
    });
  }
  retire(std::move(client_));
  client_.reset();
  controller_ = false;
  stop_when_live_ = false;
  set_state(Link::kOff, "not connected");
}

void Session::poll() {
  const auto now = std::chrono::steady_clock::now();
  if (pending_.valid()) {
    if (pending_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
    Opened r = pending_.get();
    if (r.robot) embedded_ = std::move(r.robot);
    client_ = r.client;
    fatal_ = r.fatal;
    last_error_ = r.error;
    last_attempt_ = now;
    if (!client_) {
      set_state(Link::kFailed, QString::fromStdString(r.error));
      return;
    }
  }
  if (!client_) return;
  if (client_->connected()) {
    if (!was_live_) {
      info_ = client_->server_info();
      if (auto rec = recording_->get()) rec->server_info(info_);
    }
    was_live_ = true;
    controller_ = client_->is_controller();
    QString msg = QString("live: %1 of %2").arg(controller_ ? "controller" : "observer", where());
    if (ep_.controller && !controller_)
      msg = QString(
                "observer: another client took the controller lease (take over to "
                "command) — %1")
                .arg(where());
    if (!info_.robot_hash().empty() && info_.robot_hash() != robot_.hash())
      msg += " — warning: the robot's description differs from this app's";
    set_state(Link::kLive, msg);
    if (stop_when_live_ && controller_) {
      stop_when_live_ = false;
      if (client_->send_mode(wire::MODE_STOP) != 0) {
        if (auto rec = recording_->get()) rec->mode_command(wire::MODE_STOP);
      }
    }
    return;
  }
  controller_ = false;
  const std::string err = client_->error();
  const std::uint64_t rc = client_->reconnects();
  if (rc != last_reconnects_) {
    last_reconnects_ = rc;
    last_attempt_ = now;
  }
  const bool failed =
      fatal_ || (starts_with(err, "server: ") && now - last_attempt_ > kNoRetryAfter);
  const QString e = explain(err);
  if (failed) {
    set_state(Link::kFailed, QString("refused by %1: %2").arg(where(), e));
  } else if (was_live_) {
    set_state(Link::kRetrying,
              QString("connection lost: %1 — reconnecting (attempt %2)").arg(e).arg(rc));
  } else {
    set_state(Link::kRetrying,
              QString("cannot reach %1: %2 — retrying (attempt %3)").arg(where(), e).arg(rc));
  }
}

void Session::set_recorder(std::shared_ptr<rec::SessionRecorder> r) {
  if (r && link_ == Link::kLive) r->server_info(info_);
  recording_->set(std::move(r));
}

bool Session::send_mode(wire::ModeKind m) {
  if (!controller() || client_->send_mode(m) == 0) return false;
  if (auto rec = recording_->get()) rec->mode_command(m);
  return true;
}

bool Session::send_servo_write(const wire::ServoWrite& w) {
  if (!controller() || client_->send_servo_write(w) == 0) return false;
  if (auto rec = recording_->get()) rec->servo_write(w);
  return true;
}

bool Session::send_sim_control(const wire::SimControl& c) {
  if (!controller() || client_->send_sim_control(c) == 0) return false;
  if (auto rec = recording_->get()) rec->sim_control(c);
  return true;
}

bool Session::send_posture(const JointVector& q) {
  if (!controller() || client_->send_posture(q) == 0) return false;
  if (auto rec = recording_->get()) rec->posture(q);
  return true;
}

bool Session::send_gait(const std::string& json) {
  if (!controller() || client_->send_gait(json) == 0) return false;
  if (auto rec = recording_->get()) rec->gait_upload(json);
  return true;
}

void Session::emergency_stop() {
  if (controller()) {
    send_mode(wire::MODE_STOP);
    return;
  }
  // not the controller: take the lease and stop once live (also while reconnecting)
  Endpoint e = ep_;
  e.controller = true;
  e.force = true;
  if (link_ == Link::kRetrying || link_ == Link::kStarting) {
    if (ep_.controller && ep_.force) {
      stop_when_live_ = true;
      return;
    }
  }
  open(e);
  stop_when_live_ = true;
}

}  // namespace bipedlab::ui
