#include "net/server.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>

#include "core/config.h"
#include "core/gait.h"
#include "net/auth.h"
#include "net/convert.h"
#include "net/frame.h"

namespace bipedlab::net {

namespace asio = boost::asio;
using asio::ip::tcp;

namespace {
// a session id nobody can guess (it is signed in the handshake): 64 random bits, not 0
std::uint64_t random_session_id() {
  const std::string b = random_bytes(8);
  std::uint64_t id = 0;
  for (char c : b) id = id << 8 | static_cast<unsigned char>(c);
  return id ? id : 1;
}

std::chrono::milliseconds ms(double seconds) {
  return std::chrono::milliseconds(static_cast<long>(seconds * 1000.0));
}

std::uint64_t wall_us() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}
}  // namespace

class Server::Session : public std::enable_shared_from_this<Server::Session> {
 public:
  Session(Server& srv, std::shared_ptr<Transport> t, std::uint64_t id)
      : srv_(srv),
        tr_(std::move(t)),
        auth_timer_(srv.io_),
        close_timer_(srv.io_),
        frame_timer_(srv.io_),
        id_(id) {}

  void start() {
    nonce_ = random_bytes(32);
    auto self = shared_from_this();
    // an unauthenticated connection (its TLS handshake included) is closed after the
    // deadline; a wrong answer never extends it
    auth_timer_.expires_after(ms(srv_.cfg_.auth_timeout_s));
    auth_timer_.async_wait([self](const boost::system::error_code& ec) {
      if (ec || self->authed_) return;
      if (!self->started_) return self->close();  // still in the TLS handshake: no channel
      self->fail(wire::ERR_AUTH_TIMEOUT, "authentication timed out");
    });
    tr_->async_start([self](const boost::system::error_code& ec) {
      if (self->closed_) return;
      if (ec) {
        // a wrong key, or not TLS at all (a plain client): nothing but a closed connection
        ++self->srv_.stats_.tls_failures;
        return self->close();
      }
      self->started_ = true;
      if (self->tr_->secure()) ++self->srv_.stats_.tls_connections;
      self->read();
    });
  }

  void close() {
    if (closed_) return;
    closed_ = true;
    auth_timer_.cancel();
    close_timer_.cancel();
    frame_timer_.cancel();
    tr_->close();
    srv_.remove(this);
  }

  // queue a state frame; drop it (counted) when the client does not keep up
  void send_state(const LoopSnapshot& s) {
    if (!subscribed_ || !stream_ || closing_) return;
    if (queue_.size() >= srv_.cfg_.max_queue) {
      ++dropped_;
      ++srv_.stats_.frames_dropped;
      return;
    }
    send(MsgType::kStateFrame, state_payload(s));
  }

  std::string state_payload(const LoopSnapshot& s) {
    wire::StateFrame f;
    fill_state(s, srv_.robot_, truth_, &f);
    f.mutable_counters()->set_frames_dropped(dropped_);
    f.mutable_counters()->set_bad_frames(srv_.stats_.bad_frames);
    f.set_server_time_us(wall_us());
    f.set_controller(is_controller());
    return f.SerializeAsString();
  }

  bool is_controller() const {
    auto c = srv_.controller_.lock();
    return c.get() == this;
  }

  void demote(const std::string& why) { send_error(0, wire::ERR_LEASE_LOST, why, false); }

 private:
  void read() {
    auto self = shared_from_this();
    tr_->async_read_some(
        asio::buffer(buf_), [self](const boost::system::error_code& ec, std::size_t n) {
          if (self->closed_) return;
          if (ec) {
            // the peer left; a frame cut in the middle is counted as a bad frame
            self->decoder_.finish();
            if (self->decoder_.error() == FrameError::kTruncated && !self->closing_)
              ++self->srv_.stats_.bad_frames;
            self->close();
            return;
          }
          self->on_bytes(n);
        });
  }

