// mirror: the robot's left-right symmetry — the reflection y → −y through its sagittal plane —
// on the learner's state and action (not in the thesis). A gait reflected is a gait of the same
// robot (the initial gait's p3, p4 are p1, p2 reflected), and the reward is unchanged by it
// (forward speed, tilt, turning rate, |heading|, support, falls). TD3's minibatches may train on
// reflected samples too (learn.learner.mirror, docs/learning.md): a policy learned from
// symmetric data has no preferred side to turn to.
#pragma once

#include <Eigen/Core>

#include "core/robot.h"

namespace bipedlab {

// the learner's state (47: gravity, lin_vel, ang_vel, q, qdot, touch; 48 with the heading ψ)
// reflected: polar vectors (gravity, velocity) negate y; the angular velocity (an axial vector)
// negates x and z; joints by mirror_joints; the feet swap; ψ negates. Throws
// std::invalid_argument on another size
Eigen::VectorXd mirror_state(const Eigen::VectorXd& x);
// the 8 actions (learn/action_space.h) reflected: the left and right pitch outputs swap, the
// coupled hip and ankle rolls negate
Eigen::VectorXd mirror_action(const Eigen::VectorXd& u);

}  // namespace bipedlab
