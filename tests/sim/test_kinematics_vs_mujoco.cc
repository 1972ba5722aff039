// one robot, two descriptions: the DH model (core) against MuJoCo's kinematics of bioloid.xml
#include <gtest/gtest.h>

#include <iostream>
#include <random>

#include "core/config.h"
#include "core/kinematics.h"
#include "learn/mirror.h"
#include "sim/mj_model.h"

using namespace bipedlab;

namespace {
struct Fixture {
  RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  std::shared_ptr<const sim::RobotModel> model =
      sim::RobotModel::load(sim::RobotModel::default_path(), robot);
};
const Fixture& fx() {
  static Fixture f;
  return f;
}

Eigen::Isometry3d site_iso(const mjData* d, int site) {
  Eigen::Matrix3d r;
  Eigen::Vector3d p;
  sim::site_pose(d, site, r, p);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = r;
  t.translation() = p;
  return t;
}

Eigen::Isometry3d body_iso(const mjData* d, int body) {
  const mjtNum* x = d->xmat + 9 * body;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() << x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8];
  t.translation() << d->xpos[3 * body], d->xpos[3 * body + 1], d->xpos[3 * body + 2];
  return t;
}

double angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180.0 / M_PI;
}
}  // namespace

TEST(KinematicsVsMujoco, JointRangesMatchTheDescription) {
  const mjModel* m = fx().model->model();
  for (const Joint& j : fx().robot.joints()) {
    int id = fx().model->jnt_id(j.index);
    EXPECT_TRUE(m->jnt_limited[id]) << j.name;
    EXPECT_NEAR(m->jnt_range[2 * id], j.min_rad, 1e-6) << j.name;
    EXPECT_NEAR(m->jnt_range[2 * id + 1], j.max_rad, 1e-6) << j.name;
    EXPECT_NEAR(m->actuator_ctrlrange[2 * fx().model->actuator(j.index) + 1], 1.5, 1e-12);
  }
}

TEST(KinematicsVsMujoco, HeadAndFeetAgreeAt1000RandomConfigurations) {
  const mjModel* m = fx().model->model();
  sim::DataPtr d = fx().model->make_data();
  Kinematics kin(fx().robot);
  std::mt19937 rng(42);
  double worst_mm = 0, worst_deg = 0;
  for (int n = 0; n < 1000; ++n) {
    JointVector q;
    for (const Joint& j : fx().robot.joints())
      q[j.index] = std::uniform_real_distribution<double>(j.min_rad, j.max_rad)(rng);
    // an arbitrary floating-base pose: relative poses must not depend on it
    mj_resetData(m, d.get());
    Eigen::Quaterniond base(Eigen::AngleAxisd(0.3 * n, Eigen::Vector3d(1, 2, 3).normalized()));
    d->qpos[0] = 0.1;
    d->qpos[1] = -0.2;
    d->qpos[2] = 0.5;
    d->qpos[3] = base.w();
    d->qpos[4] = base.x();
    d->qpos[5] = base.y();
    d->qpos[6] = base.z();
    fx().model->set_joints(d.get(), q);
    mj_kinematics(m, d.get());
    Eigen::Isometry3d head = site_iso(d.get(), fx().model->imu_site());
    Eigen::Isometry3d pelvis = body_iso(d.get(), fx().model->torso_body());
    for (Side s : {Side::kLeft, Side::kRight}) {
      Side o = s == Side::kLeft ? Side::kRight : Side::kLeft;
      Eigen::Isometry3d foot = site_iso(d.get(), fx().model->sole_site(s));
      Eigen::Isometry3d other = site_iso(d.get(), fx().model->sole_site(o));
      struct Pair {
        const char* what;
        Eigen::Isometry3d mj, dh;
      } pairs[] = {{"head", foot.inverse() * head, kin.head_in_foot(q, s)},
                   {"other foot", foot.inverse() * other, kin.swing_foot_in_foot(q, s)},
                   {"pelvis", foot.inverse() * pelvis, kin.pelvis_in_foot(q, s)}};
      for (const Pair& p : pairs) {
        double mm = (p.mj.translation() - p.dh.translation()).norm() * 1000.0;
        double deg = angle_deg(p.mj.linear(), p.dh.linear());
        worst_mm = std::max(worst_mm, mm);
        worst_deg = std::max(worst_deg, deg);
        ASSERT_LT(mm, 1.0) << p.what << " on " << side_name(s) << " support, config " << n;
        ASSERT_LT(deg, 0.5) << p.what << " on " << side_name(s) << " support, config " << n;
      }
    }
  }
  RecordProperty("worst_mm", std::to_string(worst_mm));
  RecordProperty("worst_deg", std::to_string(worst_deg));
}