  void on_bytes(std::size_t n) {
    decoder_.feed(buf_.data(), n);
    Frame f;
    bool whole = false;  // a frame was completed by these bytes
    while (!closing_ && decoder_.next(f)) {
      whole = true;
      handle(f);
    }
    if (closing_) return;
    if (decoder_.error() != FrameError::kNone) {
      auto code = decoder_.error() == FrameError::kUnknownType ? wire::ERR_UNKNOWN_TYPE
                                                               : wire::ERR_BAD_FRAME;
      return reject(code, frame_error_text(decoder_.error()));
    }
    watch_partial_frame(whole);
    read();
  }

  // a frame begun must be complete within frame_timeout_s (a peer stalled mid-frame is closed);
  // the clock starts with the frame's first byte
  void watch_partial_frame(bool frame_completed) {
    if (decoder_.buffered() == 0) {
      if (frame_armed_) frame_timer_.cancel();
      frame_armed_ = false;
      ++frame_watch_;
      return;
    }
    if (frame_armed_ && !frame_completed) return;
    frame_armed_ = true;
    frame_timer_.expires_after(ms(srv_.cfg_.frame_timeout_s));
    auto self = shared_from_this();
    // a wait that expired just as it was re-armed or cancelled is a stale watch: ignored
    const std::uint64_t watch = ++frame_watch_;
    frame_timer_.async_wait([self, watch](const boost::system::error_code& ec) {
      if (ec || self->closed_ || watch != self->frame_watch_) return;
      char text[96];
      std::snprintf(text, sizeof text, "a frame stayed incomplete for %.1f s (%zu bytes)",
                    self->srv_.cfg_.frame_timeout_s, self->decoder_.buffered());
      self->reject(wire::ERR_FRAME_TIMEOUT, text);
    });
  }

  void send(MsgType t, const std::string& payload) {
    if (closed_) return;
    queue_.push_back(std::make_shared<std::string>(encode_frame(t, ++out_seq_, payload)));
    if (!writing_) write_next();
  }

  void write_next() {
    if (queue_.empty()) {
      writing_ = false;
      if (closing_) close();
      return;
    }
    writing_ = true;
    auto self = shared_from_this();
    auto buf = queue_.front();
    tr_->async_write(asio::buffer(*buf),
                     [self, buf](const boost::system::error_code& ec, std::size_t) {
                       if (self->closed_) return;
                       if (ec) {
                         self->close();
                         return;
                       }
                       ++self->srv_.stats_.frames_sent;
                       self->queue_.pop_front();
                       self->write_next();
                     });
  }

  void send_ack(std::uint32_t seq, const std::string& text = "") {
    wire::Ack a;
    a.set_ack_seq(seq);
    a.set_text(text);
    send(MsgType::kAck, a.SerializeAsString());
  }

  void send_error(std::uint32_t seq, wire::ErrorCode code, const std::string& text, bool closing) {
    wire::Error e;
    e.set_ack_seq(seq);
    e.set_code(code);
    e.set_text(text);
    e.set_closing(closing);
    send(MsgType::kError, e.SerializeAsString());
  }

  // an Error, then the connection closes once it is sent (or after 1 s at the latest)
  void fail(wire::ErrorCode code, const std::string& text, std::uint32_t seq = 0) {
    if (closing_ || closed_) return;
    send_error(seq, code, text, true);
    closing_ = true;
    auto self = shared_from_this();
    close_timer_.expires_after(std::chrono::seconds(1));
    close_timer_.async_wait([self](const boost::system::error_code& ec) {
      if (!ec) self->close();
    });
    if (!writing_) close();
  }

  // a frame refused for its form or its place in the protocol: counted, an Error, the close
  void reject(wire::ErrorCode code, const std::string& text, std::uint32_t seq = 0) {
    ++srv_.stats_.bad_frames;
    fail(code, text, seq);
  }

