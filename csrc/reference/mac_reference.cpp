// mac's Pinocchio reference: the controller of a system file computed with Pinocchio's C++
// algorithms, for `mac bench` (time per tick beside the generated <name>_step) and for
// tests/test_reference.py (its torques equal <name>_step's to round-off).
//
// Per tick, for every arm (Pinocchio's parse of its URDF reduced to the root -> tip chain, as
// mac.describe.urdf_chain_model does, handed over joint by joint in CONFIG and rebuilt here
// with Model::addJoint; a DH arm as the URDF mac.harness.bench.write_urdf writes of it):
// forward kinematics with the
// joint rates, the joint Jacobians, the tool frame's Jacobian and classical acceleration
// (its time variation times qd), the mass matrix by CRBA and C qd + g by nonLinearEffects.
//   one arm (task space):  y = [p; ZYX angles of R], A = dy/dq, b = dA/dt qd from the frame
//                          Jacobian and acceleration; v = yd'' - K1 e - K2 e';
//                          A w = v - b by LU with partial pivoting (a redundant arm:
//                          w = A^+ (v - b - A H) + H, H = -null_damping qd);
//                          tau = M(q) w + C(q, qd) qd + g(q)
//   closed chain:          the object pose and twist from arm 0 (tip pose times the inverse
//                          grasp); w = the object acceleration from the output's Euler-rate
//                          map; per arm (P J_i) qdd_i = P X_i w + acc0_i by LU (an arm
//                          of more joints: qdd_i = (P J_i)^+ (P X_i w + acc0_i - P J_i H_i)
//                          + H_i, H_i = -null_damping qd_i), and
//                          tau_i = M_i qdd_i + nle_i + (P J_i)' (P X_i mu + lambda_i) with
//                          mu = (G G')^-1 (Mo w + bo), or with internal_wrench: free the
//                          minimum weighted-energy distribution W^-1 B' (B W^-1 B')^-1 F.
// Neither the singular fallbacks (damped least squares) nor the held torque of the
// generated runtime are reproduced: the reference is for well-conditioned states.
//
// Usage:  mac_reference CONFIG [TICKS [BATCHES]]     time: median over BATCHES (7) of TICKS
//                                                   (200000) ticks, q[0] nudged by 1e-9 per
//                                                   tick, the states of csrc/mac_bench.c;
//                                                   prints reference_tick_us=...
//         mac_reference CONFIG --check STATES      one line of torques (%.17g) per line of
//                                                   STATES: q qd yd yd_dot yd_ddot (t = 0)
// CONFIG is written by mac.harness.bench.write_reference_config.
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using pinocchio::SE3;
using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;
typedef Eigen::Matrix<double, 6, 1> Vec6;
typedef Eigen::Matrix<double, 6, 6> Mat6;
typedef Eigen::Matrix<double, 6, Eigen::Dynamic> Mat6X;

struct Fail : std::runtime_error {
  explicit Fail(const std::string& m) : std::runtime_error(m) {}
};

// ------------------------------------------------------------------------------ config

struct JointSpec {
  int parent;
  char kind;  // 'R' revolute, 'U' continuous (unbounded revolute), 'P' prismatic
  Vector3d axis;
  SE3 placement;  // in the parent joint's frame
  double mass, armature;
  Vector3d lever;  // centre of mass in the joint frame
  Matrix3d inertia;  // about the centre of mass
};

struct ArmSpec {
  std::string name;
  std::vector<JointSpec> joints;
  int tool_parent = 0;
  SE3 tool = SE3::Identity();   // the tool frame (tip and tool offset) in its parent joint's frame
  SE3 world = SE3::Identity();  // world <- the model's universe
  SE3 grasp = SE3::Identity();
  Vec6 wrench = Vec6::Zero();  // commanded internal wrench, object axes [force; moment]
};

struct Config {
  std::string orientation = "zyx", formulation = "task_space";
  double k1 = 0, k2 = 0, null_damping = 10;
  Vector3d gravity = Vector3d(0, 0, -9.81);
  std::vector<int> angles;  // per output: 1 when its error wraps modulo 2 pi
  bool free_internal = false;
  VectorXd weights, tau_max;
  double mass = 0;
  Vector3d com = Vector3d::Zero();
  Matrix3d inertia = Matrix3d::Zero();
  std::vector<ArmSpec> arms;
};