TEST(KinematicsVsMujoco, ModelIsAThirtyFourCentimetreBioloid) {
  const mjModel* m = fx().model->model();
  sim::DataPtr d = fx().model->make_data();
  mj_kinematics(m, d.get());
  Eigen::Matrix3d r;
  Eigen::Vector3d head, sole;
  sim::site_pose(d.get(), fx().model->imu_site(), r, head);
  sim::site_pose(d.get(), fx().model->sole_site(Side::kLeft), r, sole);
  // head top ≈ IMU + 2.5 cm; the robot is 34 cm tall
  double height = head.z() + 0.025 - sole.z();
  EXPECT_NEAR(height, 0.34, 0.015);
  // 18 servos of 53.5 g plus frame and batteries
  EXPECT_NEAR(fx().model->total_mass(), 1.65, 0.15);
  EXPECT_GT(fx().model->total_mass(), 18 * 0.0535);
}

TEST(KinematicsVsMujoco, MissingModelFileIsAConfigError) {
  EXPECT_THROW(sim::RobotModel::load("/nonexistent/bioloid.xml", fx().robot), ConfigError);
}

// the learner's left-right reflection (learn/mirror.h) against MuJoCo's kinematics: the joints
// reflected put every body where the reflection y → −y of its partner was (l_ ↔ r_), relative
// to the torso — so the sign table (rolls and yaws negate, pitches keep) is the robot's
TEST(KinematicsVsMujoco, TheLearnersReflectionOfTheJointsReflectsTheRobot) {
  const mjModel* m = fx().model->model();
  std::unique_ptr<mjData, void (*)(mjData*)> d(mj_makeData(m), mj_deleteData);
  auto partner = [m](int b) {
    std::string n = mj_id2name(m, mjOBJ_BODY, b);
    if (n.rfind("l_", 0) == 0)
      n[0] = 'r';
    else if (n.rfind("r_", 0) == 0)
      n[0] = 'l';
    return mj_name2id(m, mjOBJ_BODY, n.c_str());
  };
  auto bodies_in_torso = [&](const JointVector& q) {
    mj_resetData(m, d.get());
    fx().model->set_joints(d.get(), q);
    mj_kinematics(m, d.get());
    const Eigen::Isometry3d torso = body_iso(d.get(), fx().model->torso_body());
    std::vector<Eigen::Vector3d> p;
    for (int b = 1; b < m->nbody; ++b)
      p.push_back(torso.inverse() * body_iso(d.get(), b).translation());
    return p;
  };
  const Eigen::Vector3d reflect(1, -1, 1);
  std::mt19937 rng(7);
  double worst_mm = 0;
  for (int n = 0; n < 200; ++n) {
    JointVector q;
    for (const Joint& j : fx().robot.joints()) {
      // within both partners' limits, so that the reflection is a posture of the robot too
      const Joint& o = fx().robot.joints()[std::size_t(j.index ^ 1)];
      const bool neg = mirror_joints(JointVector::Unit(j.index))[j.index ^ 1] < 0;
      const double lo = std::max(j.min_rad, neg ? -o.max_rad : o.min_rad);
      const double hi = std::min(j.max_rad, neg ? -o.min_rad : o.max_rad);
      q[j.index] = std::uniform_real_distribution<double>(lo, hi)(rng);
    }
    const std::vector<Eigen::Vector3d> a = bodies_in_torso(q),
                                       b = bodies_in_torso(mirror_joints(q));
    for (int k = 1; k < m->nbody; ++k) {
      const int pk = partner(k);
      ASSERT_GE(pk, 1) << mj_id2name(m, mjOBJ_BODY, k);
      const double mm =
          (b[std::size_t(pk - 1)] - reflect.cwiseProduct(a[std::size_t(k - 1)])).norm() * 1e3;
      worst_mm = std::max(worst_mm, mm);
      ASSERT_LT(mm, 0.01) << mj_id2name(m, mjOBJ_BODY, k) << ", config " << n;
    }
  }
  std::cout << "reflection: worst body position error " << worst_mm << " mm" << std::endl;
}