  void handle(const Frame& f) {
    // every sender's sequence numbers increase (docs/protocol.md, Frames)
    if (have_seq_ && f.seq <= last_seq_)
      return reject(wire::ERR_BAD_SEQUENCE,
                    "sequence number " + std::to_string(f.seq) + " after " +
                        std::to_string(last_seq_) + " (they must increase)",
                    f.seq);
    have_seq_ = true;
    last_seq_ = f.seq;
    if (f.type == MsgType::kHello) return on_hello(f);
    if (!hello_)
      return reject(wire::ERR_NOT_AUTHENTICATED, std::string(type_name(f.type)) + " before Hello",
                    f.seq);
    if (!authed_) return on_auth(f);
    on_authed_frame(f);
  }

  void on_hello(const Frame& f) {
    wire::Hello h;
    if (hello_) return reject(wire::ERR_BAD_MESSAGE, "a second Hello (say it once)", f.seq);
    if (!h.ParseFromString(f.payload)) return bad_message(f, "Hello does not parse");
    if (h.protocol_version() != kProtocolVersion)
      return reject(wire::ERR_UNSUPPORTED_VERSION,
                    "Hello asks for protocol version " + std::to_string(h.protocol_version()) +
                        "; this server speaks version " + std::to_string(kProtocolVersion),
                    f.seq);
    hello_ = true;
    send(MsgType::kServerInfo, server_info());
  }

  // who the server is, and this session's challenge
  std::string server_info() const {
    wire::ServerInfo info;
    info.set_protocol_version(kProtocolVersion);
    info.set_server_version("0.1.0");
    info.set_backend(srv_.cfg_.backend);
    if (srv_.cfg_.lockstep) info.add_capabilities("lockstep");
    info.add_capabilities("calibrate");       // MODE_CALIBRATE runs the IMU calibration
    info.add_capabilities("fault_recovery");  // FaultRecovery (type 16) is understood
    if (srv_.cfg_.backend == "sim") {
      info.add_capabilities("sim_controls");
      info.add_capabilities("ground_truth");
    }
    info.set_robot_hash(srv_.robot_.hash());
    info.set_robot_name(srv_.robot_.name());
    info.set_session_id(id_);
    info.set_nonce(nonce_);
    info.set_lockstep(srv_.cfg_.lockstep);
    return info.SerializeAsString();
  }

  void on_auth(const Frame& f) {
    wire::AuthResponse r;
    if (f.type != MsgType::kAuthResponse)
      return reject(wire::ERR_NOT_AUTHENTICATED,
                    std::string(type_name(f.type)) + " before authentication", f.seq);
    if (!r.ParseFromString(f.payload)) return bad_message(f, "AuthResponse does not parse");
    if (!equal_ct(r.hmac(), auth_hmac(srv_.cfg_.key, nonce_, id_))) {
      ++srv_.stats_.auth_failures;
      return fail(wire::ERR_AUTH_FAILED, "authentication failed (wrong key)", f.seq);
    }
    authed_ = true;
    auth_timer_.cancel();
    send_ack(f.seq, "authenticated");
  }

  void on_authed_frame(const Frame& f) {
    switch (f.type) {
      case MsgType::kSubscribe:
        return on_subscribe(f);
      case MsgType::kHeartbeat: {
        wire::Heartbeat h;
        if (!h.ParseFromString(f.payload)) return bad_message(f, "Heartbeat does not parse");
        if (is_controller())
          srv_.loop_.post([](LoopContext& c) { c.supervisor.heartbeat(c.time); });
        return;
      }
      case MsgType::kModeCommand:
      case MsgType::kJointTargets:
      case MsgType::kPostureUpload:
      case MsgType::kGaitUpload:
      case MsgType::kServoWrite:
      case MsgType::kLockstepStep:
      case MsgType::kSimControl:
      case MsgType::kFaultRecovery:
        if (!is_controller())
          return reject(wire::ERR_NOT_CONTROLLER,
                        std::string(type_name(f.type)) + " from an observer (take the lease first)",
                        f.seq);
        ++srv_.stats_.commands;
        return on_command(f);
      default:
        return bad_message(f, std::string(type_name(f.type)) + " is not a client message");
    }
  }