std::vector<double> numbers(std::istringstream& in, const std::string& key, int n) {
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  if (n >= 0 && (int)v.size() != n)
    throw Fail("config: '" + key + "' expects " + std::to_string(n) + " numbers, got " + std::to_string(v.size()));
  return v;
}

SE3 transform(const std::vector<double>& v) {  // 4x4 row-major
  Matrix3d R;
  R << v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10];
  return SE3(R, Vector3d(v[3], v[7], v[11]));
}

SE3 rt(const double* v) {  // R (9, row-major), p (3)
  Matrix3d R;
  R << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
  return SE3(R, Vector3d(v[9], v[10], v[11]));
}

VectorXd vec(const std::vector<double>& v) { return Eigen::Map<const VectorXd>(v.data(), (Eigen::Index)v.size()); }

Config read_config(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw Fail("cannot read " + path);
  Config c;
  std::string line;
  ArmSpec* arm = nullptr;
  while (std::getline(f, line)) {
    std::istringstream in(line);
    std::string key;
    if (!(in >> key) || key[0] == '#') continue;
    if (key == "orientation") in >> c.orientation;
    else if (key == "formulation") in >> c.formulation;
    else if (key == "gains") { auto v = numbers(in, key, 2); c.k1 = v[0]; c.k2 = v[1]; }
    else if (key == "gravity") c.gravity = vec(numbers(in, key, 3));
    else if (key == "angles") for (double x : numbers(in, key, -1)) c.angles.push_back(x != 0);
    else if (key == "null_damping") c.null_damping = numbers(in, key, 1)[0];
    else if (key == "internal") { std::string s; in >> s; c.free_internal = s == "free"; }
    else if (key == "load_weights") c.weights = vec(numbers(in, key, -1));
    else if (key == "torque_limits") c.tau_max = vec(numbers(in, key, -1));
    else if (key == "object") {
      auto v = numbers(in, key, 13);
      c.mass = v[0];
      c.com = Vector3d(v[1], v[2], v[3]);
      c.inertia << v[4], v[5], v[6], v[7], v[8], v[9], v[10], v[11], v[12];
    } else if (key == "arm") { c.arms.emplace_back(); arm = &c.arms.back(); in >> arm->name; }
    else if (!arm) throw Fail("config: '" + key + "' before the first 'arm'");
    else if (key == "joint") {  // parent kind axis(3) placement R(9) p(3) mass lever(3) inertia(9) armature
      JointSpec j;
      std::string kind;
      in >> j.parent >> kind;
      auto v = numbers(in, key, 29);
      if (kind != "R" && kind != "U" && kind != "P") throw Fail("config: joint kind '" + kind + "'");
      j.kind = kind[0];
      j.axis = Vector3d(v[0], v[1], v[2]);
      j.placement = rt(&v[3]);
      j.mass = v[15];
      j.lever = Vector3d(v[16], v[17], v[18]);
      j.inertia << v[19], v[20], v[21], v[22], v[23], v[24], v[25], v[26], v[27];
      j.armature = v[28];
      arm->joints.push_back(j);
    } else if (key == "tool") {  // parent joint, R(9) p(3)
      auto v = numbers(in, key, 13);
      arm->tool_parent = (int)v[0];
      arm->tool = rt(&v[1]);
    } else if (key == "world") arm->world = rt(numbers(in, key, 12).data());
    else if (key == "grasp") arm->grasp = transform(numbers(in, key, 16));
    else if (key == "wrench") arm->wrench = vec(numbers(in, key, 6));
    else throw Fail("config: unknown key '" + key + "'");
  }
  if (c.arms.empty()) throw Fail("config: no arm");
  return c;
}

// ------------------------------------------------------------------------------ arms

