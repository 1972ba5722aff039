// action_space: the learned actor's 8-dim optimization space (thesis §5.4.1) — pitch hip ×2,
// knee ×2, pitch ankle ×2, the coupled hip roll (both hips get the same roll) and the coupled
// ankle roll; arms and hip yaw excluded — and its map onto the 18 joints
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "core/robot.h"

namespace bipedlab {

constexpr int kActionDim = 8;

// the joints of each of the 8 outputs (expand_action's map)
const std::vector<std::vector<int>>& output_joints();
// u8 (rad) as an addition to the 18 joint targets: each output on its joints, 0 elsewhere
JointVector expand_action(const Eigen::VectorXd& u8);

}  // namespace bipedlab