  void bad_message(const Frame& f, const std::string& why) {
    ++srv_.stats_.bad_messages;
    reject(wire::ERR_BAD_MESSAGE, why, f.seq);
  }

  // "" when the targets' expiry is a finite robot time > 0 at most max_expiry_ahead_s after
  // the newest step's, else what is wrong with it
  std::string expiry_problem(double expiry) const {
    char text[128];
    const double now = srv_.robot_time_, ahead = srv_.cfg_.max_expiry_ahead_s;
    if (!std::isfinite(expiry) || expiry <= 0.0)
      std::snprintf(text, sizeof text, "expiry %g: expected a finite robot time > 0 s", expiry);
    else if (expiry > now + ahead)
      std::snprintf(text, sizeof text,
                    "expiry %.3f s is more than %.1f s after the robot time %.3f s", expiry, ahead,
                    now);
    else
      return "";
    return text;
  }

  void on_subscribe(const Frame& f) {
    wire::Subscribe s;
    if (!s.ParseFromString(f.payload)) return bad_message(f, "Subscribe does not parse");
    subscribed_ = true;
    stream_ = s.state_stream();
    truth_ = s.ground_truth() && srv_.cfg_.backend == "sim";
    if (s.role() == wire::ROLE_CONTROLLER) {
      auto cur = srv_.controller_.lock();
      if (cur && cur.get() != this) {
        if (!s.force()) {
          send_error(f.seq, wire::ERR_LEASE_HELD,
                     "another client holds the controller lease (subscribe with force to take it)",
                     false);
          return;
        }
        cur->demote("control taken over by session " + std::to_string(id_));
        srv_.loop_.post([](LoopContext& c) { c.supervisor.controller_lost(c.time); });
      }
      srv_.controller_ = shared_from_this();
      send_ack(f.seq, "controller");
    } else {
      if (is_controller()) {
        srv_.controller_.reset();
        srv_.loop_.post([](LoopContext& c) { c.supervisor.controller_lost(c.time); });
      }
      send_ack(f.seq, "observer");
    }
  }

  // a loop command that acknowledges (or refuses) itself from the loop thread
  void post_command(const Frame& f, std::function<std::string(LoopContext&)> cmd) {
    auto self = shared_from_this();
    const std::uint32_t seq = f.seq;
    srv_.loop_.post(
        [self, seq, cmd](LoopContext& c) {
          std::string err;
          try {
            err = cmd(c);
          } catch (const std::exception& e) {
            err = e.what();
          }
          auto reply = [self, seq, err] {
            if (err.empty()) {
              self->send_ack(seq);
            } else {
              ++self->srv_.stats_.refused;
              self->send_error(seq, wire::ERR_REFUSED, err, false);
            }
          };
          // in lockstep the loop steps on the I/O thread: reply at once, before the step's
          // StateFrame; otherwise hand the reply to the I/O thread
          if (self->srv_.io_.get_executor().running_in_this_thread()) {
            reply();
          } else {
            asio::post(self->srv_.io_, reply);
          }
        },
        seq);
  }

