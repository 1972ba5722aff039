#include "jobs/operated_link.h"

#include <chrono>
#include <cmath>
#include <sstream>

#include "net/convert.h"

namespace bipedlab {

namespace {
constexpr double kDeg = M_PI / 180.0;
}

double UprightGate::tilt_deg(const wire::StateFrame& f) {
  const Eigen::Vector3d g = net::from_vec(f.estimate().gravity());
  if (!f.estimate().valid() || g.norm() < 1e-6) return 180.0;
  return std::atan2(g.head<2>().norm(), -g.z()) / kDeg;  // as the estimator's fall detection
}

bool UprightGate::update(const wire::StateFrame& f) {
  const Eigen::Vector3d w = net::from_vec(f.estimate().angular_velocity());
  const bool ok = tilt_deg(f) <= cfg_.tilt_deg && w.norm() <= cfg_.still_deg_s * kDeg &&
                  f.touch_left() && f.touch_right();
  if (!ok) {
    since_ = -1.0;
    return false;
  }
  if (since_ < 0.0) since_ = f.time();
  // hold_s of frames 10 ms apart: the first frame counts as one period
  return f.time() - since_ + 0.01 >= cfg_.hold_s - 1e-9;
}

OperatedLink::OperatedLink(std::unique_ptr<ControlLink> inner, std::unique_ptr<Operator> op,
                           UprightConfig cfg, Note note)
    : inner_(std::move(inner)), op_(std::move(op)), cfg_(cfg), note_(std::move(note)) {}

bool OperatedLink::send_mode(wire::ModeKind m, std::string* why) {
  return inner_->send_mode(m, why);
}

bool OperatedLink::sim_control(const wire::SimControl& c, std::string* why) {
  return inner_->sim_control(c, why);
}

bool OperatedLink::step(const JointVector* targets, wire::StateFrame& out, std::string* why) {
  if (!inner_->step(targets, out, why)) return false;
  const bool falling = out.estimate().falling() || out.mode() == wire::MODE_PROTECT;
  if (falling && !falling_) {
    ++falls_;
    fall_pending_ = true;
  }
  falling_ = falling;
  last_ = out;
  have_last_ = true;
  return true;
}

bool OperatedLink::start_episode(std::uint64_t seed, const PhysicsVariation* physics,
                                 std::string* why) {
  (void)seed;  // a person's hands have no seed
  if (physics) {
    if (why)
      *why =
          "the robot's physics can only vary on a simulated robot with resets (learn.randomize; "
          "this robot has none)";
    return false;
  }
  std::string local;
  std::string& err = why ? *why : local;
  if (fall_pending_ && getup_) {
    if (get_up(err)) {
      ++counts_.getups;
      fall_pending_ = false;
    } else if (!err.empty()) {
      return false;
    } else {
      ++counts_.getup_failures;
    }
  }
  if (fall_pending_ && !put_back(OperatorPrompt::Kind::kFall, err)) return false;
  fall_pending_ = false;
  if (!put_back(OperatorPrompt::Kind::kEpisodeStart, err)) return false;
  ++episodes_;
  if (have_last_)
    counts_.max_start_tilt_deg = std::max(counts_.max_start_tilt_deg, UprightGate::tilt_deg(last_));
  return true;
}

bool OperatedLink::put_back(OperatorPrompt::Kind kind, std::string& why) {
  const bool fall = kind == OperatorPrompt::Kind::kFall;
  // the fallen robot goes limp for the person's hands (from protect or a failed getup too); the
  // standing one holds p0 while it is carried back to the start
  const wire::ModeKind before = fall ? wire::MODE_RELAX : wire::MODE_STAND;
  if (!(fall && last_.mode() == wire::MODE_RELAX) && !inner_->send_mode(before, &why)) return false;
  const std::string text =
      fall ? "Robot fell: stand it up in p0, then press Continue"
           : "Episode " + std::to_string(episodes_ + 1) +
                 ": put the robot at the start, standing in p0, then press Continue";
  if (!ask(kind, text, why)) return false;
  (fall ? counts_.fall_resets : counts_.episode_starts)++;
  for (;;) {
    why.clear();
    if (wait_upright(why)) return true;
    if (!why.empty()) return false;
    ++counts_.retries;
    if (!ask(OperatorPrompt::Kind::kNotUpright,
             "The robot does not stand upright and still: stand it up in p0, then press "
             "Continue",
             why))
      return false;
  }
}

bool OperatedLink::ask(OperatorPrompt::Kind kind, const std::string& text, std::string& why) {
  OperatorPrompt p{kind, text, state_text()};
  if (note_) note_("operator prompt (" + std::string(prompt_kind_name(kind)) + "): " + text);
  const auto t0 = std::chrono::steady_clock::now();
  const bool go = op_->ask(p, &why);
  counts_.wait_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (note_) note_(go ? "operator: continue" : "operator: stop (" + why + ")");
  return go;
}

bool OperatedLink::wait_upright(std::string& why) {
  if (!inner_->send_mode(wire::MODE_STAND, &why)) return false;
  UprightGate gate(cfg_);
  wire::StateFrame f;
  const long long steps = std::llround(cfg_.timeout_s / 0.01);
  for (long long k = 0; k < steps; ++k) {
    if (!inner_->step(nullptr, f, &why)) return false;
    last_ = f;
    have_last_ = true;
    falling_ = f.estimate().falling() || f.mode() == wire::MODE_PROTECT;
    counts_.upright_s += 0.01;
    if (gate.update(f)) return true;
  }
  return false;  // timed out: why stays empty
}

bool OperatedLink::get_up(std::string& why) {
  auto note = [this](const std::string& t) {
    if (note_) note_(t);
  };
  wire::StateFrame f;
  // the motion is chosen from the gravity at the request: let the robot come to rest first
  // (turning slower than still_deg_s for 0.5 s; 3 s at most)
  double still_since = -1.0;
  for (int k = 0; k < 300; ++k) {
    if (!inner_->step(nullptr, f, &why)) return false;
    if (net::from_vec(f.estimate().angular_velocity()).norm() > cfg_.still_deg_s * kDeg)
      still_since = -1.0;
    else if (still_since < 0.0)
      still_since = f.time();
    if (still_since >= 0.0 && f.time() - still_since >= 0.5) break;
  }
  // a refusal (on its side, no motion for it) comes with the request's reply: in lockstep at the
  // next step
  std::string refused;
  if (!inner_->send_mode(wire::MODE_GETUP, &refused) || !inner_->step(nullptr, f, &refused)) {
    if (refused.find("refused") == std::string::npos) {
      why = refused;  // the link failed
      return false;
    }
    note("getup: " + refused + "; the operator stands the robot up");
    return false;
  }
  note("getup: the robot gets up by itself");
  const long long steps = std::llround(getup_timeout_s_ / 0.01);
  for (long long k = 0; k < steps; ++k) {
    if (!inner_->step(nullptr, f, &why)) return false;
    last_ = f;
    have_last_ = true;
    if (f.status() == "getup: done") {
      if (wait_upright(why)) return true;
      if (!why.empty()) return false;
      break;
    }
    if (f.status().rfind("getup: failed", 0) == 0) break;
  }
  note("getup: it did not stand up (" + f.status() + "); the operator stands the robot up");
  return false;
}

std::string OperatedLink::state_text() const {
  if (!have_last_) return "no state yet";
  std::ostringstream s;
  s.precision(3);
  s << "tilt " << UprightGate::tilt_deg(last_) << " deg, feet: "
    << (last_.touch_left() ? (last_.touch_right() ? "both" : "left")
                           : (last_.touch_right() ? "right" : "none"))
    << ", mode " << last_.status();
  return s.str();
}

nlohmann::json operator_report(const OperatedLink& link) {
  const OperatorCounts& c = link.counts();
  return {{"resets", c.resets()},
          {"episode_starts", c.episode_starts},
          {"fall_resets", c.fall_resets},
          {"retries", c.retries},
          {"falls_seen", link.falls_seen()},
          {"wait_s", c.wait_s},
          {"upright_s", c.upright_s},
          {"max_start_tilt_deg", c.max_start_tilt_deg},
          {"getups", c.getups},
          {"getup_failures", c.getup_failures}};
}

}  // namespace bipedlab
