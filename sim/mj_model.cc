#include "sim/mj_model.h"

#include <fstream>

#include "core/config.h"

namespace bipedlab::sim {

std::string RobotModel::default_path() { return resource_path("robot/bioloid.xml"); }

std::shared_ptr<const RobotModel> RobotModel::load(const std::string& mjcf_path,
                                                   const RobotDescription& robot) {
  if (!std::ifstream(mjcf_path)) throw ConfigError(mjcf_path + ": cannot open file");
  char err[1024] = {0};
  mjModel* raw = mj_loadXML(mjcf_path.c_str(), nullptr, err, sizeof err);
  if (!raw) {
    std::string msg(err);
    for (char& c : msg)
      if (c == '\n') c = ' ';
    throw ConfigError(mjcf_path + ": MuJoCo cannot load the model: " + msg);
  }
  auto rm = std::make_shared<RobotModel>();
  rm->model_.reset(raw);
  rm->path_ = mjcf_path;
  const mjModel* m = raw;
  auto need = [&](int id, const std::string& kind, const std::string& name) {
    if (id < 0) throw ConfigError(mjcf_path + ": " + kind + " '" + name + "' is missing");
    return id;
  };
  for (const Joint& j : robot.joints()) {
    auto k = static_cast<std::size_t>(j.index);
    int jid = need(mj_name2id(m, mjOBJ_JOINT, j.name.c_str()), "joint", j.name);
    if (m->jnt_type[jid] != mjJNT_HINGE)
      throw ConfigError(mjcf_path + ": joint '" + j.name + "' must be a hinge");
    rm->jnt_id_[k] = jid;
    rm->qpos_adr_[k] = m->jnt_qposadr[jid];
    rm->dof_adr_[k] = m->jnt_dofadr[jid];
    int aid = need(mj_name2id(m, mjOBJ_ACTUATOR, j.name.c_str()), "actuator", j.name);
    if (m->actuator_trnid[2 * aid] != jid)
      throw ConfigError(mjcf_path + ": actuator '" + j.name + "' must drive joint '" + j.name +
                        "'");
    rm->actuator_[k] = aid;
  }
  rm->torso_body_ = need(mj_name2id(m, mjOBJ_BODY, "torso"), "body", "torso");
  if (m->body_jntnum[rm->torso_body_] < 1 ||
      m->jnt_type[m->body_jntadr[rm->torso_body_]] != mjJNT_FREE)
    throw ConfigError(mjcf_path + ": body 'torso' must have a free joint");
  rm->imu_site_ = need(mj_name2id(m, mjOBJ_SITE, "imu"), "site", "imu");
  rm->l_sole_site_ = need(mj_name2id(m, mjOBJ_SITE, "l_sole"), "site", "l_sole");
  rm->r_sole_site_ = need(mj_name2id(m, mjOBJ_SITE, "r_sole"), "site", "r_sole");
  rm->l_sole_geom_ = need(mj_name2id(m, mjOBJ_GEOM, "l_sole"), "geom", "l_sole");
  rm->r_sole_geom_ = need(mj_name2id(m, mjOBJ_GEOM, "r_sole"), "geom", "r_sole");
  rm->l_foot_body_ = need(mj_name2id(m, mjOBJ_BODY, "l_foot"), "body", "l_foot");
  rm->r_foot_body_ = need(mj_name2id(m, mjOBJ_BODY, "r_foot"), "body", "r_foot");
  rm->floor_geom_ = need(mj_name2id(m, mjOBJ_GEOM, "floor"), "geom", "floor");
  auto sensor = [&](const char* name, int type, int dim) {
    int id = need(mj_name2id(m, mjOBJ_SENSOR, name), "sensor", name);
    if (m->sensor_type[id] != type || m->sensor_dim[id] != dim)
      throw ConfigError(mjcf_path + ": sensor '" + name + "' has the wrong type");
    return m->sensor_adr[id];
  };
  rm->gyro_adr_ = sensor("imu_gyro", mjSENS_GYRO, 3);
  rm->accel_adr_ = sensor("imu_accel", mjSENS_ACCELEROMETER, 3);
  rm->l_touch_adr_ = sensor("l_touch", mjSENS_TOUCH, 1);
  rm->r_touch_adr_ = sensor("r_touch", mjSENS_TOUCH, 1);
  return rm;
}

double RobotModel::total_mass() const {
  double sum = 0;
  for (int b = 0; b < model_->nbody; ++b) sum += model_->body_mass[b];
  return sum;
}

void RobotModel::set_joints(mjData* d, const JointVector& q) const {
  for (int i = 0; i < kNumJoints; ++i) d->qpos[qpos_adr(i)] = q[i];
}

JointVector RobotModel::joints(const mjData* d) const {
  JointVector q;
  for (int i = 0; i < kNumJoints; ++i) q[i] = d->qpos[qpos_adr(i)];
  return q;
}

JointVector RobotModel::joint_velocities(const mjData* d) const {
  JointVector v;
  for (int i = 0; i < kNumJoints; ++i) v[i] = d->qvel[dof_adr(i)];
  return v;
}

void site_pose(const mjData* d, int site, Eigen::Matrix3d& rot, Eigen::Vector3d& pos) {
  const mjtNum* x = d->site_xmat + 9 * site;
  rot << x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8];
  pos = Eigen::Vector3d(d->site_xpos[3 * site], d->site_xpos[3 * site + 1],
                        d->site_xpos[3 * site + 2]);
}

}  // namespace bipedlab::sim
