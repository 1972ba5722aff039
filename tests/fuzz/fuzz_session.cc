// libFuzzer target: the server's session state machine. An input is a sequence of operations by
// up to three peers — Hello, the right or a wrong AuthResponse, Subscribe as controller or
// observer, commands, targets with any expiry, lockstep steps, raw bytes, hang-ups — each
// delivered through an in-memory transport (memory_transport.h) to the real server (net/) of a
// lockstep resident on the simulated robot. Every byte the server writes is checked:
//   - it decodes as frames, their sequence numbers increasing;
//   - before its authentication's Ack a peer gets only ServerInfo and Error;
//   - nothing follows a closing Error, and the server then closes the connection.
#include <fuzzer/FuzzedDataProvider.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "core/gait.h"
#include "core/resident_loop.h"
#include "net/auth.h"
#include "net/bipedlab.pb.h"
#include "net/frame.h"
#include "net/server.h"
#include "sim/sim_backend.h"
#include "tests/fuzz/memory_transport.h"

using namespace bipedlab;
using namespace bipedlab::net;
using bipedlab::net::fuzz::MemoryTransport;

namespace {

const std::string kKey(32, '\x5a');

[[noreturn]] void violated(const char* what) {
  std::fprintf(stderr, "fuzz_session: invariant violated: %s\n", what);
  std::abort();
}

// the resident: the simulated robot in lockstep, its loop, and its server (never started: the
// harness runs its io_context)
struct Resident {
  RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  Gait gait = Gait::load(Gait::default_path(), robot);
  std::unique_ptr<sim::SimBackend> backend;
  std::unique_ptr<ResidentLoop> loop;
  std::unique_ptr<Server> server;

  Resident() {
    backend = std::make_unique<sim::SimBackend>(
        robot, sim::RobotModel::load(sim::RobotModel::default_path(), robot),
        sim::SimConfig::load(sim::SimConfig::default_path()), 1, sim::Clock::kLockstep);
    backend->set_standing_posture(gait.postures[0]);
    if (backend->configure() != Result::kOk) violated("the simulated robot does not configure");
    loop = std::make_unique<ResidentLoop>(*backend, robot, gait, SupervisorConfig{}, true);
    ServerConfig cfg;
    cfg.key = kKey;
    cfg.lockstep = true;
    server = std::make_unique<Server>(cfg, *loop, robot);
    loop->set_publisher([this](const LoopSnapshot& s) { server->publish(s); });
    loop->start();
  }
  void poll() {
    auto& io = server->io_context();
    io.restart();
    while (io.poll() > 0) {
    }
  }
};

// one peer's connection and what the harness knows of it
struct Peer {
  std::shared_ptr<MemoryTransport> t;
  std::uint32_t seq = 0;  // the last sequence number sent
  FrameDecoder dec;
  std::size_t checked = 0;  // bytes of t->written decoded so far
  wire::ServerInfo info;
  bool authed = false, closing_error = false, any = false;
  std::uint32_t server_seq = 0;

