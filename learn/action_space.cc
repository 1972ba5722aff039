#include "learn/action_space.h"

namespace bipedlab {

namespace {
// the 8 outputs: l/r hip pitch, l/r knee, l/r ankle pitch, hip roll (8, 9), ankle roll (16, 17)
constexpr int kPitchJoints[6] = {10, 11, 12, 13, 14, 15};
}  // namespace

const std::vector<std::vector<int>>& output_joints() {
  static const std::vector<std::vector<int>> j = {{kPitchJoints[0]},
                                                  {kPitchJoints[1]},
                                                  {kPitchJoints[2]},
                                                  {kPitchJoints[3]},
                                                  {kPitchJoints[4]},
                                                  {kPitchJoints[5]},
                                                  {8, 9},
                                                  {16, 17}};
  return j;
}

JointVector expand_action(const Eigen::VectorXd& u8) {  // §5.4.1
  JointVector d = JointVector::Zero();
  for (int k = 0; k < 6; ++k) d[kPitchJoints[k]] = u8[k];
  d[8] = d[9] = u8[6];    // coupled hip roll: the same roll angle on both hips
  d[16] = d[17] = u8[7];  // coupled ankle roll
  return d;
}

}  // namespace bipedlab