// One arm: its chain of joints as Pinocchio's URDF parser makes them (an axis along x, y or z
// gives JointModelRX/RY/RZ, another one the unaligned joint; continuous joints are the
// unbounded ones), in world axes through `world`.
template <class X, class Y, class Z, class Unaligned>
pinocchio::JointIndex add_joint(pinocchio::Model& model, const JointSpec& j, const std::string& name) {
  const pinocchio::JointIndex parent = (pinocchio::JointIndex)j.parent;
  if (j.axis == Vector3d::UnitX()) return model.addJoint(parent, X(), j.placement, name);
  if (j.axis == Vector3d::UnitY()) return model.addJoint(parent, Y(), j.placement, name);
  if (j.axis == Vector3d::UnitZ()) return model.addJoint(parent, Z(), j.placement, name);
  return model.addJoint(parent, Unaligned(j.axis), j.placement, name);
}

struct Arm {
  pinocchio::Model model;
  pinocchio::Data data;
  pinocchio::FrameIndex frame = 0;
  SE3 world;
  int nv = 0;
  std::vector<std::pair<int, int>> unbounded;  // (idx_q, idx_v) of continuous joints: (cos, sin)
  VectorXd pq, qd, zero;
  pinocchio::Data::Matrix6x Jl;  // LOCAL_WORLD_ALIGNED, Pinocchio's universe axes
  Mat6X J;                       // world axes [linear; angular]
  Vec6 drift;                    // classical tip acceleration at qdd = 0, world axes
  Matrix3d R;                    // tool frame in the world
  Vector3d p;

  explicit Arm(const ArmSpec& s, const Vector3d& gravity) {
    using namespace pinocchio;
    VectorXd armature(s.joints.size());
    for (size_t k = 0; k < s.joints.size(); ++k) {
      const JointSpec& j = s.joints[k];
      const std::string name = s.name + "_j" + std::to_string(k + 1);
      JointIndex id;
      if (j.kind == 'R') id = add_joint<JointModelRX, JointModelRY, JointModelRZ, JointModelRevoluteUnaligned>(model, j, name);
      else if (j.kind == 'U')
        id = add_joint<JointModelRUBX, JointModelRUBY, JointModelRUBZ, JointModelRevoluteUnboundedUnaligned>(model, j, name);
      else id = add_joint<JointModelPX, JointModelPY, JointModelPZ, JointModelPrismaticUnaligned>(model, j, name);
      model.appendBodyToJoint(id, Inertia(j.mass, j.lever, j.inertia), SE3::Identity());
      armature[k] = j.armature;
    }
    if (s.joints.empty()) throw Fail("arm " + s.name + ": no joint");
    model.armature = armature;
    world = s.world;
    model.gravity = Motion(world.rotation().transpose() * gravity, Vector3d::Zero());
    nv = model.nv;
    frame = model.addFrame(Frame("mac_tool", (JointIndex)s.tool_parent, s.tool, OP_FRAME));
    for (JointIndex j = 1; j < (JointIndex)model.njoints; ++j)
      if (model.nqs[j] == 2) unbounded.emplace_back(model.idx_qs[j], model.idx_vs[j]);
    data = Data(model);
    pq = neutral(model);
    qd = zero = VectorXd::Zero(nv);
    Jl = Data::Matrix6x::Zero(6, nv);
    J = Mat6X::Zero(6, nv);
  }

  // the angles q (nv) as Pinocchio's configuration: continuous joints become (cos, sin)
  void set_state(const double* q, const double* v) {
    for (int i = 0; i < nv; ++i) qd[i] = v[i];
    if (unbounded.empty()) {
      for (int i = 0; i < nv; ++i) pq[i] = q[i];
      return;
    }
    for (pinocchio::JointIndex j = 1; j < (pinocchio::JointIndex)model.njoints; ++j) {
      const int iq = model.idx_qs[j], iv = model.idx_vs[j];
      if (model.nqs[j] == 2) { pq[iq] = std::cos(q[iv]); pq[iq + 1] = std::sin(q[iv]); }
      else pq[iq] = q[iv];
    }
  }