  void on_command(const Frame& f) {
    const RobotDescription& robot = srv_.robot_;
    std::string why;
    switch (f.type) {
      case MsgType::kModeCommand: {
        wire::ModeCommand m;
        if (!m.ParseFromString(f.payload) || !wire::ModeKind_IsValid(m.mode()))
          return bad_message(f, "ModeCommand does not parse");
        Mode mode = from_wire(m.mode());
        return post_command(f, [mode](LoopContext& c) {
          std::string w;
          return c.supervisor.request_mode(mode, c.time, &w) ? std::string() : w;
        });
      }
      case MsgType::kJointTargets: {
        wire::JointTargets t;
        JointVector q;
        if (!t.ParseFromString(f.payload)) return bad_message(f, "JointTargets does not parse");
        if (!joints_from_wire(t.q_rad(), q, &why)) return bad_message(f, "JointTargets: " + why);
        const double expiry = t.expiry();
        why = expiry_problem(expiry);
        if (!why.empty()) return bad_message(f, "JointTargets: " + why);
        // targets are not acknowledged one by one (100 Hz); last_command_seq reports them
        srv_.loop_.post(
            [q, expiry](LoopContext& c) { c.supervisor.external_targets(q, expiry, c.time); },
            f.seq);
        return;
      }
      case MsgType::kPostureUpload: {
        wire::PostureUpload p;
        JointVector q;
        if (!p.ParseFromString(f.payload)) return bad_message(f, "PostureUpload does not parse");
        if (!joints_from_wire(p.q_rad(), q, &why)) return bad_message(f, "PostureUpload: " + why);
        return post_command(f, [q](LoopContext& c) {
          c.supervisor.set_posture(q);
          return std::string();
        });
      }
      case MsgType::kGaitUpload: {
        wire::GaitUpload g;
        if (!g.ParseFromString(f.payload)) return bad_message(f, "GaitUpload does not parse");
        try {
          Gait gait = Gait::parse(g.json(), "uploaded gait", robot);
          return post_command(f, [gait](LoopContext& c) {
            c.supervisor.set_gait(gait);
            return std::string();
          });
        } catch (const ConfigError& e) {
          ++srv_.stats_.refused;
          return send_error(f.seq, wire::ERR_REFUSED, e.what(), false);
        }
      }
      case MsgType::kServoWrite: {
        wire::ServoWrite w;
        if (!w.ParseFromString(f.payload) || w.joint() >= kNumJoints || w.torque_limit() > 1023)
          return bad_message(f, "ServoWrite: expected a joint 0..17 and a torque limit 0..1023");
        return post_command(f, [w](LoopContext& c) {
          auto k = static_cast<std::size_t>(w.joint());
          if (w.set_torque_enable()) c.overrides.torque_enable[k] = w.torque_enable() ? 1 : 0;
          if (w.set_torque_limit())
            c.overrides.torque_limit[k] = static_cast<int>(w.torque_limit());
          return std::string();
        });
      }
      case MsgType::kFaultRecovery: {
        wire::FaultRecovery r;
        if (!r.ParseFromString(f.payload) || (!r.all_servos() && r.joint() >= kNumJoints))
          return bad_message(f, "FaultRecovery: expected a joint 0..17 or all_servos");
        const int joint = r.all_servos() ? -1 : static_cast<int>(r.joint());
        // the loop decides: only in a safe mode, and only if the backend can
        return post_command(f, [joint](LoopContext& c) { return recover_faults(c, joint); });
      }
      case MsgType::kSimControl:
        return on_sim_control(f);
      case MsgType::kLockstepStep:
        return on_step(f);
      default:
        return bad_message(f, "not a command");
    }
  }

  void on_sim_control(const Frame& f) {
    wire::SimControl sc;
    if (!sc.ParseFromString(f.payload)) return bad_message(f, "SimControl does not parse");
    if (srv_.cfg_.backend != "sim")
      return send_error(f.seq, wire::ERR_NOT_SIM, "sim controls on a real robot", false);
    if (sc.has_reset()) {
      const std::string bad = physics_of(sc.reset()).invalid();
      if (!bad.empty()) {
        ++srv_.stats_.refused;
        return send_error(f.seq, wire::ERR_REFUSED,
                          "SimReset: physics." + bad + " out of its range", false);
      }
    }
    return post_command(f, [sc](LoopContext& c) -> std::string {
      if (!c.sim) return "not a simulated robot";
      switch (sc.action_case()) {
        case wire::SimControl::kReset:
          c.sim->reset(sc.reset().seed(), 0.5, physics_of(sc.reset()));
          // the robot was stood up: the estimate starts again from the new standing state, and
          // the supervisor from the new measured posture (not the one before the reset)
          if (c.estimator) c.estimator->reset();
          c.reread = true;
          return "";
        case wire::SimControl::kForce:
          c.sim->apply_force(sc.force().body(), from_vec(sc.force().force()),
                             sc.force().duration_s());
          return "";
        case wire::SimControl::kHold:
          c.sim->hold_body(sc.hold().body(), sc.hold().duration_s());
          return "";
        case wire::SimControl::kFault: {
          if (sc.fault().joint() >= kNumJoints) return "fault: joint out of range";
          ServoFault fault;
          fault.kind = static_cast<ServoFault::Kind>(sc.fault().kind());
          fault.bits = static_cast<std::uint8_t>(sc.fault().bits());
          c.sim->inject_fault(static_cast<int>(sc.fault().joint()), fault);
          return "";
        }
        case wire::SimControl::kBias:
          c.sim->set_imu_bias(from_vec(sc.bias().gyro_rad_s()), from_vec(sc.bias().accel_m_s2()));
          return "";
        default:
          return "SimControl without an action";
      }
    });
  }

