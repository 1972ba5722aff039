#include "learn/mirror.h"

#include <stdexcept>
#include <string>

#include "core/observation.h"
#include "learn/action_space.h"

namespace bipedlab {

namespace {
// the joints about the x or z axis (shoulder and hip rolls, hip yaws, ankle rolls: thesis
// indices), whose angles a reflection negates
bool about_x_or_z(int j) {
  return j == 2 || j == 3 || j == 6 || j == 7 || j == 8 || j == 9 || j >= 16;
}

void mirror_joint_block(const Eigen::VectorXd& x, int start, Eigen::VectorXd& out) {
  for (int j = 0; j < kNumJoints; ++j)
    out[start + j] = (about_x_or_z(j) ? -1.0 : 1.0) * x[start + (j ^ 1)];
}
}  // namespace

JointVector mirror_joints(const JointVector& q) {
  Eigen::VectorXd out(kNumJoints);
  mirror_joint_block(q, 0, out);
  return out;
}

Eigen::VectorXd mirror_state(const Eigen::VectorXd& x) {
  const int full = learner_state_dim(false);
  if (x.size() != full && x.size() != learner_state_dim(true))
    throw std::invalid_argument("mirror_state: a state of " + std::to_string(x.size()) +
                                " features (expected " + std::to_string(full) + " or " +
                                std::to_string(full + 1) + ")");
  Eigen::VectorXd m = x;
  m[1] = -x[1];                              // gravity y
  m[4] = -x[4];                              // linear velocity y
  m[6] = -x[6];                              // angular velocity x
  m[8] = -x[8];                              // angular velocity z
  mirror_joint_block(x, 9, m);               // q
  mirror_joint_block(x, 9 + kNumJoints, m);  // qdot
  m[full - 2] = x[full - 1];                 // touch: left ← right
  m[full - 1] = x[full - 2];                 // right ← left
  if (x.size() > full) m[full] = -x[full];   // ψ
  return m;
}

Eigen::VectorXd mirror_action(const Eigen::VectorXd& u) {
  if (u.size() != kActionDim)
    throw std::invalid_argument("mirror_action: an action of " + std::to_string(u.size()) +
                                " outputs (expected " + std::to_string(kActionDim) + ")");
  Eigen::VectorXd m(kActionDim);
  for (int k = 0; k < 6; ++k) m[k] = u[k ^ 1];  // l/r hip pitch, knee, ankle pitch
  m[6] = -u[6];                                 // coupled hip roll
  m[7] = -u[7];                                 // coupled ankle roll
  return m;
}

}  // namespace bipedlab