  // kinematics and dynamics of one tick: J, drift, R, p (world), data.M, data.nle
  void tick(const double* q, const double* v) {
    set_state(q, v);
    pinocchio::forwardKinematics(model, data, pq, qd, zero);
    pinocchio::computeJointJacobians(model, data, pq);
    pinocchio::updateFramePlacements(model, data);
    pinocchio::getFrameJacobian(model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED, Jl);
    const Vec6 a = pinocchio::getFrameClassicalAcceleration(model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED).toVector();
    pinocchio::crba(model, data, pq, pinocchio::Convention::WORLD);
    data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
    pinocchio::nonLinearEffects(model, data, pq, qd);
    const Matrix3d& Rw = world.rotation();
    J.topRows<3>().noalias() = Rw * Jl.topRows<3>();
    J.bottomRows<3>().noalias() = Rw * Jl.bottomRows<3>();
    drift.head<3>().noalias() = Rw * a.head<3>();
    drift.tail<3>().noalias() = Rw * a.tail<3>();
    const SE3 T = world * data.oMf[frame];
    R = T.rotation();
    p = T.translation();
  }
};

// ------------------------------------------------------------------------------ the ZYX output

// ZYX angles (yaw a, pitch b, roll c), R = Rz(a) Ry(b) Rx(c), and the rate map read off R
struct Zyx {
  double sa, ca, sb, cb, icb;
  Vector3d e;
  explicit Zyx(const Matrix3d& R) {
    e = Vector3d(std::atan2(R(1, 0), R(0, 0)), std::atan2(-R(2, 0), std::sqrt(R(0, 0) * R(0, 0) + R(1, 0) * R(1, 0))),
                 std::atan2(R(2, 1), R(2, 2)));
    cb = std::sqrt(R(0, 0) * R(0, 0) + R(1, 0) * R(1, 0));
    icb = 1 / cb;
    sa = R(1, 0) * icb;
    ca = R(0, 0) * icb;
    sb = -R(2, 0);
  }
  // e' = E(e)^-1 w for the world angular velocity w
  Vector3d rates(const Vector3d& w) const {
    const double c = (ca * w[0] + sa * w[1]) * icb;
    return Vector3d(w[2] + sb * c, -sa * w[0] + ca * w[1], c);
  }
  // E'(e) e' for the angle rates ed
  Vector3d rate_drift(const Vector3d& ed) const {
    const double a = ed[0], b = ed[1], c = ed[2];
    return Vector3d(-ca * a * b - (sa * a * cb + ca * sb * b) * c, -sa * a * b + (ca * a * cb - sa * sb * b) * c,
                    -cb * b * c);
  }
  // w = E(e) e'
  Vector3d omega(const Vector3d& ed) const {
    return Vector3d(-sa * ed[1] + ca * cb * ed[2], ca * ed[1] + sa * cb * ed[2], ed[0] - sb * ed[2]);
  }
};

double wrap(double a) {  // into (-pi, pi], as the generated runtime
  const double two_pi = 6.283185307179586476925, pi = 3.141592653589793238462;
  if (a > pi || a <= -pi) a -= two_pi * std::floor((a + pi) / two_pi);
  if (a <= -pi) a += two_pi;
  return a;
}

Matrix3d skew(const Vector3d& v) {
  Matrix3d S;
  S << 0, -v[2], v[1], v[2], 0, -v[0], -v[1], v[0], 0;
  return S;
}

// ------------------------------------------------------------------------------ controllers

struct Controller {
  Config cfg;
  std::vector<Arm> arms;
  std::vector<int> q0;  // first joint of every arm in the stacked vectors
  int nq = 0, ny = 0;
  std::vector<int> rows;  // closed chain: the rows of [v; w] kept (all 6, or x, y, w_z)

  explicit Controller(const std::string& path) : cfg(read_config(path)) {
    for (const ArmSpec& s : cfg.arms) {
      q0.push_back(nq);
      arms.emplace_back(s, cfg.gravity);
      nq += arms.back().nv;
    }
    const int per = cfg.orientation == "zyx" ? 6 : 3;
    closed = cfg.formulation == "closed_chain";
    ny = closed ? per : per * (int)arms.size();
    if ((int)cfg.angles.size() != ny) throw Fail("config: 'angles' needs one flag per output");
    if (closed) {
      if (cfg.orientation == "none") throw Fail("a closed chain needs orientation zyx or planar");
      rows = cfg.orientation == "planar" ? std::vector<int>{0, 1, 5} : std::vector<int>{0, 1, 2, 3, 4, 5};
      for (const Arm& a : arms)
        if (a.nv < per) throw Fail("closed chain: every arm needs at least as many joints as the object has outputs");
      for (const Arm& a : arms)
        if (a.nv > per && cfg.free_internal) throw Fail("closed chain: internal free needs arms of as many joints as outputs");
      if (cfg.free_internal && cfg.weights.size() != nq) throw Fail("config: load_weights needs one weight per joint");
    }
    if (cfg.tau_max.size() != 0 && cfg.tau_max.size() != nq) throw Fail("config: torque_limits needs one per joint");
  }

