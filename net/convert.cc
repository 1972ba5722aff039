#include "net/convert.h"

#include <cmath>

#include "core/ax12.h"

namespace bipedlab::net {

wire::ModeKind to_wire(Mode m) {
  switch (m) {
    case Mode::kRelax:
      return wire::MODE_RELAX;
    case Mode::kHome:
      return wire::MODE_HOME;
    case Mode::kStand:
      return wire::MODE_STAND;
    case Mode::kPosture:
      return wire::MODE_POSTURE;
    case Mode::kGait:
      return wire::MODE_GAIT;
    case Mode::kExternal:
      return wire::MODE_EXTERNAL;
    case Mode::kStop:
      return wire::MODE_STOP;
    case Mode::kCalibrate:
      return wire::MODE_CALIBRATE;
    case Mode::kProtect:
      return wire::MODE_PROTECT;
    case Mode::kGetup:
      return wire::MODE_GETUP;
  }
  return wire::MODE_STOP;
}

Mode from_wire(wire::ModeKind m) {
  switch (m) {
    case wire::MODE_RELAX:
      return Mode::kRelax;
    case wire::MODE_HOME:
      return Mode::kHome;
    case wire::MODE_STAND:
      return Mode::kStand;
    case wire::MODE_POSTURE:
      return Mode::kPosture;
    case wire::MODE_GAIT:
      return Mode::kGait;
    case wire::MODE_EXTERNAL:
      return Mode::kExternal;
    case wire::MODE_CALIBRATE:
      return Mode::kCalibrate;
    case wire::MODE_PROTECT:
      return Mode::kProtect;
    case wire::MODE_GETUP:
      return Mode::kGetup;
    default:
      return Mode::kStop;
  }
}

wire::Vec3* set_vec(wire::Vec3* v, const Eigen::Vector3d& x) {
  v->set_x(x.x());
  v->set_y(x.y());
  v->set_z(x.z());
  return v;
}

Eigen::Vector3d from_vec(const wire::Vec3& v) { return {v.x(), v.y(), v.z()}; }

PhysicsVariation physics_of(const wire::SimReset& r) {
  PhysicsVariation v;
  if (!r.has_physics()) return v;
  const wire::SimPhysics& p = r.physics();
  auto or_one = [](double x) { return x == 0.0 ? 1.0 : x; };
  v.friction_scale = or_one(p.friction_scale());
  v.mass_scale = or_one(p.mass_scale());
  v.strength_scale = or_one(p.strength_scale());
  v.voltage = p.voltage();
  return v;
}

void fill_state(const LoopSnapshot& s, const RobotDescription& robot, bool with_truth,
                wire::StateFrame* out) {
  out->Clear();
  out->set_cycle(s.raw.cycle);
  out->set_time(s.raw.time);
  out->set_mode(to_wire(s.mode));
  out->set_status(s.status);
  for (int i = 0; i < kNumJoints; ++i) {
    const ServoState& v = s.raw.servos[static_cast<std::size_t>(i)];
    const Joint& j = robot.joint(i);
    wire::ServoFrame* f = out->add_servos();
    f->set_goal_position(v.goal_position);
    f->set_present_position(v.present_position);
    f->set_present_speed(v.present_speed);
    f->set_present_load(v.present_load);
    f->set_temperature_c(v.temperature);
    f->set_voltage_dv(v.voltage);
    f->set_error(v.error);
    f->set_torque_enabled(v.torque_enabled);
    f->set_responding(v.responding);
    f->set_torque_limit(v.torque_limit);
    f->set_angle_rad(j.angle_from_position(v.present_position));
    f->set_velocity_rad_s(j.joint_velocity(ax12::speed_rad_s_from_raw(v.present_speed)));
    out->add_targets_rad(s.targets[i]);
  }
  set_vec(out->mutable_gyro(), s.raw.gyro);
  set_vec(out->mutable_accel(), s.raw.accel);
  out->set_touch_left(s.raw.touch[0]);
  out->set_touch_right(s.raw.touch[1]);
  wire::Estimate* e = out->mutable_estimate();
  e->set_valid(s.has_estimate && s.estimate.valid);
  if (s.has_estimate) {
    const Estimate& x = s.estimate;
    set_vec(e->mutable_gravity_imu(), x.imu.gravity);
    set_vec(e->mutable_gravity_km(), x.model.gravity);
    set_vec(e->mutable_gravity(), x.fused.gravity);
    set_vec(e->mutable_velocity_imu(), x.imu.lin_vel);
    set_vec(e->mutable_velocity_km(), x.model.lin_vel);
    set_vec(e->mutable_velocity(), x.fused.lin_vel);
    set_vec(e->mutable_angular_velocity_imu(), x.imu.ang_vel);
    set_vec(e->mutable_angular_velocity_km(), x.model.ang_vel);
    set_vec(e->mutable_angular_velocity(), x.fused.ang_vel);
    e->set_force_left(x.force[0]);
    e->set_force_right(x.force[1]);
    e->set_phase(x.phase);
    e->set_falling(x.fallen);
  }
  const CalibrationProgress& cp = s.calibration;
  const ImuCalibration& ic = s.imu_calibration;
  if (cp.state != CalibrationState::kIdle || ic.has_gyro || ic.has_accel) {
    wire::CalibrationStatus* c = out->mutable_calibration();
    // the enums share their order: idle, running, done, failed
    c->set_state(static_cast<wire::CalibrationState>(static_cast<int>(cp.state)));
    c->set_stage(calibration_stage_name(cp.stage));
    c->set_posture(static_cast<std::uint32_t>(cp.posture));
    c->set_postures(static_cast<std::uint32_t>(cp.postures));
    c->set_posture_name(cp.posture_name);
    c->set_fraction(cp.fraction);
    c->set_elapsed_s(cp.elapsed_s);
    c->set_text(cp.text);
    c->set_has_gyro_bias(ic.has_gyro);
    if (ic.has_gyro) set_vec(c->mutable_gyro_bias_rad_s(), ic.gyro_bias);
    c->set_has_accel_bias(ic.has_accel);
    if (ic.has_accel) {
      set_vec(c->mutable_accel_bias_m_s2(), ic.accel_bias);
      c->set_accel_residual_m_s2(ic.accel_residual_m_s2);
    }
  }
  out->mutable_counters()->set_loop_cycles(s.raw.cycle);
  out->mutable_counters()->set_loop_overruns(s.overruns);
  out->mutable_counters()->set_bus_timeouts(s.bus.timeouts);
  out->mutable_counters()->set_bus_checksum_errors(s.bus.checksum_errors);
  out->mutable_counters()->set_bus_device_errors(s.bus.device_errors);
  out->mutable_counters()->set_bus_cycle_ms_max(s.bus.cycle_ms_max);
  out->mutable_counters()->set_backend_fault(s.bus.fault);
  out->set_last_command_seq(s.last_command_seq);
  if (with_truth && s.has_truth) {
    const GroundTruth& t = s.truth;
    wire::GroundTruth* g = out->mutable_truth();
    set_vec(g->mutable_base_pos(), t.base_pos);
    g->add_base_quat(t.base_quat.w());
    g->add_base_quat(t.base_quat.x());
    g->add_base_quat(t.base_quat.y());
    g->add_base_quat(t.base_quat.z());
    set_vec(g->mutable_imu_lin_vel(), t.imu_lin_vel);
    set_vec(g->mutable_imu_ang_vel(), t.imu_ang_vel);
    set_vec(g->mutable_gravity_imu(), t.gravity_imu);
    g->set_force_left(t.foot_force[0]);
    g->set_force_right(t.foot_force[1]);
    g->set_support(t.support);
    g->set_fallen(t.fallen);
    g->set_tilt_deg(t.tilt_deg);
  }
}

bool joints_from_wire(const google::protobuf::RepeatedField<double>& q, JointVector& out,
                      std::string* why) {
  if (q.size() != kNumJoints) {
    if (why) *why = "expected 18 joint angles, got " + std::to_string(q.size());
    return false;
  }
  for (int i = 0; i < kNumJoints; ++i) {
    if (!std::isfinite(q.Get(i))) {
      if (why) *why = "joint " + std::to_string(i) + " is not a finite number";
      return false;
    }
    out[i] = q.Get(i);
  }
  return true;
}

}  // namespace bipedlab::net
