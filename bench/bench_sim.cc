// bench_sim: lockstep speed of the whole simulated backend (physics + servo, IMU and touch
// models) walking the initial gait, and of bare mj_step on the same model and time step.
#include <chrono>
#include <iostream>

#include "core/cli.h"
#include "core/gait.h"
#include "sim/gait_run.h"
#include "sim/sim_backend.h"

using namespace bipedlab;
using namespace bipedlab::sim;

int main(int argc, char** argv) {
  try {
    Args args(argc, argv, {"json"}, {"seconds", "report"});
    const double seconds = args.number("seconds", 60.0, 1.0, 3600.0);
    RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
    auto model = RobotModel::load(RobotModel::default_path(), robot);
    SimConfig cfg = SimConfig::load(SimConfig::default_path());
    Gait gait = Gait::load(Gait::default_path(), robot);

    // the whole backend loop
    SimBackend b(robot, model, cfg, 1, Clock::kLockstep);
    if (b.configure() != Result::kOk) throw std::runtime_error(b.last_error());
    auto t0 = std::chrono::steady_clock::now();
    GaitRunResult r = run_gait(b, robot, gait, seconds, 1);
    double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double steps = seconds / cfg.timestep_s;

    // bare mj_step on the same model copy and time step, from the same standing state,
    // the gait's torques replaced by holding torques of a stiff P controller (no servo model)
    mjModel* m = mj_copyModel(nullptr, b.mj_model());
    mjData* d = mj_copyData(nullptr, m, b.mj_data());
    b.reset(1);
    mj_copyData(d, m, b.mj_data());
    auto t1 = std::chrono::steady_clock::now();
    for (long k = 0; k < static_cast<long>(steps); ++k) {
      for (int i = 0; i < kNumJoints; ++i) {
        const double q = d->qpos[model->qpos_adr(i)];
        d->ctrl[model->actuator(i)] = 9.0 * (gait.postures[0][i] - q);
      }
      mj_step(m, d);
    }
    double wall_raw = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    mj_deleteData(d);
    mj_deleteModel(m);

    nlohmann::json report = {{"command", "bench_sim"},
                             {"timestep_s", cfg.timestep_s},
                             {"duration_s", seconds},
                             {"backend_steps_per_s", steps / wall},
                             {"backend_realtime_factor", seconds / wall},
                             {"raw_steps_per_s", steps / wall_raw},
                             {"raw_realtime_factor", seconds / wall_raw},
                             {"speed_cm_s", r.speed_cm_s},
                             {"falls", r.falls}};
    std::cerr << "backend loop: " << steps / wall << " physics steps/s, " << seconds / wall
              << "x real time (dt " << cfg.timestep_s * 1000 << " ms)\n"
              << "bare mj_step: " << steps / wall_raw << " steps/s, " << seconds / wall_raw
              << "x real time\n";
    emit_report(report, args);
    return 0;
  } catch (const UsageError& e) {
    std::cerr << "bench_sim: " << e.what() << std::endl;
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "bench_sim: " << e.what() << std::endl;
    return 1;
  }
}