  bool closed = false;

  void step(const double* q, const double* qd, const double* yd, const double* yd_dot, const double* yd_ddot,
            double* tau) {
    if (closed) closed_chain(q, qd, yd, yd_dot, yd_ddot, tau);
    else
      for (size_t i = 0; i < arms.size(); ++i) {
        const int per = ny / (int)arms.size(), o = per * (int)i, j = q0[i];
        task_space(arms[i], q + j, qd + j, yd + o, yd_dot + o, yd_ddot + o, &cfg.angles[o], tau + j);
      }
    if (cfg.tau_max.size())
      for (int i = 0; i < nq; ++i) tau[i] = std::min(cfg.tau_max[i], std::max(-cfg.tau_max[i], tau[i]));
  }

  // v - b of one output block: yd'' - K1 e - K2 e' - b, with e wrapped for the angles
  void command(const VectorXd& y, const VectorXd& ydot, const VectorXd& b, const double* yd, const double* yd_dot,
               const double* yd_ddot, const int* angle, VectorXd& rhs) const {
    for (Eigen::Index i = 0; i < y.size(); ++i) {
      double e = y[i] - yd[i];
      const double ed = ydot[i] - yd_dot[i];
      if (angle[i]) e = wrap(e);
      rhs[i] = yd_ddot[i] - cfg.k1 * e - cfg.k2 * ed - b[i];
    }
  }

  void task_space(Arm& a, const double* q, const double* qd, const double* yd, const double* yd_dot,
                  const double* yd_ddot, const int* angle, double* tau) {
    a.tick(q, qd);
    const int n = a.nv;
    const Vec6 twist = a.J * a.qd;
    const std::string& o = cfg.orientation;
    const int m = o == "zyx" ? 6 : 3;
    MatrixXd A(m, n);
    VectorXd b(m), y(m), ydot(m), rhs(m);
    if (o == "none") {
      A = a.J.topRows<3>();
      b = a.drift.head<3>();
      y = a.p;
      ydot = twist.head<3>();
    } else {
      const Zyx z(a.R);
      const Vector3d ed = z.rates(twist.tail<3>());
      const Vector3d de = z.rates(a.drift.tail<3>() - z.rate_drift(ed));
      MatrixXd Je(3, n);
      for (int k = 0; k < n; ++k) Je.col(k) = z.rates(a.J.col(k).tail<3>());
      if (o == "zyx") {
        A << a.J.topRows<3>(), Je;
        b << a.drift.head<3>(), de;
        y << a.p, z.e;
        ydot << twist.head<3>(), ed;
      } else {  // planar: x, y, yaw
        A << a.J.topRows<2>(), Je.row(0);
        b << a.drift.head<2>(), de[0];
        y << a.p.head<2>(), z.e[0];
        ydot << twist.head<2>(), ed[0];
      }
    }
    command(y, ydot, b, yd, yd_dot, yd_ddot, angle, rhs);
    VectorXd w;
    if (m == n) {
      w = A.partialPivLu().solve(rhs);
    } else {  // minimum-norm inverse plus the null-space term (I - A^+ A) H, H = -k qd
      const VectorXd H = -cfg.null_damping * a.qd;
      w = A.transpose() * (A * A.transpose()).ldlt().solve(rhs - A * H) + H;
    }
    Eigen::Map<VectorXd>(tau, n).noalias() = a.data.M * w + a.data.nle;
  }

