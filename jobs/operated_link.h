// operated_link: the episodes of a robot without simulator resets. Where a simulated robot is
// reset before each episode, this link asks the operator (jobs/operator.h) — before each
// episode, and first after each fall the estimator detected — and goes on only once the robot
// stands upright and still (UprightGate). Waiting is not learning time: the counts say how
// often and how long the operator was needed (docs/operator.md).
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "jobs/control_link.h"
#include "jobs/operator.h"

namespace bipedlab {

struct UprightConfig {
  double tilt_deg = 10.0;     // the estimator's tilt from the upright at most this
  double still_deg_s = 15.0;  // the estimated angular velocity at most this
  double hold_s = 1.0;        // both conditions and both feet in contact for this long
  double timeout_s = 20.0;    // robot time after a continue before the operator is asked again
};

// "upright and still": the estimate is valid, tilted at most tilt_deg, turning at most
// still_deg_s, both touch sensors pressed — for hold_s of consecutive frames
class UprightGate {
 public:
  explicit UprightGate(const UprightConfig& c) : cfg_(c) {}
  // one frame; true once the robot has been upright and still for hold_s
  bool update(const wire::StateFrame& f);
  void restart() { since_ = -1.0; }
  // the estimator's tilt from the upright −z of the head frame (deg; 180 when no estimate)
  static double tilt_deg(const wire::StateFrame& f);

 private:
  UprightConfig cfg_;
  double since_ = -1.0;  // robot time the conditions began to hold (-1: they do not)
};

// what the operator did for a job
struct OperatorCounts {
  int episode_starts = 0;  // episode-start prompts answered with continue
  int fall_resets = 0;     // fall prompts answered with continue
  int retries = 0;         // prompts again because the robot did not stand upright and still
  double wait_s = 0.0;     // wall clock spent waiting for the operator's answers
  double upright_s = 0.0;  // robot time from a continue until upright and still
  double max_start_tilt_deg = 0.0;  // the largest tilt at the start of an episode
  int getups = 0;                   // falls the robot got up from by itself (getup mode; set_getup)
  int getup_failures = 0;           // its tries that failed (then the operator was asked)
  // the robot put back on its feet: falls plus episode starts
  int resets() const { return episode_starts + fall_resets; }
};

class OperatedLink : public ControlLink {
 public:
  using Note = std::function<void(const std::string&)>;
  // `note` (may be empty) receives each prompt and answer, e.g. for the session log
  OperatedLink(std::unique_ptr<ControlLink> inner, std::unique_ptr<Operator> op,
               UprightConfig cfg = {}, Note note = {});
  bool send_mode(wire::ModeKind m, std::string* why) override;
  bool sim_control(const wire::SimControl& c, std::string* why) override;
  // forwards; a fall the estimator detects here is the next start_episode's fall prompt
  bool step(const JointVector* targets, wire::StateFrame& out, std::string* why) override;
  bool lockstep() const override { return inner_->lockstep(); }
  bool has_truth() const override { return inner_->has_truth(); }
  bool sim_resets() const override { return false; }
  // after a fall: the fall prompt; then the episode-start prompt; each answered continue waits
  // until the robot stands upright and still. A physics variation is refused (no resets)
  bool start_episode(std::uint64_t seed, const PhysicsVariation* physics,
                     std::string* why) override;
  // after a fall, first the robot's getup mode (its motion, then upright and still); the
  // operator is asked only when it is refused, fails or times out (getup_timeout_s)
  void set_getup(bool on, double getup_timeout_s = 30.0) {
    getup_ = on;
    getup_timeout_s_ = getup_timeout_s;
  }
  const OperatorCounts& counts() const { return counts_; }
  int falls_seen() const { return falls_; }

 private:
  // ask until answered continue and the robot stands upright and still
  bool put_back(OperatorPrompt::Kind kind, std::string& why);
  bool ask(OperatorPrompt::Kind kind, const std::string& text, std::string& why);
  // stand mode, then step until upright and still; false on a timeout (why empty) or an error
  bool wait_upright(std::string& why);
  // the getup mode from where the robot lies: true when it stands upright and still after it;
  // false (a note says why) when refused, failed or timed out; why set only on a link error
  bool get_up(std::string& why);
  std::string state_text() const;

  std::unique_ptr<ControlLink> inner_;
  std::unique_ptr<Operator> op_;
  UprightConfig cfg_;
  Note note_;
  OperatorCounts counts_;
  wire::StateFrame last_;
  bool have_last_ = false;
  bool falling_ = false;       // the last frame's fall flag
  bool fall_pending_ = false;  // a fall since the last start_episode
  int falls_ = 0;
  int episodes_ = 0;
  bool getup_ = false;
  double getup_timeout_s_ = 30.0;
};

// what the operator (and the getup mode) did for a job, as a report's "operator" object
// (docs/operator.md)
nlohmann::json operator_report(const OperatedLink& link);

}  // namespace bipedlab