  void on_step(const Frame& f) {
    wire::LockstepStep st;
    if (!st.ParseFromString(f.payload)) return bad_message(f, "LockstepStep does not parse");
    if (!srv_.cfg_.lockstep)
      return send_error(f.seq, wire::ERR_NOT_LOCKSTEP, "the resident runs in real time", false);
    if (st.has_targets()) {
      JointVector q;
      std::string why;
      if (!joints_from_wire(st.targets().q_rad(), q, &why))
        return bad_message(f, "LockstepStep targets: " + why);
      const double expiry = st.targets().expiry();
      why = expiry_problem(expiry);
      if (!why.empty()) return bad_message(f, "LockstepStep targets: " + why);
      srv_.loop_.post(
          [q, expiry](LoopContext& c) { c.supervisor.external_targets(q, expiry, c.time); }, f.seq);
    } else {
      srv_.loop_.post([](LoopContext&) {}, f.seq);
    }
    const std::uint32_t n = std::max<std::uint32_t>(1, std::min<std::uint32_t>(st.steps(), 1000));
    auto snap = std::make_shared<LoopSnapshot>();
    for (std::uint32_t k = 0; k < n; ++k) {
      if (!srv_.loop_.step(*snap)) {
        return send_error(f.seq, wire::ERR_INTERNAL, "step failed: " + srv_.loop_.failure(), false);
      }
    }
    // the stepping controller gets the state directly; the others through the stream
    send(MsgType::kStateFrame, state_payload(*snap));
    srv_.broadcast(snap, this);
  }

  Server& srv_;
  std::shared_ptr<Transport> tr_;
  asio::steady_timer auth_timer_, close_timer_, frame_timer_;
  std::uint64_t id_;
  std::array<char, 16384> buf_{};
  FrameDecoder decoder_;
  std::deque<std::shared_ptr<std::string>> queue_;
  std::string nonce_;
  std::uint32_t out_seq_ = 0, last_seq_ = 0;
  std::uint64_t dropped_ = 0, frame_watch_ = 0;
  bool hello_ = false, authed_ = false, subscribed_ = false, stream_ = false, truth_ = false;
  bool writing_ = false, closing_ = false, closed_ = false;
  bool started_ = false, have_seq_ = false, frame_armed_ = false;
};

Server::Server(ServerConfig cfg, ResidentLoop& loop, const RobotDescription& robot)
    : cfg_(std::move(cfg)), loop_(loop), robot_(robot), acceptor_(io_) {}

Server::~Server() { stop(); }