  void closed_chain(const double* q, const double* qd, const double* yd, const double* yd_dot, const double* yd_ddot,
                    double* tau) {
    const int k = (int)rows.size(), m = (int)arms.size();
    for (int i = 0; i < m; ++i) arms[i].tick(q + q0[i], qd + q0[i]);
    // the object frame and twist from arm 0: its tip pose times the inverse grasp
    const Arm& a0 = arms[0];
    const SE3 ginv = cfg.arms[0].grasp.inverse();
    const Matrix3d Ro = a0.R * ginv.rotation();
    const Vector3d po = a0.p + a0.R * ginv.translation();
    const Vec6 V0 = a0.J * a0.qd;
    const Vector3d w = V0.tail<3>();
    Vec6 Vo;
    Vo << V0.head<3>() + w.cross(po - a0.p), w;
    // object spatial inertia at its origin (world axes) and its bias
    const Vector3d rc = Ro * cfg.com, g = cfg.gravity;
    const Matrix3d Ic = Ro * cfg.inertia * Ro.transpose(), S = skew(rc);
    Mat6 Mo6;
    Mo6 << cfg.mass * Matrix3d::Identity(), -cfg.mass * S, cfg.mass * S, Ic - cfg.mass * S * S;
    const Vector3d wwr = w.cross(w.cross(rc));
    Vec6 bo6;
    bo6 << cfg.mass * wwr - cfg.mass * g, w.cross(Ic * w) + cfg.mass * rc.cross(wwr) - cfg.mass * rc.cross(g);
    MatrixXd P = MatrixXd::Zero(k, 6);
    for (int r = 0; r < k; ++r) P(r, rows[r]) = 1;
    const MatrixXd Mo = P * Mo6 * P.transpose();
    const VectorXd bo = P * bo6, nu = P * Vo;
    // the output: y' = A nu, y'' = A w + b; w = A^-1 (v - b) with A^-1 = blockdiag(I, E(e))
    VectorXd y(k), ydot(k), b = VectorXd::Zero(k), rhs(k), wo(k);
    if (k == 6) {
      const Zyx z(Ro);
      const Vector3d ed = z.rates(w);
      y << po, z.e;
      ydot << nu.head<3>(), ed;
      b.tail<3>() = -z.rates(z.rate_drift(ed));
      command(y, ydot, b, yd, yd_dot, yd_ddot, cfg.angles.data(), rhs);
      wo << rhs.head<3>(), z.omega(rhs.tail<3>());
    } else {
      y << po.head<2>(), Zyx(Ro).e[0];
      ydot = nu;
      command(y, ydot, b, yd, yd_dot, yd_ddot, cfg.angles.data(), rhs);
      wo = rhs;
    }
    // per arm: the grasp's twist map P X_i P', the in-plane Jacobian P J_i, and acc0_i
    std::vector<MatrixXd> PX(m), PJ(m);
    std::vector<VectorXd> acc0(m);
    for (int i = 0; i < m; ++i) {
      const Arm& a = arms[i];
      const Vector3d r = a.p - po;
      Mat6 X = Mat6::Identity();
      X.topRightCorner<3, 3>() = -skew(r);
      PX[i] = P * X * P.transpose();
      PJ[i] = P * a.J;
      Vec6 c;
      c << w.cross(w.cross(r)), Vector3d::Zero();
      acc0[i] = P * (c - a.drift);
    }
    if (!cfg.free_internal) {
      MatrixXd GG = MatrixXd::Zero(k, k);
      for (int i = 0; i < m; ++i) GG.noalias() += PX[i].transpose() * PX[i];
      const VectorXd mu = GG.ldlt().solve(Mo * wo + bo);
      for (int i = 0; i < m; ++i) {
        const Arm& a = arms[i];
        Vec6 f;
        f << Ro * cfg.arms[i].wrench.head<3>(), Ro * cfg.arms[i].wrench.tail<3>();
        const VectorXd lam = PX[i] * mu + P * f;
        VectorXd qdd;
        if (a.nv == k) {
          qdd = PJ[i].partialPivLu().solve(PX[i] * wo + acc0[i]);
        } else {  // redundant arm: minimum-norm solution plus the damped self-motion, H = -k qd
          const VectorXd H = -cfg.null_damping * a.qd;
          qdd = PJ[i].transpose() * (PJ[i] * PJ[i].transpose()).ldlt().solve(PX[i] * wo + acc0[i] - PJ[i] * H) + H;
        }
        Eigen::Map<VectorXd>(tau + q0[i], a.nv).noalias() = a.data.M * qdd + a.data.nle + PJ[i].transpose() * lam;
      }
      return;
    }
    // internal_wrench: free: D w + E = B tau distributed with the least weighted energy
    MatrixXd D = Mo, B(k, nq);
    VectorXd E = bo;
    for (int i = 0; i < m; ++i) {
      const Arm& a = arms[i];
      MatrixXd rhs_i(k, k + 1);
      rhs_i << PX[i], acc0[i];
      const MatrixXd sol = PJ[i].partialPivLu().solve(rhs_i);
      const MatrixXd Jth = sol.leftCols(k);
      D.noalias() += Jth.transpose() * a.data.M * Jth;
      E.noalias() += Jth.transpose() * (a.data.M * sol.col(k) + a.data.nle);
      B.middleCols(q0[i], a.nv) = Jth.transpose();
    }
    const VectorXd F = D * wo + E;
    const VectorXd winv = cfg.weights.cwiseInverse();
    const MatrixXd BW = winv.asDiagonal() * B.transpose();
    Eigen::Map<VectorXd>(tau, nq) = BW * (B * BW).partialPivLu().solve(F);
  }
};

