// the URDF of the robot, read back by urdfdom (liburdfdom-dev, ROS's own parser): its link
// poses at random joint angles agree with the DH model (core/kinematics.h) and with MuJoCo's
// kinematics of bioloid.xml within 1 mm, and its masses and limits are the MJCF's
#include <gtest/gtest.h>
#include <urdf_parser/urdf_parser.h>

#include <map>
#include <random>

#include "core/kinematics.h"
#include "core/urdf.h"
#include "sim/mj_model.h"
#include "sim/robot_tree_mjcf.h"

using namespace bipedlab;

namespace {

struct Fixture {
  RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  std::shared_ptr<const sim::RobotModel> model =
      sim::RobotModel::load(sim::RobotModel::default_path(), robot);
  urdf::ModelInterfaceSharedPtr urdf =
      urdf::parseURDF(write_urdf(sim::robot_tree(*model), model->path()));
};
const Fixture& fx() {
  static Fixture f;
  return f;
}

Eigen::Isometry3d iso(const urdf::Pose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  t.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  return t;
}

int thesis_index(const std::string& joint) {
  for (int i = 0; i < kNumJoints; ++i)
    if (joint == kJointNames[static_cast<std::size_t>(i)]) return i;
  return -1;
}

// every link's pose in the root's frame, by the parsed URDF's own joints
void walk(const urdf::LinkConstSharedPtr& link, const Eigen::Isometry3d& at, const JointVector& q,
          std::map<std::string, Eigen::Isometry3d>& out) {
  out[link->name] = at;
  for (const auto& j : link->child_joints) {
    Eigen::Isometry3d t = at * iso(j->parent_to_joint_origin_transform);
    if (j->type == urdf::Joint::REVOLUTE) {
      const int k = thesis_index(j->name);
      EXPECT_GE(k, 0) << j->name;
      t.rotate(Eigen::AngleAxisd(q[k], Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z)));
    }
    walk(fx().urdf->getLink(j->child_link_name), t, q, out);
  }
}
std::map<std::string, Eigen::Isometry3d> urdf_poses(const JointVector& q) {
  std::map<std::string, Eigen::Isometry3d> out;
  walk(fx().urdf->getRoot(), Eigen::Isometry3d::Identity(), q, out);
  return out;
}

JointVector random_q(std::mt19937& rng) {
  JointVector q;
  for (const Joint& j : fx().robot.joints())
    q[j.index] = std::uniform_real_distribution<double>(j.min_rad, j.max_rad)(rng);
  return q;
}

double mm(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm() * 1000.0;
}
double deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / M_PI;
}

}  // namespace

TEST(Urdf, ParsesWithTheMjcfsLinksJointsAndLimits) {
  ASSERT_TRUE(fx().urdf);
  EXPECT_EQ(fx().urdf->getRoot()->name, "torso");
  const mjModel* m = fx().model->model();
  EXPECT_EQ(fx().urdf->links_.size(), std::size_t(m->nbody - 1 + 3));  // bodies + 3 sites
  int revolute = 0;
  for (const auto& [name, j] : fx().urdf->joints_) {
    if (j->type != urdf::Joint::REVOLUTE) continue;
    ++revolute;
    const Joint& d = fx().robot.joint(thesis_index(name));
    EXPECT_NEAR(j->limits->lower, d.min_rad, 1e-6) << name;
    EXPECT_NEAR(j->limits->upper, d.max_rad, 1e-6) << name;
    EXPECT_NEAR(j->limits->effort, 1.5, 1e-9) << name;
  }
  EXPECT_EQ(revolute, kNumJoints);
  double mass = 0;
  for (int b = 1; b < m->nbody; ++b) {
    const auto link = fx().urdf->getLink(mj_id2name(m, mjOBJ_BODY, b));
    ASSERT_TRUE(link && link->inertial) << mj_id2name(m, mjOBJ_BODY, b);
    EXPECT_NEAR(link->inertial->mass, m->body_mass[b], 1e-9);
    // the inertia's trace is invariant under rotation: the MJCF's principal moments' sum
    const double trace = link->inertial->ixx + link->inertial->iyy + link->inertial->izz;
    EXPECT_NEAR(trace,
                m->body_inertia[3 * b] + m->body_inertia[3 * b + 1] + m->body_inertia[3 * b + 2],
                1e-9);
    mass += link->inertial->mass;
  }
  EXPECT_NEAR(mass, fx().model->total_mass(), 1e-9);
}