void Server::start() {
  boost::system::error_code ec;
  auto addr = asio::ip::make_address(cfg_.address, ec);
  if (ec) throw std::runtime_error("--listen: '" + cfg_.address + "' is not an IP address");
  if (cfg_.tls == TlsMode::kOff && !cfg_.insecure && !is_loopback(cfg_.address))
    throw std::invalid_argument("refusing to serve " + cfg_.address +
                                " without TLS: its connections would travel unencrypted "
                                "(--insecure serves it so anyway)");
  if (cfg_.tls != TlsMode::kOff && !tls_)
    tls_ = std::make_unique<asio::ssl::context>(make_tls_context(cfg_.key, true));
  tcp::endpoint ep(addr, cfg_.port);
  acceptor_.open(ep.protocol(), ec);
  if (!ec) acceptor_.set_option(tcp::acceptor::reuse_address(true), ec);
  if (!ec) acceptor_.bind(ep, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec)
    throw std::runtime_error("cannot listen on " + cfg_.address + ":" + std::to_string(cfg_.port) +
                             ": " + ec.message());
  port_ = acceptor_.local_endpoint().port();
  accept();
  started_ = true;
  thread_ = std::thread([this] {
    if (cfg_.on_io_thread) cfg_.on_io_thread();
    io_.run();
  });
}

void Server::stop() {
  if (!started_) return;
  started_ = false;
  asio::post(io_, [this] {
    boost::system::error_code ec;
    acceptor_.close(ec);
    auto all = sessions_;
    for (auto& s : all) s->close();
    io_.stop();
  });
  if (thread_.joinable()) thread_.join();
}

std::size_t Server::clients() const {
  std::lock_guard<std::mutex> lk(count_mu_);
  return count_;
}

void Server::accept() {
  acceptor_.async_accept([this](const boost::system::error_code& ec, tcp::socket sock) {
    if (ec) {
      if (ec != asio::error::operation_aborted) accept();
      return;
    }
    boost::system::error_code ig;
    sock.set_option(tcp::no_delay(true), ig);
    const auto peer = sock.remote_endpoint(ig).address().to_string();
    // TLS for every connection not over loopback (kAuto), for all (kOn) or none (kOff)
    const bool tls = cfg_.tls == TlsMode::kOn || (cfg_.tls == TlsMode::kAuto && !is_loopback(peer));
    if (cfg_.insecure && cfg_.log)
      cfg_.log("INSECURE: plain connection from " + peer +
               " (--insecure: anyone on the path can read the robot's state and drive it)");
    adopt(make_transport(std::move(sock), tls ? tls_.get() : nullptr, true));
    accept();
  });
}

void Server::adopt(std::shared_ptr<Transport> t) {
  if (t->secure() && !tls_)
    tls_ = std::make_unique<asio::ssl::context>(make_tls_context(cfg_.key, true));
  auto s = std::make_shared<Session>(*this, std::move(t), random_session_id());
  sessions_.insert(s);
  {
    std::lock_guard<std::mutex> lk(count_mu_);
    count_ = sessions_.size();
  }
  ++stats_.connections;
  s->start();
}

void Server::remove(Session* s) {
  auto c = controller_.lock();
  if (c.get() == s) {
    controller_.reset();
    // the controller is gone: the supervisor treats it as a silent watchdog
    loop_.post([](LoopContext& ctx) { ctx.supervisor.controller_lost(ctx.time); });
  }
  for (auto it = sessions_.begin(); it != sessions_.end(); ++it) {
    if (it->get() == s) {
      // keep the session alive until its handlers have returned
      auto keep = *it;
      sessions_.erase(it);
      asio::post(io_, [keep] {});
      break;
    }
  }
  std::lock_guard<std::mutex> lk(count_mu_);
  count_ = sessions_.size();
}

void Server::publish(const LoopSnapshot& s) {
  robot_time_ = s.raw.time;
  // in lockstep the step handler replies to the stepper and streams to the others itself
  if (!started_ || cfg_.lockstep) return;
  auto copy = std::make_shared<const LoopSnapshot>(s);
  asio::post(io_, [this, copy] { broadcast(copy, nullptr); });
}

void Server::broadcast(const std::shared_ptr<const LoopSnapshot>& s, const Session* except) {
  auto all = sessions_;
  for (auto& ses : all)
    if (ses.get() != except) ses->send_state(*s);
}

}  // namespace bipedlab::net