double now_us() {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// time: the states of csrc/mac_bench.c (same generator), q[0] nudged by 1e-9 every tick
int bench(Controller& c, long n, int reps) {
  std::vector<double> q(c.nq), qd(c.nq), yd(c.ny), ydd(c.ny), yddd(c.ny), tau(c.nq), times;
  std::uint32_t s = 12345u;
  for (int i = 0; i < c.nq; ++i) {
    s = s * 1103515245u + 12345u;
    q[i] = ((s >> 8) % 2000) / 1000.0 - 1.0;
    s = s * 1103515245u + 12345u;
    qd[i] = ((s >> 8) % 2000) / 1000.0 - 1.0;
  }
  for (int i = 0; i < c.ny; ++i) { yd[i] = 0.1 * i; ydd[i] = 0; yddd[i] = 0.01 * i; }
  double sink = 0;
  auto tick = [&]() {
    q[0] += 1e-9;
    c.step(q.data(), qd.data(), yd.data(), ydd.data(), yddd.data(), tau.data());
    sink += tau[0];
  };
  for (long k = 0; k < n / 10; ++k) tick();
  for (int r = 0; r < reps; ++r) {
    const double t0 = now_us();
    for (long k = 0; k < n; ++k) tick();
    times.push_back((now_us() - t0) / n);
  }
  std::sort(times.begin(), times.end());
  std::printf("nq=%d ny=%d reference_tick_us=%.4f (checksum %.6g)\n", c.nq, c.ny, times[times.size() / 2], sink);
  return 0;
}

int check(Controller& c, const std::string& path) {
  std::ifstream f(path);
  if (!f) throw Fail("cannot read " + path);
  const int need = 2 * c.nq + 3 * c.ny;
  std::string line;
  std::vector<double> tau(c.nq);
  while (std::getline(f, line)) {
    std::istringstream in(line);
    std::vector<double> v;
    double x;
    while (in >> x) v.push_back(x);
    if (v.empty()) continue;
    if ((int)v.size() != need)
      throw Fail("--check: a state line needs " + std::to_string(need) + " numbers (q qd yd yd_dot yd_ddot), got " +
                 std::to_string(v.size()));
    const double* q = v.data();
    c.step(q, q + c.nq, q + 2 * c.nq, q + 2 * c.nq + c.ny, q + 2 * c.nq + 2 * c.ny, tau.data());
    for (int i = 0; i < c.nq; ++i) std::printf(i ? " %.17g" : "%.17g", tau[i]);
    std::printf("\n");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s CONFIG [TICKS [BATCHES]] | CONFIG --check STATES\n", argv[0]);
    return 2;
  }
  try {
    Controller c(argv[1]);
    if (argc > 2 && std::string(argv[2]) == "--check") {
      if (argc < 4) throw Fail("--check needs a states file");
      return check(c, argv[3]);
    }
    const long n = argc > 2 ? std::atol(argv[2]) : 200000;
    const int reps = argc > 3 ? std::max(1, std::atoi(argv[3])) : 7;
    return bench(c, n, reps);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mac_reference: %s\n", e.what());
    return 2;
  }
}