TEST(Urdf, LinkPosesAgreeWithTheDhModelWithin1mm) {
  Kinematics kin(fx().robot);
  std::mt19937 rng(7);
  double worst = 0;
  for (int n = 0; n < 300; ++n) {
    const JointVector q = random_q(rng);
    auto p = urdf_poses(q);
    for (Side s : {Side::kLeft, Side::kRight}) {
      const Eigen::Isometry3d foot = p.at(s == Side::kLeft ? "l_sole" : "r_sole");
      const Eigen::Isometry3d other = p.at(s == Side::kLeft ? "r_sole" : "l_sole");
      const struct {
        const char* what;
        Eigen::Isometry3d urdf, dh;
      } pairs[] = {{"head", foot.inverse() * p.at("imu"), kin.head_in_foot(q, s)},
                   {"pelvis", foot.inverse() * p.at("torso"), kin.pelvis_in_foot(q, s)},
                   {"other foot", foot.inverse() * other, kin.swing_foot_in_foot(q, s)}};
      for (const auto& pr : pairs) {
        worst = std::max(worst, mm(pr.urdf, pr.dh));
        ASSERT_LT(mm(pr.urdf, pr.dh), 1.0) << pr.what << " on " << side_name(s) << ", config " << n;
        ASSERT_LT(deg(pr.urdf, pr.dh), 0.5)
            << pr.what << " on " << side_name(s) << ", config " << n;
      }
    }
  }
  RecordProperty("worst_mm", std::to_string(worst));
}

TEST(Urdf, LinkPosesAgreeWithMujocoWithin1mm) {
  const mjModel* m = fx().model->model();
  sim::DataPtr d = fx().model->make_data();
  std::mt19937 rng(11);
  auto body = [&](int b) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    const mjtNum* x = d->xmat + 9 * b;
    t.linear() << x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8];
    t.translation() << d->xpos[3 * b], d->xpos[3 * b + 1], d->xpos[3 * b + 2];
    return t;
  };
  auto site = [&](int s) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    Eigen::Matrix3d r;
    Eigen::Vector3d pos;
    sim::site_pose(d.get(), s, r, pos);
    t.linear() = r;
    t.translation() = pos;
    return t;
  };
  for (int n = 0; n < 300; ++n) {
    const JointVector q = random_q(rng);
    mj_resetData(m, d.get());
    const Eigen::Quaterniond base(
        Eigen::AngleAxisd(0.7 * n, Eigen::Vector3d(3, 1, 2).normalized()));
    d->qpos[2] = 0.4;
    d->qpos[3] = base.w();
    d->qpos[4] = base.x();
    d->qpos[5] = base.y();
    d->qpos[6] = base.z();
    fx().model->set_joints(d.get(), q);
    mj_kinematics(m, d.get());
    const Eigen::Isometry3d torso = body(fx().model->torso_body());
    const auto p = urdf_poses(q);
    for (int b = fx().model->torso_body(); b < m->nbody; ++b) {
      const std::string name = mj_id2name(m, mjOBJ_BODY, b);
      const Eigen::Isometry3d mj = torso.inverse() * body(b);
      ASSERT_LT(mm(p.at(name), mj), 1.0) << name << ", config " << n;
      ASSERT_LT(deg(p.at(name), mj), 0.5) << name << ", config " << n;
    }
    for (int s : {fx().model->imu_site(), fx().model->sole_site(Side::kLeft),
                  fx().model->sole_site(Side::kRight)}) {
      const std::string name = mj_id2name(m, mjOBJ_SITE, s);
      ASSERT_LT(mm(p.at(name), torso.inverse() * site(s)), 1.0) << name << ", config " << n;
    }
  }
}
