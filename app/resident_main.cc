// bipedlab-resident: the program that runs on the robot.
#include <chrono>
#include <cmath>
#include <iostream>

#include "core/cli.h"
#include "core/config.h"
#include "core/kinematics.h"
#include "core/robot.h"
#include "sim/mj_model.h"

using namespace bipedlab;

namespace {
const char* kUsage = R"(usage: bipedlab-resident [options]

  --robot FILE     robot description (default: resources/robot/bioloid.json)
  --model FILE     MuJoCo model of the simulated robot (default: resources/robot/bioloid.xml)
  --describe       load and cross-check the robot description and the model, report them
  --report FILE    write the JSON report to FILE
  --json           print the JSON report on stdout as the last line
  --help           this text
Exit status: 0 done, 1 runtime failure, 2 bad input (arguments or files).
)";

int describe(const Args& args) {
  RobotDescription robot =
      RobotDescription::load(args.str("robot", RobotDescription::default_path()));
  auto model = sim::RobotModel::load(args.str("model", sim::RobotModel::default_path()), robot);
  Kinematics kin(robot);
  JointVector q = JointVector::Zero();
  Eigen::Vector3d head = kin.head_in_foot(q, Side::kLeft).translation();
  nlohmann::json report = {
      {"command", "describe"},          {"robot", robot.name()},
      {"robot_file", robot.source()},   {"robot_hash", robot.hash()},
      {"model_file", model->path()},    {"joints", robot.joints().size()},
      {"mass_kg", model->total_mass()}, {"head_height_m", head.z()},
      {"dof", model->model()->nv},
  };
  std::cerr << "robot '" << robot.name() << "': " << robot.joints().size() << " joints, "
            << model->total_mass() << " kg, head frame " << head.z() * 100 << " cm above the sole"
            << std::endl;
  emit_report(report, args);
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  try {
    Args args(argc, argv, {"describe", "json", "help"}, {"robot", "model", "report"});
    if (args.flag("help")) {
      std::cout << kUsage;
      return 0;
    }
    if (!args.positional().empty())
      throw UsageError("unexpected argument '" + args.positional().front() + "'");
    return describe(args);
  } catch (const UsageError& e) {
    std::cerr << "bipedlab-resident: " << e.what() << std::endl;
    return kExitBadInput;
  } catch (const ConfigError& e) {
    std::cerr << "bipedlab-resident: " << e.what() << std::endl;
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "bipedlab-resident: " << e.what() << std::endl;
    return 1;
  }
}