  // decode what the server wrote since the last check, against the invariants
  void check() {
    dec.feed(t->written.data() + checked, t->written.size() - checked);
    checked = t->written.size();
    Frame f;
    while (dec.next(f)) {
      if (closing_error) violated("a frame after a closing Error");
      if (any && f.seq <= server_seq) violated("the server's sequence numbers do not increase");
      any = true;
      server_seq = f.seq;
      if (f.type == MsgType::kServerInfo) {
        if (!info.ParseFromString(f.payload)) violated("a ServerInfo that does not parse");
      } else if (f.type == MsgType::kError) {
        wire::Error e;
        if (!e.ParseFromString(f.payload)) violated("an Error that does not parse");
        closing_error = e.closing();
      } else if (f.type == MsgType::kAck && !authed) {
        wire::Ack a;
        if (!a.ParseFromString(f.payload) || a.text() != "authenticated")
          violated("an Ack before authentication");
        authed = true;
      } else if (!authed) {
        violated("a frame other than ServerInfo, Error or Ack before authentication");
      }
    }
    if (dec.error() != FrameError::kNone) violated("the server wrote a bad frame");
  }
};

// the next sequence number: increasing, now and then the last one again (refused)
std::uint32_t next_seq(Peer& p, FuzzedDataProvider& in) {
  if (in.ConsumeIntegralInRange(0, 15) == 0 && p.seq > 0) return p.seq;
  return ++p.seq;
}

void send(Peer& p, FuzzedDataProvider& in, MsgType t, const std::string& payload) {
  p.t->deliver(encode_frame(t, next_seq(p, in), payload));
}

double fuzzed_time(FuzzedDataProvider& in) {
  switch (in.ConsumeIntegralInRange(0, 3)) {
    case 0:
      return in.ConsumeFloatingPoint<double>();  // anything: NaN, infinities, huge
    case 1:
      return 0.0;
    default:
      return in.ConsumeFloatingPointInRange(-0.5, 2.0);
  }
}

wire::JointTargets fuzzed_targets(FuzzedDataProvider& in) {
  wire::JointTargets t;
  const int n = in.ConsumeBool() ? kNumJoints : in.ConsumeIntegralInRange(0, 20);
  for (int i = 0; i < n; ++i) t.add_q_rad(in.ConsumeFloatingPointInRange(-2.0, 2.0));
  if (in.ConsumeBool()) t.set_expiry(fuzzed_time(in));
  return t;
}

// one operation of one peer
void operate(Peer& p, FuzzedDataProvider& in) {
  switch (in.ConsumeIntegralInRange(0, 9)) {
    case 0: {
      wire::Hello h;
      h.set_protocol_version(
          in.ConsumeIntegralInRange(0, 7) == 0 ? in.ConsumeIntegral<std::uint8_t>() : 1);
      return send(p, in, MsgType::kHello, h.SerializeAsString());
    }
    case 1: {
      wire::AuthResponse r;
      const std::string key = in.ConsumeIntegralInRange(0, 7) == 0 ? std::string(32, 'x') : kKey;
      r.set_hmac(auth_hmac(key, p.info.nonce(), p.info.session_id()));
      return send(p, in, MsgType::kAuthResponse, r.SerializeAsString());
    }
    case 2: {
      wire::Subscribe s;
      s.set_role(in.ConsumeBool() ? wire::ROLE_CONTROLLER : wire::ROLE_OBSERVER);
      s.set_force(in.ConsumeBool());
      s.set_ground_truth(in.ConsumeBool());
      s.set_state_stream(in.ConsumeBool());
      return send(p, in, MsgType::kSubscribe, s.SerializeAsString());
    }
    case 3: {
      // any client message type with any payload, but a LockstepStep (case 6 bounds its steps)
      auto type = static_cast<MsgType>(in.ConsumeIntegralInRange(1, int{kMaxMsgType}));
      if (type == MsgType::kLockstepStep) type = MsgType::kHeartbeat;
      return send(p, in, type, in.ConsumeBytesAsString(in.ConsumeIntegralInRange(0, 600)));
    }
    case 4: {
      wire::ModeCommand m;
      m.set_mode(static_cast<wire::ModeKind>(in.ConsumeIntegralInRange(0, 9)));
      return send(p, in, MsgType::kModeCommand, m.SerializeAsString());
    }
    case 5:
      return send(p, in, MsgType::kJointTargets, fuzzed_targets(in).SerializeAsString());
    case 6: {
      wire::LockstepStep st;
      st.set_steps(in.ConsumeIntegralInRange(0, 3));
      if (in.ConsumeBool()) *st.mutable_targets() = fuzzed_targets(in);
      return send(p, in, MsgType::kLockstepStep, st.SerializeAsString());
    }
    case 7:  // raw bytes: frames cut anywhere, garbage
      return p.t->deliver(in.ConsumeBytesAsString(in.ConsumeIntegralInRange(0, 64)));
    case 8:
      return p.t->hang_up();
    default:
      return send(p, in, MsgType::kHeartbeat, wire::Heartbeat().SerializeAsString());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Resident* resident = new Resident();  // kept across inputs (the model loads once)
  if (!resident->loop->failure().empty()) {
    // a robot the fuzzer broke (e.g. with its forces) is replaced, not fuzzed further
    delete resident;
    resident = new Resident();
  }
  FuzzedDataProvider in(data, size);
  std::vector<Peer> peers(3);
  auto& io = resident->server->io_context();
  for (auto& p : peers) {
    p.t = std::make_shared<MemoryTransport>(io);
    resident->server->adopt(p.t);
  }
  resident->poll();
  for (int ops = 0; ops < 64 && in.remaining_bytes() > 0; ++ops) {
    Peer& p = peers[in.ConsumeIntegralInRange<std::size_t>(0, peers.size() - 1)];
    operate(p, in);
    resident->poll();
    for (auto& q : peers) q.check();
  }
  // what was queued for the loop is applied, its replies sent; then everyone leaves
  LoopSnapshot snap;
  resident->loop->step(snap);
  resident->poll();
  for (auto& p : peers) {
    p.check();
    if (p.closing_error && !p.t->closed_by_server) violated("a closing Error without the close");
    p.t->hang_up();
  }
  resident->poll();
  if (resident->server->clients() != 0) violated("a session outlived its connection");
  return 0;
}
