#include "learn/mirror.h"

#include <stdexcept>
#include <string>

#include "core/observation.h"
#include "learn/action_space.h"

namespace bipedlab {

namespace {
// a joint block (q or q̇) of the learner's state reflected as the joints are
void mirror_joint_block(const Eigen::VectorXd& x, int start, Eigen::VectorXd& out) {
  out.segment<kNumJoints>(start) = mirror_joints(x.segment<kNumJoints>(start));
}
}  // namespace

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
