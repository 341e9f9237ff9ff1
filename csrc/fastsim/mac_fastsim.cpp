// mac's compiled closed loop: the generated controller (called through function pointers to
// its <name>_init and <name>_step_x) on free arms simulated with Pinocchio's C++ algorithms
// (aba, forward kinematics, frame velocities), integrated with the fixed-step RK4 and the
// zero-order hold of mac.harness.simulate.simulate, in one call (mac.harness.fastsim).
//
// The arms' Pinocchio models are handed over per run, joint by joint, as the Python plant
// has them (mac.harness.fastsim._plant_config: the plant's perturbation and per-sample
// params included), so the plant is Pinocchio's, independent of the controller's model.
// Plants: 0 rigid torque-driven, 1 DC motors (voltage in; L > 0: the currents are states,
// L = 0: algebraic), 2 flexible joints (springs K, link-side rotors Jr); the equations of
// mac/harness/plants.py, operation for operation.  Plant 3: the rigid closed chain
// (ClosedChainPlant): one model of every arm and the object's free flyer, a CONTACT_6D
// RigidConstraintModel per grasp with the plant's Baumgarte gains, constraintDynamics with its
// proximal settings, the configuration moved by pinocchio::integrate; records the drift and
// the internal wrench as ClosedChainPlant.drift / internal_wrench do.  By default its
// accelerations are a generated step instead (mac_plantgen's PREFIX_chain: crba, nle, the
// grasps' Jacobian and drift on the plant's inertias, the KKT system solved here by Cholesky,
// Chain::generated_accel), constraintDynamics where that step does not apply.  Plant 4: the
// flexible closed chain (FlexibleClosedChainPlant): plant 3's links driven by the springs,
// the rotors' states, arm 0's internal wrench (from the constraint forces) among the outputs.
// Plant 0 with a contact section: mac.harness.plants.ContactPlant, the penalty planes at the
// tips (fixed, or held by another arm's tip), a fixed plane's face contact (its tilt moment),
// a curved surface (Phi's C), the wrist sensors and the arms reading joint torques J' F, whose
// values the controller reads as meas, and the pose output in task.frame (fixed in the world
// or carried by the tool) with task.weights' rows.  Every plant: the readings of simulate.measurement
// (mac.harness.loop.readings: noise drawn ahead in NumPy, quantization, a delay of ticks).
// Plant 5: the object on a surface (SurfacePlant): plant 3's chain with the surface's row in a
// KKT system solved in least squares as SurfacePlant.solve does, the surface's kinematics
// CasADi's C of the plant's own function (mac.harness.fastsim._surface_library), the normal
// force the controller reads as meas.
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/constrained-dynamics.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody.hpp>

#include "plant_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Eigen::VectorXd;
using pinocchio::SE3;

typedef void (*init_fn)(void*);
using mac_fastsim::Reader;
using mac_fastsim::read_links;

typedef int (*step_x_fn)(void*, double, const double*, const double*, const double*, double*);
// a function of mac_plantgen.cpp (an arm's aba or tool kinematics), CasADi's calling convention
typedef int (*casadi_fn)(const double**, double**, long long*, double*, int);
// the surface's kinematics (mac.emit._casadi_source: casadi_int is int)
typedef int (*surface_fn)(const double**, double**, int*, double*, int);
// a curved contact surface (mac.harness.fastsim._curved_library): p (3) -> [Phi, grad Phi (3),
// its Hessian (9, row-major)]
typedef void (*curved_fn)(const double*, double*);

// the joints' friction b qd + fc tanh(qd / eps) (mac.harness.plants.joint_friction),
// subtracted from the torque on the links; off unless the configuration gives it
struct Friction {
  bool on = false;
  VectorXd b, fc, out;  // out: the torques after friction
  double eps = 1.0;
  void read(Reader& r, int n) {
    on = r.integer() != 0;
    if (!on) return;
    b.resize(n);
    fc.resize(n);
    out.resize(n);
    for (int i = 0; i < n; ++i) b[i] = r.next();
    for (int i = 0; i < n; ++i) fc[i] = r.next();
    eps = r.next();
  }
  // t - friction(v) over the n joints, or t itself when off
  const double* apply(const double* t, const double* v) {
    if (!on) return t;
    for (int i = 0; i < out.size(); ++i) out[i] = t[i] - (b[i] * v[i] + fc[i] * std::tanh(v[i] / eps));
    return out.data();
  }
};

struct Arm {
  pinocchio::Model model;
  pinocchio::Data data;
  pinocchio::FrameIndex frame = 0;
  SE3 world;
  int nv = 0;
  std::vector<std::pair<int, int>> unbounded;
  VectorXd pq, qd, tau;
  casadi_fn generated = nullptr;  // the generated aba, or Pinocchio's templates (nullptr)
  casadi_fn generated_tool = nullptr;  // the generated tool pose and velocity (mac_plantgen), or nullptr
  VectorXd pi;                 // its inputs: the links' dynamic parameters (10 per link)
  pinocchio::Data::Matrix6x J;  // the contact plant's tip Jacobian (Pinocchio's templates)
  bool framed = false;          // task.frame: the pose output in F (F^-1 T), the twist by R_F'
  bool on_tool = false;         // task.frame.fixed_to: tool: the pose of T F, the twist at F's origin
  Matrix3d RF = Matrix3d::Identity();
  Vector3d oF = Vector3d::Zero();

  explicit Arm(Reader& r) {
    using namespace pinocchio;
    read_links(r, model);
    nv = model.nv;
    const int fparent = r.integer();
    const SE3 F = r.se3();
    frame = model.addFrame(Frame("mac_tool", (JointIndex)fparent, F, OP_FRAME));
    world = r.se3();
    for (JointIndex j = 1; j < (JointIndex)model.njoints; ++j)
      if (model.nqs[j] == 2) unbounded.emplace_back(model.idx_qs[j], model.idx_vs[j]);
    data = Data(model);
    pq = neutral(model);
    qd = tau = VectorXd::Zero(nv);
    pi.resize(10 * (model.njoints - 1));
    for (JointIndex j = 1; j < (JointIndex)model.njoints; ++j) pi.segment<10>(10 * (j - 1)) = model.inertias[j].toDynamicParameters();
  }

  void set(const double* q, const double* v) {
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

  void accel(const double* q, const double* v, const double* t, double* out) {
    if (generated) {  // the same algorithm unrolled: q as angles (cos, sin inside), pi the inertias
      const double* arg[4] = {q, v, t, pi.data()};
      double* res[1] = {out};
      generated(arg, res, nullptr, nullptr, 0);
      return;
    }
    set(q, v);
    for (int i = 0; i < nv; ++i) tau[i] = t[i];
    pinocchio::aba(model, data, pq, qd, tau);
    for (int i = 0; i < nv; ++i) out[i] = data.ddq[i];
  }

  // y (3: position, planar: x y yaw, zyx: position and ZYX angles) and its rate
  int measure(const double* q, const double* v, int orientation, double* y, double* yd) {
    Vector3d p, vl, w;
    Matrix3d R;
    if (generated_tool) {  // the same kinematics unrolled: [p, R (row-major), v, w]
      double tool[18];
      const double* arg[2] = {q, v};
      double* res[1] = {tool};
      generated_tool(arg, res, nullptr, nullptr, 0);
      for (int i = 0; i < 3; ++i) {
        p[i] = tool[i];
        for (int j = 0; j < 3; ++j) R(i, j) = tool[3 + 3 * i + j];
        vl[i] = tool[12 + i];
        w[i] = tool[15 + i];
      }
    } else {
      set(q, v);
      pinocchio::forwardKinematics(model, data, pq, qd);
      pinocchio::updateFramePlacements(model, data);
      const SE3 T = world * data.oMf[frame];
      const pinocchio::Motion m = pinocchio::getFrameVelocity(model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED);
      vl = world.rotation() * m.linear();
      w = world.rotation() * m.angular();
      p = T.translation();
      R = T.rotation();
    }
    if (framed && on_tool) {  // PinocchioSystem._framed on the tool: T F, v + w x r at r = R o_F
      const Vector3d rr = R * oF;
      p += rr;
      vl += w.cross(rr);
      R = R * RF;
    } else if (framed) {  // PinocchioSystem._framed: F^-1 T, the world-aligned twist rotated by R_F'
      p = RF.transpose() * (p - oF);
      R = RF.transpose() * R;
      vl = RF.transpose() * vl;
      w = RF.transpose() * w;
    }
    if (orientation == 0) {
      for (int i = 0; i < 3; ++i) { y[i] = p[i]; yd[i] = vl[i]; }
      return 3;
    }
    const double a = std::atan2(R(1, 0), R(0, 0));
    const double b = std::atan2(-R(2, 0), std::sqrt(R(0, 0) * R(0, 0) + R(1, 0) * R(1, 0)));
    const double c = std::atan2(R(2, 1), R(2, 2));
    Matrix3d B;  // w = B [a', b', c'] (mac.harness.reference.euler_zyx_rate_matrix)
    B << 0.0, -std::sin(a), std::cos(a) * std::cos(b), 0.0, std::cos(a), std::sin(a) * std::cos(b), 1.0, 0.0, -std::sin(b);
    const Vector3d er = B.partialPivLu().solve(w);
    if (orientation == 1) {
      y[0] = p[0]; y[1] = p[1]; y[2] = a;
      yd[0] = vl[0]; yd[1] = vl[1]; yd[2] = er[0];
      return 3;
    }
    const double e[3] = {a, b, c};
    for (int i = 0; i < 3; ++i) { y[i] = p[i]; yd[i] = vl[i]; y[3 + i] = e[i]; yd[3 + i] = er[i]; }
    return 6;
  }
};


// The rigid closed chain (mac.harness.plants.ClosedChainPlant), handed over as Python built it.
struct Chain {
  pinocchio::Model model;
  pinocchio::Data data;
  std::vector<pinocchio::RigidConstraintModel> cms;
  std::vector<pinocchio::RigidConstraintData> cds;
  pinocchio::ProximalSettings prox;
  std::vector<int> tipj;
  std::vector<SE3> tip, grasp;
  int nth = 0, planar = 0, nc = 0, nv = 0;
  VectorXd c, v, tau, dv;
  VectorXd K, Jr, spring;  // flexible (FlexibleClosedChainPlant): springs and rotors
  bool flex = false;
  Friction friction;
  // SurfacePlant: the surface's row beside the grasps (kind 5)
  bool surface = false;
  surface_fn kin = nullptr;
  int nr = 0;               // r = [Phi; r_p]'s size
  double skp = 0.0, skd = 0.0;
  std::vector<double> kw;   // its work
  VectorXd r, rdot, lam_kkt;  // the last solve's r, r', the grasps' multipliers
  double fn = 0.0;          // and its normal force -lambda_s
  Eigen::MatrixXd Jg, J, M, KKT;
  VectorXd rhs, b;
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod;
  // the generated step (plants 3, 4; nullptr: constraintDynamics): its inputs pi (the links'
  // and the object's dynamic parameters, 10 per joint), outputs and the solve's work
  casadi_fn generated = nullptr;
  VectorXd pi, gnle, gdrift, gverr, grel, grhs, gz, gr;
  Eigen::MatrixXd gM, gJ;
  // the solve's dense work, allocated once (small loops: Eigen's blocked products and
  // triangular solves cost more in dispatch than in arithmetic at these sizes): Y (nv x m,
  // row-major: J's column-major storage), S and its Cholesky factor L (lower)
  std::vector<double> gYr, gSl, gL;
  VectorXd lam_c;  // the grasps' multipliers of the last accel (Pinocchio's lambda_c)
  bool solved_generated = false;  // whether the generated step solved the last accel
  // the last accel's inputs (x, v, the torques after friction) and accelerations: a tick's
  // record (internal wrench) and its RK4 first stage solve the same state under the same torque
  std::vector<double> last_in, last_out;
  bool has_last = false;
  VectorXd dint;  // integrate's result
  // internal's work (nrows, nrows x nrows: G, its Gram matrix and LU)
  VectorXd ilam, ilr, igl, igs, itmp, ires;
  Eigen::MatrixXd iG, iGGt;
  Eigen::PartialPivLU<Eigen::MatrixXd> ilu;

  explicit Chain(Reader& r) {
    using namespace pinocchio;
    read_links(r, model);
    nc = model.nq;
    nv = model.nv;
    for (const mac_fastsim::Grasp& g : mac_fastsim::read_grasps(r, nth, planar)) {
      RigidConstraintModel cm(CONTACT_6D, model, (JointIndex)g.j1, g.P1, (JointIndex)g.j2, g.P2, LOCAL);
      cm.setBaumgarteCorrectorParameters(BaumgarteCorrectorParametersTpl<double>(g.kp, g.kd));
      cms.push_back(cm);
      tipj.push_back(g.j1);
      tip.push_back(g.P1);
      grasp.push_back(g.P2);
    }
    const double aa = r.next(), ra = r.next(), mu = r.next();
    const int it = r.integer();
    prox = ProximalSettings(aa, ra, mu, it);
    data = Data(model);
    for (auto& cm : cms) cds.push_back(cm.createData());
    initConstraintDynamics(model, data, cms, cds);
    c.resize(nc);
    v.resize(nv);
    tau = VectorXd::Zero(nv);
    dv.resize(nv);
    pi.resize(10 * (model.njoints - 1));
    for (JointIndex j = 1; j < (JointIndex)model.njoints; ++j) pi.segment<10>(10 * (j - 1)) = model.inertias[j].toDynamicParameters();
    const int m = 6 * (int)cms.size();
    gM.resize(nv, nv);
    gnle.resize(nv);
    gJ.resize(m, nv);
    gdrift.resize(m);
    gverr.resize(m);
    grel.resize(12 * (int)cms.size());
    grhs.resize(m);
    gr.resize(m);
    gz.resize(nv);
    gYr.assign((size_t)nv * (size_t)m, 0.0);
    gSl.assign((size_t)m * (size_t)m, 0.0);
    gL.assign((size_t)m * (size_t)m, 0.0);
    lam_c = VectorXd::Zero(m);
    last_in.assign((size_t)(nc + nv + nth), 0.0);
    last_out.assign((size_t)nv, 0.0);
    dint.resize(nc);
    const int na = (int)cms.size(), nr = planar ? 3 : 6;
    ilam.resize(6 * na);
    ilr.resize(nr * na);
    igl.resize(nr);
    igs.resize(nr);
    itmp.resize(nr * na);
    ires.resize(nr * na);
    iG.resize(nr, nr * na);
    iGGt.resize(nr, nr);
    ilu = Eigen::PartialPivLU<Eigen::MatrixXd>(nr);
  }

  // the generated step (mac_plantgen's PREFIX_chain: M, nle, J and the grasps' drift terms,
  // the same algorithms on this model's inertias pi) and the KKT system solved here as
  // constraintDynamics poses it: M a = tau - nle + J' lambda, J a = drift - Kp e - Kd e'
  // with e = -log6(c1Mc2) (its Baumgarte correction, rhs).  M = U D U' by Pinocchio's
  // cholesky::decompose (the tree's sparsity: no fill-in between the arms and the object), then
  // the Schur complement S = Y' D^-1 Y, Y = U^-1 J', by a Cholesky factor L L':
  //   S lambda = rhs - Y' D^-1 U^-1 (tau - nle),   a = U^-T D^-1 U^-1 (tau - nle + J' lambda).
  // U^-1 J' on U's sparsity (a row's subtree only, as Pinocchio's Uiv), all in preallocated
  // storage: nothing is allocated per call.  Its exact
  // solution is the proximal iterations' limit (mu 1e-12: equal to round-off).  false where
  // M or S is not numerically positive definite (a pivot of S below 1e-12 of its largest
  // diagonal entry: dependent grasp rows), and the caller runs constraintDynamics, whose
  // proximal iterations take dependent rows.
  bool generated_accel(double* out) {
    const double* arg[3] = {c.data(), v.data(), pi.data()};
    double* res[6] = {gM.data(), gnle.data(), gJ.data(), gdrift.data(), gverr.data(), grel.data()};
    generated(arg, res, nullptr, nullptr, 0);
    for (size_t k = 0; k < cms.size(); ++k) {
      Matrix3d R;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) R(i, j) = grel[12 * (int)k + 3 * i + j];
      const SE3 c1Mc2(R, Vector3d(grel[12 * (int)k + 9], grel[12 * (int)k + 10], grel[12 * (int)k + 11]));
      const pinocchio::BaumgarteCorrectorParametersTpl<double>& bg = cms[k].m_baumgarte_parameters;
      const Eigen::Matrix<double, 6, 1> e = -pinocchio::log6(c1Mc2).toVector();
      grhs.segment<6>(6 * (int)k) = gdrift.segment<6>(6 * (int)k) - bg.Kp * e - bg.Kd * gverr.segment<6>(6 * (int)k);
    }
    data.M.triangularView<Eigen::Upper>() = gM.triangularView<Eigen::Upper>();
    pinocchio::cholesky::decompose(model, data);  // M = U D U'
    if (!(data.D.minCoeff() > 0.0)) return false;
    const int m = (int)grhs.size();
    const double* U = data.U.data();  // column-major nv x nv, unit upper
    const double* Dinv = data.Dinv.data();
    const std::vector<int>& nvt = data.nvSubtree_fromRow;
    double* Y = gYr.data();
    std::memcpy(Y, gJ.data(), sizeof(double) * (size_t)nv * (size_t)m);  // Y = J' (row-major)
    // Y = U^-1 J', row by row from the last (Pinocchio's Uiv on every column at once): row k
    // less U(k, j) Y_j over k's subtree's rows j
    for (int k = nv - 2; k >= 0; --k) {
      double* yk = Y + (size_t)k * (size_t)m;
      for (int j = k + 1; j < k + nvt[(size_t)k]; ++j) {
        const double u = U[k + (size_t)j * (size_t)nv];
        const double* yj = Y + (size_t)j * (size_t)m;
        for (int a = 0; a < m; ++a) yk[a] -= u * yj[a];
      }
    }
    gz = tau - gnle;
    pinocchio::cholesky::Uiv(model, data, gz);  // U^-1 (tau - nle)
    // S = Y' D^-1 Y and r = rhs - Y' D^-1 U^-1 (tau - nle), row by row over each row's
    // nonzero columns (an arm's rows reach only its own grasp's): the terms left out are exact
    // zeros; whole rows of S, not its triangle, for loops of one length
    double* S = gSl.data();
    std::fill(gSl.begin(), gSl.end(), 0.0);
    gr = grhs;
    for (int i = 0; i < nv; ++i) {
      const double* yi = Y + (size_t)i * (size_t)m;
      int lo = 0, hi = m;
      while (lo < hi && yi[lo] == 0.0) ++lo;
      while (hi > lo && yi[hi - 1] == 0.0) --hi;
      const double di = Dinv[i], wz = di * gz[i];
      for (int a = lo; a < hi; ++a) gr[a] -= yi[a] * wz;
      for (int a = lo; a < hi; ++a) {
        double* sa = S + (size_t)a * (size_t)m;
        const double ya = di * yi[a];
        for (int b = lo; b < hi; ++b) sa[b] += ya * yi[b];
      }
    }
    // S = L L' (Cholesky, lower); false at a pivot that is not positive or below 1e-12 of S's
    // largest diagonal entry (squared), as Eigen's LLT and the guard before it
    double* L = gL.data();
    double smax = 0.0, pmin = 0.0;
    for (int j = 0; j < m; ++j) {
      const double* lj = L + (size_t)j * (size_t)m;
      double d = S[(size_t)j * (size_t)m + j];
      smax = j == 0 ? d : std::max(smax, d);
      for (int k = 0; k < j; ++k) d -= lj[k] * lj[k];
      if (!(d > 0.0)) return false;
      const double ljj = std::sqrt(d);
      pmin = j == 0 ? ljj : std::min(pmin, ljj);
      L[(size_t)j * (size_t)m + j] = ljj;
      for (int i = j + 1; i < m; ++i) {
        double* li = L + (size_t)i * (size_t)m;
        double e = S[(size_t)i * (size_t)m + j];
        for (int k = 0; k < j; ++k) e -= li[k] * lj[k];
        li[j] = e / ljj;
      }
    }
    if (!(pmin * pmin > 1e-12 * smax)) return false;
    for (int i = 0; i < m; ++i) {  // lambda = L'^-1 L^-1 r
      const double* li = L + (size_t)i * (size_t)m;
      double e = gr[i];
      for (int k = 0; k < i; ++k) e -= li[k] * lam_c[k];
      lam_c[i] = e / li[i];
    }
    for (int i = m - 1; i >= 0; --i) {
      double e = lam_c[i];
      for (int k = i + 1; k < m; ++k) e -= L[(size_t)k * (size_t)m + i] * lam_c[k];
      lam_c[i] = e / L[(size_t)i * (size_t)m + i];
    }
    for (int i = 0; i < nv; ++i) {  // D^-1 (U^-1 (tau - nle) + Y lambda)
      const double* yi = Y + (size_t)i * (size_t)m;
      double e = gz[i];
      for (int a = 0; a < m; ++a) e += yi[a] * lam_c[a];
      gz[i] = Dinv[i] * e;
    }
    pinocchio::cholesky::Utiv(model, data, gz);  // a = U^-T D^-1 U^-1 (tau - nle + J' lambda)
    if (!gz.allFinite()) return false;
    for (int i = 0; i < nv; ++i) out[i] = gz[i];
    return true;
  }

  void read_flexible(Reader& r) {
    flex = true;
    K.resize(nth);
    Jr.resize(nth);
    spring.resize(nth);
    for (int i = 0; i < nth; ++i) K[i] = r.next();
    for (int i = 0; i < nth; ++i) Jr[i] = r.next();
  }

  // the springs' torques K (theta - q) of the flexible chain's state s
  const double* springs(const double* s) {
    const double* th = s + nc + nv;
    for (int i = 0; i < nth; ++i) spring[i] = K[i] * (th[i] - s[i]);
    return spring.data();
  }

  // SurfacePlant's numbers: r's size, the surface's Baumgarte gains, its function's work size
  void read_surface(Reader& r_) {
    surface = true;
    nr = r_.integer();
    skp = r_.next();
    skd = r_.next();
    kw.assign((size_t)r_.integer(), 0.0);
    r.resize(nr);
    rdot.resize(nr);
    const int ng = 6 * (int)cms.size();
    Jg = Eigen::MatrixXd::Zero(ng, nv);
    J = Eigen::MatrixXd::Zero(ng + 1, nv);
    KKT = Eigen::MatrixXd::Zero(nv + ng + 1, nv + ng + 1);
    rhs.resize(ng + 1);
    b.resize(nv + ng + 1);
  }

  // the constrained accelerations (nv) at (x, v) for the arms' torques t (nth)
  void accel(const double* x, const double* vv, const double* t, double* out) {
    for (int i = 0; i < nc; ++i) c[i] = x[i];
    for (int i = 0; i < nv; ++i) v[i] = vv[i];
    const double* tl = friction.apply(t, vv);
    for (int i = 0; i < nth; ++i) tau[i] = tl[i];
    for (int i = nth; i < nv; ++i) tau[i] = 0.0;
    // the same inputs as the last call: its results (every one of them kept: out, lam_c,
    // lam_kkt, fn, r, r'), bit for bit what solving again gives
    double* in = last_in.data();
    if (has_last && std::memcmp(in, x, sizeof(double) * (size_t)nc) == 0 &&
        std::memcmp(in + nc, vv, sizeof(double) * (size_t)nv) == 0 &&
        std::memcmp(in + nc + nv, tl, sizeof(double) * (size_t)nth) == 0) {
      std::memcpy(out, last_out.data(), sizeof(double) * (size_t)nv);
      return;
    }
    solve(out);
    std::memcpy(in, x, sizeof(double) * (size_t)nc);
    std::memcpy(in + nc, vv, sizeof(double) * (size_t)nv);
    std::memcpy(in + nc + nv, tl, sizeof(double) * (size_t)nth);
    std::memcpy(last_out.data(), out, sizeof(double) * (size_t)nv);
    has_last = true;
  }

  // accel's solve at c, v, tau
  void solve(double* out) {
    solved_generated = generated && !surface && generated_accel(out);
    if (solved_generated) return;
    pinocchio::constraintDynamics(model, data, c, v, tau, cms, cds, prox);
    if (surface) { solve_surface(out); return; }
    lam_c = data.lambda_c;
    for (int i = 0; i < nv; ++i) out[i] = data.ddq[i];
  }

  // SurfacePlant.solve after the grasps' constraintDynamics (data at c, v, tau): its KKT system
  //   [M -J'; J 0] [a; lambda] = [tau - nle; J_g a_g; -gamma - Kp Phi - Kd Phi']
  // in least squares, its minimum-norm solution with the directions below 1e-11 of the largest
  // dropped (numpy's lstsq with rcond 1e-11 there, by an SVD; here a complete orthogonal
  // decomposition, QR with column pivoting, with that threshold on its pivots: the same
  // solution, a in full and the dependent grasp rows' multipliers the minimum-norm ones, in a
  // tenth of a 25 x 25 SVD's time; the dropped directions are exact dependencies, at round-off
  // against the kept ones' 1e-3 of the largest, so both drop the same)
  void solve_surface(double* out) {
    const int ng = 6 * (int)cms.size();
    const VectorXd a_g = data.ddq;
    Jg.setZero();
    pinocchio::getConstraintsJacobian(model, data, cms, cds, Jg);
    const Eigen::Quaterniond qo(c[nth + 6], c[nth + 3], c[nth + 4], c[nth + 5]);
    const Matrix3d Ro = qo.matrix();
    double p[3] = {c[nth], c[nth + 1], c[nth + 2]}, Rv[9], Vl[6], Js[6], gamma = 0.0;
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) Rv[3 * j + i] = Ro(i, j);  // column-major, as R.ravel(order="F")
    for (int i = 0; i < 6; ++i) Vl[i] = v[nth + i];
    const double* arg[3] = {p, Rv, Vl};
    double* res[4] = {r.data(), rdot.data(), Js, &gamma};
    kin(arg, res, nullptr, kw.data(), 0);
    J.setZero();
    J.topRows(ng) = Jg;
    for (int i = 0; i < 6; ++i) J(ng, nth + i) = Js[i];
    rhs.head(ng) = Jg * a_g;
    rhs[ng] = -gamma - skp * r[0] - skd * rdot[0];
    M = pinocchio::crba(model, data, c);
    M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
    const VectorXd nle = pinocchio::nonLinearEffects(model, data, c, v);
    KKT.setZero();
    KKT.topLeftCorner(nv, nv) = M;
    KKT.topRightCorner(nv, ng + 1) = -J.transpose();
    KKT.bottomLeftCorner(ng + 1, nv) = J;
    b.head(nv) = tau - nle;
    b.tail(ng + 1) = rhs;
    cod.setThreshold(1e-11);
    cod.compute(KKT);
    const VectorXd sol = cod.solve(b);
    for (int i = 0; i < nv; ++i) out[i] = sol[i];
    lam_kkt = sol.segment(nv, ng);
    fn = -sol[nv + ng];
  }

  // configuration x "+" dx (nv) by pinocchio::integrate
  void integrate(const double* x, const double* dx, double* out) {
    for (int i = 0; i < nc; ++i) c[i] = x[i];
    for (int i = 0; i < nv; ++i) dv[i] = dx[i];
    pinocchio::integrate(model, c, dv, dint);
    for (int i = 0; i < nc; ++i) out[i] = dint[i];
  }

  SE3 object(const double* x) const {
    const double* p = x + nth;
    const Eigen::Quaterniond q(p[6], p[3], p[4], p[5]);
    return SE3(q.matrix(), Vector3d(p[0], p[1], p[2]));
  }

  // ClosedChainPlant.measure: the object's pose output and its rate from the free flyer
  int measure(const double* x, const double* vv, double* y, double* yd) const {
    const SE3 T = object(x);
    const Matrix3d& R = T.rotation();
    const double a = std::atan2(R(1, 0), R(0, 0));
    const double b = std::atan2(-R(2, 0), std::sqrt(R(0, 0) * R(0, 0) + R(1, 0) * R(1, 0)));
    const double cc = std::atan2(R(2, 1), R(2, 2));
    const Vector3d w = R * Vector3d(vv[nth + 3], vv[nth + 4], vv[nth + 5]);
    const Vector3d vo = R * Vector3d(vv[nth], vv[nth + 1], vv[nth + 2]);
    const Vector3d& p = T.translation();
    if (planar) {
      y[0] = p[0]; y[1] = p[1]; y[2] = a;
      yd[0] = vo[0]; yd[1] = vo[1]; yd[2] = w[2];
      return 3;
    }
    Matrix3d B;
    B << 0.0, -std::sin(a), std::cos(a) * std::cos(b), 0.0, std::cos(a), std::sin(a) * std::cos(b), 1.0, 0.0, -std::sin(b);
    const Vector3d er = B.partialPivLu().solve(w);
    const double e[3] = {a, b, cc};
    for (int i = 0; i < 3; ++i) { y[i] = p[i]; yd[i] = vo[i]; y[3 + i] = e[i]; yd[3 + i] = er[i]; }
    return 6;
  }

  // ClosedChainPlant.drift
  double drift(const double* x) {
    for (int i = 0; i < nc; ++i) c[i] = x[i];
    pinocchio::forwardKinematics(model, data, c);
    const SE3 To = object(x);
    double out = 0.0;
    for (size_t i = 0; i < cms.size(); ++i) {
      const Vector3d d = (data.oMi[tipj[i]] * tip[i]).translation() - (To * grasp[i]).translation();
      out = std::max(out, d.norm());
    }
    return out;
  }

  int nrows() const { return (planar ? 3 : 6) * (int)cms.size(); }

  // ClosedChainPlant.internal_wrench: (I - G^+ G) lambda on the kept rows
  void internal(const double* x, const double* vv, const double* t, double* out) {
    accel(x, vv, t, dv.data());
    pinocchio::forwardKinematics(model, data, c);  // the tips' poses (the generated step leaves data)
    const int na = (int)cms.size(), nr = planar ? 3 : 6;
    const int rows6[6] = {0, 1, 2, 3, 4, 5}, rows3[3] = {0, 1, 5};
    const int* rows = planar ? rows3 : rows6;
    VectorXd& lam = ilam;
    for (int i = 0; i < na; ++i) {
      const Eigen::Matrix<double, 6, 1> l = surface ? Eigen::Matrix<double, 6, 1>(lam_kkt.segment<6>(6 * i))
                                                    : Eigen::Matrix<double, 6, 1>(lam_c.segment<6>(6 * i));
      const Matrix3d R = (data.oMi[tipj[i]] * tip[i]).rotation();
      lam.segment<3>(6 * i) = -(R * l.head<3>());
      lam.segment<3>(6 * i + 3) = -(R * l.tail<3>());
    }
    const Vector3d po(x[nth], x[nth + 1], x[nth + 2]);
    Eigen::MatrixXd& G = iG;
    VectorXd& lr = ilr;
    for (int i = 0; i < na; ++i) {
      const Vector3d rr = (data.oMi[tipj[i]] * tip[i]).translation() - po;
      Eigen::Matrix<double, 6, 6> Xt = Eigen::Matrix<double, 6, 6>::Identity();
      Xt.block<3, 3>(3, 0) << 0, -rr[2], rr[1], rr[2], 0, -rr[0], -rr[1], rr[0], 0;
      for (int a = 0; a < nr; ++a) {
        lr[nr * i + a] = lam[6 * i + rows[a]];
        for (int b = 0; b < nr; ++b) G(a, nr * i + b) = Xt(rows[a], rows[b]);
      }
    }
    iGGt.noalias() = G * G.transpose();
    ilu.compute(iGGt);
    igl.noalias() = G * lr;
    igs = ilu.solve(igl);
    itmp.noalias() = G.transpose() * igs;
    ires = lr - itmp;
    for (int i = 0; i < nr * na; ++i) out[i] = ires[i];
  }
};

struct Loop {
  std::vector<Arm> arms;
  std::vector<int> start;
  int nq = 0, kind = 0, electrical = 0, orientation = 0, ns = 0, nx = 0;
  VectorXd G, kt, ke, R, L, Br, K, Jr;
  VectorXd tau, acc;

  Friction friction;  // the free arms' (a chain's is its own)
  std::unique_ptr<Chain> chain;

  // ContactPlant (mac/harness/plants/contact.py): the planes, the sensors and, per
  // evaluation, every arm's tip and every plane's force.  The model's numbers come from the
  // Python plant (_contact_config); the equations are ContactPlant's, written again here
  // operation for operation because they run at every RK4 stage (the same kinematics as
  // Pinocchio's Python bindings: forwardKinematics, getFrameVelocity, computeFrameJacobian).
  struct Plane {
    bool on = false;
    double k = 0.0, b = 0.0;
    Vector3d point = Vector3d::Zero(), normal = Vector3d::Zero();
    int holder = -1, axis = -1;  // the arm holding the plane (-1: fixed); the force row's axis
    Vector3d e = Vector3d::Zero();  // that axis in the world (task.frame's column, or the world's;
                                    // on the tool: in the tip frame, turned by R_tip per evaluation)
    double wp = 0.0, wf = 1.0;      // the row's weights W_p, W_F (task.weights, 000 eq. 21)
    bool curved = false;            // environment[].surface.expression: Phi's C (set by the run)
    curved_fn phi = nullptr;
    bool face = false;              // a face contact (environment[].face): its tilt stiffnesses
    double krx = 0.0, kry = 0.0;
    struct Moment {                 // a moment row: its index in the arm's y, axis e, W_p, W_F
      int row;
      Vector3d e;
      double wp, wf;
    };
    std::vector<Moment> moments;
  };
  struct Tip {
    Vector3d p, v, w;
    Matrix3d R;
    Eigen::MatrixXd J;  // (6, nv) [linear; angular], world axes
  };
  struct Force {
    Vector3d f = Vector3d::Zero(), n = Vector3d::Zero(), nd = Vector3d::Zero();
    double d = 0.0, dd = 0.0;
    Vector3d m = Vector3d::Zero(), md = Vector3d::Zero();  // a face's moment and rate, whatever d
  };
  bool contact = false;
  std::vector<Plane> planes;
  std::vector<Tip> tips;
  std::vector<Force> forces;
  std::vector<std::pair<int, pinocchio::FrameIndex>> sensors;  // (arm, frame)
  std::vector<int> torque_arms;  // environment[].force_from: joint_torques: the arms reading J' F
  VectorXd bias;
  int nmeas = 0;
  bool on_tool = false;  // task.frame.fixed_to: tool (the force and moment rows' axes turn with the tip)
  // contacts()'s last (q, v): the tick's control, records and RK4 stage 1 evaluate one state
  std::vector<double> cq, cv;
  bool cached = false;
  int nd = 0;  // ds/dt's size (the tangent space)
  std::vector<double> dxv, zero, dsm, dxm, sp, sm;

  explicit Loop(Reader& r) {
    const int narms = r.integer();
    kind = r.integer();
    electrical = r.integer();
    orientation = r.integer();
    if (kind == 3 || kind == 4 || kind == 5) {
      chain.reset(new Chain(r));
      nq = chain->nth;
      const int e = kind == 4 ? 2 * nq : 0;
      if (kind == 4) chain->read_flexible(r);
      if (kind == 5) chain->read_surface(r);
      ns = chain->nc + chain->nv + e;
      nd = 2 * chain->nv + e;
      nx = 2 * nq + e;
      tau.resize(nq);
      acc.resize(nq);
      zero.assign(nq, 0.0);
      dsm.resize(nd);
      dxm.resize(nd);
      sp.resize(ns);
      sm.resize(ns);
      chain->friction.read(r, nq);
      return;
    }
    for (int a = 0; a < narms; ++a) {
      start.push_back(nq);
      arms.emplace_back(r);
      nq += arms.back().nv;
    }
    auto vec = [&](VectorXd& v) { v.resize(nq); for (int i = 0; i < nq; ++i) v[i] = r.next(); };
    if (kind == 1) { vec(G); vec(kt); vec(ke); vec(R); vec(L); vec(Br); }
    if (kind == 2) { vec(K); vec(Jr); }
    friction.read(r, nq);
    if (kind == 0) read_contact(r);
    ns = 2 * nq + (kind == 1 && electrical ? nq : 0) + (kind == 2 ? 2 * nq : 0);
    nx = (kind == 1 && !electrical) ? 2 * nq : ns;
    nd = ns;
    tau.resize(nq);
    acc.resize(nq);
  }

  // _contact_config: 0, or 1, per arm (0, or 1, k, b, point, normal, holder, axis, its axis
  // vector, face: 0, or 1, k_rx, k_ry, the moment rows' count, per row: its index, axis), the
  // sensors (count, per sensor: arm, parent joint, placement), their bias (6 per sensor), the
  // task frame (0, or 1 and F)
  void read_contact(Reader& r) {
    contact = r.integer() != 0;
    if (!contact) return;
    planes.resize(arms.size());
    for (auto& pl : planes) {
      pl.on = r.integer() != 0;
      if (!pl.on) continue;
      pl.k = r.next();
      pl.b = r.next();
      pl.point = r.v3();
      pl.normal = r.v3();
      pl.holder = r.integer();
      pl.axis = r.integer();
      pl.e = r.v3();
      pl.wp = r.next();
      pl.wf = r.next();
      pl.curved = r.integer() != 0;
      pl.face = r.integer() != 0;
      if (!pl.face) continue;
      pl.krx = r.next();
      pl.kry = r.next();
      const int nm = r.integer();
      for (int j = 0; j < nm; ++j) {
        Plane::Moment m;
        m.row = r.integer();
        m.e = r.v3();
        m.wp = r.next();
        m.wf = r.next();
        pl.moments.push_back(m);
      }
    }
    const int ns_ = r.integer();
    for (int j = 0; j < ns_; ++j) {
      const int a = r.integer(), parent = r.integer();
      const SE3 P = r.se3();
      Arm& arm = arms[(size_t)a];
      sensors.emplace_back(a, arm.model.addFrame(pinocchio::Frame("mac_sensor", (pinocchio::JointIndex)parent, P,
                                                                   pinocchio::OP_FRAME)));
      arm.data = pinocchio::Data(arm.model);
    }
    nmeas = 6 * ns_;
    const int nt = r.integer();
    for (int j = 0; j < nt; ++j) {
      torque_arms.push_back(r.integer());
      nmeas += arms[(size_t)torque_arms.back()].nv;
    }
    bias.resize(nmeas);
    for (int i = 0; i < nmeas; ++i) bias[i] = r.next();
    const int framed = r.integer();  // task.frame: 0 none, 1 fixed in the world, 2 on the tool
    if (framed != 0) {
      const SE3 F = r.se3();
      on_tool = framed == 2;
      for (auto& arm : arms) {
        arm.framed = true;
        arm.on_tool = on_tool;
        arm.RF = F.rotation();
        arm.oF = F.translation();
      }
    }
    cq.assign((size_t)nq, 0.0);
    cv.assign((size_t)nq, 0.0);
    tips.resize(arms.size());
    forces.resize(arms.size());
    for (size_t a = 0; a < arms.size(); ++a) arms[a].J = pinocchio::Data::Matrix6x::Zero(6, arms[a].nv);
  }

  // ContactPlant._tip: arm a's tip pose, twist and Jacobian (world) at the stacked q, v
  void tip(size_t a, const double* q, const double* v) {
    Arm& arm = arms[a];
    arm.set(q + start[a], v + start[a]);
    pinocchio::forwardKinematics(arm.model, arm.data, arm.pq, arm.qd);
    pinocchio::updateFramePlacements(arm.model, arm.data);
    const SE3 M = arm.world * arm.data.oMf[arm.frame];
    const pinocchio::Motion tw = pinocchio::getFrameVelocity(arm.model, arm.data, arm.frame, pinocchio::LOCAL_WORLD_ALIGNED);
    arm.J.setZero();
    pinocchio::computeFrameJacobian(arm.model, arm.data, arm.pq, arm.frame, pinocchio::LOCAL_WORLD_ALIGNED, arm.J);
    const Matrix3d& Rw = arm.world.rotation();
    Tip& T = tips[a];
    T.p = M.translation();
    T.R = M.rotation();
    T.v = Rw * tw.linear();
    T.w = Rw * tw.angular();
    T.J.resize(6, arm.nv);
    T.J.topRows(3) = Rw * arm.J.topRows(3);
    T.J.bottomRows(3) = Rw * arm.J.bottomRows(3);
  }

  // ContactPlant._plane and contact_force for every plane at (q, v): forces[a] (kept while
  // (q, v) is the last call's: the control, the records and RK4's first stage of a tick share it)
  void contacts(const double* q, const double* v) {
    const size_t bytes = sizeof(double) * (size_t)nq;
    if (cached && std::memcmp(cq.data(), q, bytes) == 0 && std::memcmp(cv.data(), v, bytes) == 0) return;
    std::memcpy(cq.data(), q, bytes);
    std::memcpy(cv.data(), v, bytes);
    cached = true;
    for (size_t a = 0; a < arms.size(); ++a) tip(a, q, v);
    for (size_t a = 0; a < arms.size(); ++a) {
      const Plane& pl = planes[a];
      if (!pl.on) continue;
      Vector3d P = pl.point, n = pl.normal, Pd = Vector3d::Zero(), nd = Vector3d::Zero();
      if (pl.holder >= 0) {
        const Tip& h = tips[(size_t)pl.holder];
        const Vector3d rr = h.R * pl.point, nw = h.R * pl.normal;
        P = h.p + rr;
        n = nw;
        Pd = h.v + h.w.cross(rr);
        nd = h.w.cross(nw);
      }
      const Tip& t = tips[a];
      Force& F = forces[a];
      if (pl.curved) {  // CurvedSurface: d = -Phi / |g|, n = g / |g|, d' = grad d . v (a fixed surface)
        double out[13];
        pl.phi(t.p.data(), out);
        const Vector3d g(out[1], out[2], out[3]);
        const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> H(out + 4);
        const double ng = g.norm();
        n = g / ng;
        const Vector3d grad_d = -n + out[0] * (H * g) / (ng * ng * ng);
        F.d = -out[0] / ng;
        F.dd = grad_d.dot(t.v);
      } else {
        F.d = (P - t.p).dot(n);
        F.dd = (Pd - t.v).dot(n) + (P - t.p).dot(nd);
      }
      const double fn = F.d > 0 ? std::max(0.0, pl.k * F.d + pl.b * F.dd) : 0.0;
      F.f = fn * n;
      F.n = n;
      F.nd = nd;
      if (pl.face) {  // plants.contact.face_moment_and_rate: R m_t(u), u = -R' n, and its rate
        const Vector3d u = -(t.R.transpose() * n);
        const Vector3d ud = t.R.transpose() * t.w.cross(n);
        const Vector3d mt(-pl.krx * u[2] * u[1], pl.kry * u[2] * u[0], (pl.krx - pl.kry) * u[0] * u[1]);
        const Vector3d mtd(-pl.krx * (ud[2] * u[1] + u[2] * ud[1]), pl.kry * (ud[2] * u[0] + u[2] * ud[0]),
                           (pl.krx - pl.kry) * (ud[0] * u[1] + u[0] * ud[1]));
        F.m = t.R * mt;
        F.md = t.w.cross(F.m) + t.R * mtd;
      }
    }
  }

  // the face's moment on arm a while its centre is in the surface (ContactPlant.face_moment)
  Vector3d face_moment(size_t a) const {
    return planes[a].face && forces[a].d > 0 ? forces[a].m : Vector3d::Zero();
  }

  // ContactPlant.acceleration's torques: u + J' f on the touching arms, minus the reactions
  // on the arms holding their planes (at the contact point)
  void contact_torques(const double* q, const double* v, const double* u, double* out) {
    contacts(q, v);
    for (int i = 0; i < nq; ++i) out[i] = u[i];
    for (size_t a = 0; a < arms.size(); ++a) {
      if (!planes[a].on) continue;
      const Vector3d& f = forces[a].f;
      Eigen::Map<VectorXd> ta(out + start[a], arms[a].nv);
      ta += tips[a].J.topRows(3).transpose() * f;
      if (planes[a].face) ta += tips[a].J.bottomRows(3).transpose() * face_moment(a);
      const int h = planes[a].holder;
      if (h >= 0) {
        const Tip& th = tips[(size_t)h];
        Eigen::Map<VectorXd> tb(out + start[(size_t)h], arms[(size_t)h].nv);
        tb -= th.J.topRows(3).transpose() * f + th.J.bottomRows(3).transpose() * (tips[a].p - th.p).cross(f);
      }
    }
  }

  // arm a's contact wrench at its tip origin, world axes (ContactPlant.contact_wrench): [f, m]
  Eigen::Matrix<double, 6, 1> contact_wrench(size_t a) const {
    Eigen::Matrix<double, 6, 1> F = Eigen::Matrix<double, 6, 1>::Zero();
    if (!planes[a].on) return F;
    F.head<3>() = forces[a].f;
    F.tail<3>() = face_moment(a);
    return F;
  }

  // ContactPlant.wrench (+ bias with `with_bias`: ContactPlant.sensor without noise): the
  // sensors' [f, m], then the joint-torque arms' tau_s = J' F (ContactPlant.contact_torque)
  void wrench(const double* s, double* out, bool with_bias) {
    contacts(s, s + nq);
    for (size_t j = 0; j < sensors.size(); ++j) {
      const size_t a = (size_t)sensors[j].first;
      for (int i = 0; i < 6; ++i) out[6 * j + i] = 0.0;
      if (planes[a].on) {
        Arm& arm = arms[a];
        const Vector3d ps = (arm.world * pinocchio::updateFramePlacement(arm.model, arm.data, sensors[j].second)).translation();
        const Vector3d& f = forces[a].f;
        const Vector3d m = (tips[a].p - ps).cross(f) + face_moment(a);
        for (int i = 0; i < 3; ++i) { out[6 * j + i] = f[i]; out[6 * j + 3 + i] = m[i]; }
      }
    }
    int at = 6 * (int)sensors.size();
    for (const int a : torque_arms) {  // J' F into out itself: no temporary each tick
      const Eigen::Index n = tips[(size_t)a].J.cols();
      Eigen::Map<VectorXd>(out + at, n).noalias() = tips[(size_t)a].J.transpose() * contact_wrench((size_t)a);
      at += (int)n;
    }
    if (with_bias)
      for (int i = 0; i < nmeas; ++i) out[i] += bias[i];
  }

  // the joint-torque arms' true contact wrenches (6 each, ContactPlant.extras' contact_wrench)
  void contact_wrenches(const double* s, double* out) {
    contacts(s, s + nq);
    for (size_t j = 0; j < torque_arms.size(); ++j) {
      const Eigen::Matrix<double, 6, 1> F = contact_wrench((size_t)torque_arms[j]);
      for (int i = 0; i < 6; ++i) out[6 * j + i] = F[i];
    }
  }

  void links(const double* q, const double* v, const double* t, double* out) {
    t = friction.apply(t, v);
    for (size_t a = 0; a < arms.size(); ++a) arms[a].accel(q + start[a], v + start[a], t + start[a], out + start[a]);
  }

  // ds/dt (mac.harness.plants: Plant, MotorPlant, FlexiblePlant .derivative)
  void derivative(const double* s, const double* u, double* ds) {
    if (kind == 3 || kind == 4 || kind == 5) {
      const int nc = chain->nc, nv = chain->nv;
      for (int i = 0; i < nv; ++i) ds[i] = s[nc + i];
      if (kind == 3 || kind == 5) { chain->accel(s, s + nc, u, ds + nv); return; }
      const double* spring = chain->springs(s);
      chain->accel(s, s + nc, spring, ds + nv);
      const double* thd = s + nc + nv + nq;
      for (int i = 0; i < nq; ++i) {
        ds[2 * nv + i] = thd[i];
        ds[2 * nv + nq + i] = (u[i] - spring[i]) / chain->Jr[i];
      }
      return;
    }
    const double* q = s;
    const double* qd = s + nq;
    for (int i = 0; i < nq; ++i) ds[i] = qd[i];
    if (kind == 0 && contact) {
      contact_torques(q, qd, u, tau.data());
      links(q, qd, tau.data(), ds + nq);
    } else if (kind == 0) {
      links(q, qd, u, ds + nq);
    } else if (kind == 1) {
      const double* cur = s + 2 * nq;
      for (int i = 0; i < nq; ++i) {
        const double c = electrical ? cur[i] : (u[i] - ke[i] * G[i] * qd[i]) / R[i];
        tau[i] = G[i] * kt[i] * c - Br[i] * qd[i];
      }
      links(q, qd, tau.data(), ds + nq);
      if (electrical)
        for (int i = 0; i < nq; ++i) ds[2 * nq + i] = (u[i] - R[i] * cur[i] - ke[i] * G[i] * qd[i]) / L[i];
    } else {
      const double* th = s + 2 * nq;
      const double* thd = s + 3 * nq;
      for (int i = 0; i < nq; ++i) tau[i] = K[i] * (th[i] - q[i]);
      links(q, qd, tau.data(), ds + nq);
      for (int i = 0; i < nq; ++i) {
        ds[2 * nq + i] = thd[i];
        ds[3 * nq + i] = (u[i] - tau[i]) / Jr[i];
      }
    }
  }

  // s "+" dx (_StatePlant.advance): the chain's configuration by pinocchio::integrate
  void advance(const double* s, const double* dx, double* out) {
    if (!chain) {
      for (int i = 0; i < ns; ++i) out[i] = s[i] + dx[i];
      return;
    }
    const int nc = chain->nc, nv = chain->nv;
    chain->integrate(s, dx, out);
    for (int i = 0; i < nv; ++i) out[nc + i] = s[nc + i] + dx[nv + i];
    for (int i = 0; i < ns - nc - nv; ++i) out[nc + nv + i] = s[nc + nv + i] + dx[2 * nv + i];
  }

  // the joint torques on the links: u (rigid chain) or the springs' (flexible chain)
  const double* link_torque(const double* s, const double* u) { return kind == 4 ? chain->springs(s) : u; }

  // FlexibleClosedChainPlant.internal_output: arm 0's internal wrench in object axes
  int internal_output(const double* s, double* out) {
    const int nc = chain->nc, np = chain->planar ? 3 : 6;
    std::vector<double> lam(chain->nrows());
    chain->internal(s, s + nc, chain->springs(s), lam.data());
    const Matrix3d R = chain->object(s).rotation();
    if (chain->planar) {
      out[0] = R(0, 0) * lam[0] + R(1, 0) * lam[1];
      out[1] = R(0, 1) * lam[0] + R(1, 1) * lam[1];
      out[2] = lam[2];
    } else {
      const Vector3d f = R.transpose() * Vector3d(lam[0], lam[1], lam[2]);
      const Vector3d m = R.transpose() * Vector3d(lam[3], lam[4], lam[5]);
      for (int i = 0; i < 3; ++i) { out[i] = f[i]; out[3 + i] = m[i]; }
    }
    return np;
  }

  // what the controller measures (plant.state)
  void state(const double* s, double* x) {
    if (!chain) {
      for (int i = 0; i < nx; ++i) x[i] = s[i];  // a prefix of s for every free-arm plant
      return;
    }
    for (int i = 0; i < nq; ++i) { x[i] = s[i]; x[nq + i] = s[chain->nc + i]; }
    for (int i = 0; i < nx - 2 * nq; ++i) x[2 * nq + i] = s[chain->nc + chain->nv + i];
  }

  // SurfacePlant's record under the tick's torque u (simulate's constrained rows): y = [r_p,
  // f_n], y' = [r_p', 0]; P = [f_n, r, r']
  int surface_measure(const double* s, const double* u, double* y, double* yd, double* P) {
    chain->accel(s, s + chain->nc, u, dxm.data());
    const int k = chain->nr;
    for (int i = 1; i < k; ++i) { y[i - 1] = chain->r[i]; yd[i - 1] = chain->rdot[i]; }
    y[k - 1] = chain->fn;
    yd[k - 1] = 0.0;
    P[0] = chain->fn;
    for (int i = 0; i < k; ++i) { P[1 + i] = chain->r[i]; P[1 + k + i] = chain->rdot[i]; }
    return k;
  }

  // SurfacePlant.normal_force_state: f_n at s under u
  double normal_force(const double* s, const double* u) {
    chain->accel(s, s + chain->nc, u, dxm.data());
    return chain->fn;
  }

  int measure(const double* s, double* y, double* yd) {
    if (kind == 3) return chain->measure(s, s + chain->nc, y, yd);
    if (kind == 4) {  // FlexibleClosedChainPlant.measure_state: the rate by central differences
      const int n = chain->measure(s, s + chain->nc, y, yd);
      derivative(s, zero.data(), dsm.data());
      const double h = 1e-6;
      for (int i = 0; i < nd; ++i) dxm[i] = h * dsm[i];
      advance(s, dxm.data(), sp.data());
      for (int i = 0; i < nd; ++i) dxm[i] = -h * dsm[i];
      advance(s, dxm.data(), sm.data());
      double a[6], b[6];
      const int k = internal_output(sp.data(), a);
      internal_output(sm.data(), b);
      internal_output(s, y + n);
      for (int i = 0; i < k; ++i) yd[n + i] = (a[i] - b[i]) / (2 * h);
      return n + k;
    }
    int n = 0;
    for (size_t a = 0; a < arms.size(); ++a) n += arms[a].measure(s + start[a], s + nq + start[a], orientation, y + n, yd + n);
    if (contact) {  // ContactPlant.measure: the force rows n_c k d and their rate
      contacts(s, s + nq);
      const int per = n / (int)arms.size();
      for (size_t a = 0; a < arms.size(); ++a) {
        const Plane& pl = planes[a];
        if (!pl.on) continue;
        const Force& F = forces[a];
        const Tip& T = tips[a];
        // a task axis in the world and its rate: constant, or R_tip e turning at w on the tool
        auto axis = [&](const Vector3d& e0, Vector3d& e, Vector3d& ed) {
          if (on_tool) { e = T.R * e0; ed = T.w.cross(e); }
          else { e = e0; ed.setZero(); }
        };
        Vector3d e, ed;
        for (const auto& mr : pl.moments) {  // a moment row: W_p y + W_F e . m of the face, whatever d
          axis(mr.e, e, ed);
          double& yr = y[(int)a * per + mr.row];
          double& ydr = yd[(int)a * per + mr.row];
          yr = mr.wp * yr + mr.wf * e.dot(F.m);
          ydr = mr.wp * ydr + mr.wf * (ed.dot(F.m) + e.dot(F.md));
        }
        if (pl.axis < 0) continue;
        const int c = pl.axis;  // the normal's component along the force axis e (task.frame's)
        if (pl.curved) {  // a curved surface's row: the normal force k d
          y[(int)a * per + c] = pl.k * F.d;
          yd[(int)a * per + c] = pl.k * F.dd;
          continue;
        }
        axis(pl.e, e, ed);
        const double nc = e.dot(F.n), ndc = ed.dot(F.n) + e.dot(F.nd);
        double& yr = y[(int)a * per + c];
        double& ydr = yd[(int)a * per + c];
        yr = pl.wp * yr + pl.wf * nc * pl.k * F.d;  // (000 eq. 21: W_p p_c + W_F F_c)
        ydr = pl.wp * ydr + pl.wf * pl.k * (ndc * F.d + nc * F.dd);
      }
    }
    return n;
  }
};

}  // namespace

extern "C" __attribute__((visibility("default"))) int mac_fastsim_version(void) { return 13; }

// A closed chain's constrained accelerations at one state (the loop's Chain::accel, for the
// tests): cfg a rigid chain's (kind 3), x (nq), v (nv), tau (the arms' nth torques); gen its
// generated step (mac_plantgen's PREFIX_chain) or nullptr (constraintDynamics).  Writes a (nv)
// and Pinocchio's lambda_c (6 per grasp); returns 1 when the generated step solved it, 0
// when constraintDynamics did, or -1 with the message in err.
extern "C" __attribute__((visibility("default"))) int mac_fastsim_chain_accel(
    const double* cfg, long ncfg, void* gen, const double* x, const double* v, const double* tau, double* a,
    double* lambda, char* err, int nerr) {
  try {
    Reader r{cfg, cfg + ncfg};
    Loop loop(r);
    if (loop.kind != 3) throw std::runtime_error("fastsim: mac_fastsim_chain_accel takes a rigid closed chain");
    Chain& ch = *loop.chain;
    ch.generated = (casadi_fn)gen;
    ch.accel(x, v, tau, a);
    for (int i = 0; i < ch.lam_c.size(); ++i) lambda[i] = ch.lam_c[i];
    return ch.solved_generated ? 1 : 0;  // solved_generated implies generated
  } catch (const std::exception& e) {
    std::snprintf(err, (size_t)nerr, "%s", e.what());
    return -1;
  }
}

// One closed-loop run.  cfg: the plant (see Loop); s0 (ns); steps, dt, sub (ticks per
// control period; 0: the controller at every RK4 stage); ref0 ((steps + 1) x nref: at
// k dt), refh, ref1 (steps x nref: at k dt + dt/2 and k dt + dt; read only with sub = 0);
// records (K = #{k < steps: k % sub == 0} + 1): S (K x ns), U (K x nu), Y, YD (K x ny),
// status (K); closed chains also drift (K) and internal (K x ni).  gen: per free arm two
// functions of mac_plantgen, its aba and its tool kinematics (nullptr: Pinocchio's
// templates), then per arm its curved surface's Phi (nullptr: none); nullptr for none; a
// closed chain (kinds 3, 4): gen[0] its generated step (mac_plantgen's PREFIX_chain; nullptr:
// constraintDynamics); the surface chain (kind 5): gen[0] its surface kinematics.
// nmeas: the sensors' values the controller reads (the contact plant's; 0: none); W (K x nw)
// the plant's own records: the contact plant's true wrench and, per joint-torque arm, its
// true contact wrench (nw = nmeas + 6 per such arm), the surface
// plant's [f_n, r, r'] (nw = 1 + 2 k); LS (K x nls) the law's persistent state after each
// recorded tick (the first nls reals of work, as Controller.state reads them).  The readings
// (simulate.measurement, mac.harness.loop.readings; quant nullptr: the exact state): quant
// (nx) each entry's quantizer step (0: none), noise (nnoise x nx, one row per reading, or
// nullptr) added before quantizing, delay the ticks between a reading and its use; the
// sensor values the controller reads (mac.harness.loop.sensor_readings): mnoise (nmnoise x
// their count, or nullptr) added, delayed as the state.  Returns
// 0, or -1 with the message in err.
extern "C" __attribute__((visibility("default"))) int mac_fastsim_run(
    const double* cfg, long ncfg, void* work, void* init_p, void* step_p, int nu, int ny, int nref,
    const double* s0, long steps, double dt, long sub, const double* ref0, const double* refh,
    const double* ref1, double* S, double* U, double* Y, double* YD, int* status, double* drift, double* internal, int ni,
    int nmeas, int nw, double* W, int nls, double* LS, const double* quant, const double* noise, long nnoise,
    const double* mnoise, long nmnoise, int delay, void* const* gen, char* err, int nerr) {
  try {
    Reader r{cfg, cfg + ncfg};
    Loop loop(r);
    const bool on_surface = loop.kind == 5;
    if (on_surface) {
      if (!gen || !gen[0]) throw std::runtime_error("fastsim: the surface's kinematics");
      loop.chain->kin = (surface_fn)gen[0];
      if (nw != 1 + 2 * loop.chain->nr || ny != loop.chain->nr) throw std::runtime_error("fastsim: the surface's records");
    } else if (nw != nmeas + 6 * (int)loop.torque_arms.size()) {
      throw std::runtime_error("fastsim: nw");
    }
    if (gen && loop.chain && !on_surface) loop.chain->generated = (casadi_fn)gen[0];  // its generated step
    if (gen && !on_surface)
      for (size_t a = 0; a < loop.arms.size(); ++a) {
        loop.arms[a].generated = (casadi_fn)gen[2 * a];
        loop.arms[a].generated_tool = (casadi_fn)gen[2 * a + 1];
      }
    for (size_t a = 0; a < loop.planes.size(); ++a) {  // gen: after the arms' pairs, one per arm
      if (!loop.planes[a].on || !loop.planes[a].curved) continue;
      if (!gen || !gen[2 * loop.arms.size() + a]) throw std::runtime_error("fastsim: a curved surface's C");
      loop.planes[a].phi = (curved_fn)gen[2 * loop.arms.size() + a];
    }
    init_fn init = (init_fn)init_p;
    step_x_fn step_x = (step_x_fn)step_p;
    const int ns = loop.ns, nx = loop.nx;
    if (nu != loop.nq) throw std::runtime_error("fastsim: nu != nq");
    const int nd = loop.nd;
    if (loop.chain && ni != loop.chain->nrows()) throw std::runtime_error("fastsim: ni");
    std::vector<double> s(s0, s0 + ns), st(ns), k1(nd), k2(nd), k3(nd), k4(nd), dx(nd), u(nu, 0.0), uc(nu), x(nx);
    if (nmeas != loop.nmeas) throw std::runtime_error("fastsim: nmeas");
    if (delay < 0) throw std::runtime_error("fastsim: delay");
    std::vector<double> meas((size_t)nmeas), past(quant ? (size_t)(delay + 1) * (size_t)nx : 0);
    long nread = 0;
    // mac.harness.loop.readings: x + noise, the quantized entries rounded to the nearest
    // multiple of their step (half to even, as np.round), then the reading `delay` calls
    // back (the first, while fewer are behind it); the same operations, so the same numbers
    auto read = [&](const double* xs) -> const double* {
      if (noise && nread >= nnoise) throw std::runtime_error("fastsim: more readings than noise rows");
      double* slot = past.data() + (size_t)(nread % (delay + 1)) * (size_t)nx;
      for (int i = 0; i < nx; ++i) {
        double v = xs[i];
        if (noise) v = v + noise[(size_t)nread * (size_t)nx + (size_t)i];
        if (quant[i] > 0) v = std::nearbyint(v / quant[i]) * quant[i];
        slot[i] = v;
      }
      const long use = std::max(0L, nread - (long)delay);
      ++nread;
      return past.data() + (size_t)(use % (delay + 1)) * (size_t)nx;
    };
    // mac.harness.loop.sensor_readings: the sensor values + noise, `delay` calls back
    const int nsv = on_surface ? 1 : nmeas;
    std::vector<double> mpast(quant ? (size_t)(delay + 1) * (size_t)std::max(nsv, 1) : 0);
    long nsense = 0;
    auto sense = [&](const double* m) -> const double* {
      if (!quant) return m;
      if (mnoise && nsense >= nmnoise) throw std::runtime_error("fastsim: more sensor readings than noise rows");
      double* slot = mpast.data() + (size_t)(nsense % (delay + 1)) * (size_t)nsv;
      for (int i = 0; i < nsv; ++i) slot[i] = mnoise ? m[i] + mnoise[(size_t)nsense * (size_t)nsv + (size_t)i] : m[i];
      const long use = std::max(0L, nsense - (long)delay);
      ++nsense;
      return mpast.data() + (size_t)(use % (delay + 1)) * (size_t)nsv;
    };
    int last = 0;
    init(work);
    double* law = (double*)work;  // the law's persistent state: the first nls reals of work
    // an object on a surface (simulate's control): meas = [f_n] at the state under the torque
    // that acts (the last call's); the first call's from a call that reads f_nd(0), the law's
    // state kept
    std::vector<double> acting(nu), kept((size_t)nls);
    bool first = true;
    auto control = [&](double t, const double* s_, const double* ref, double* out) {
      loop.state(s_, x.data());
      const double* xr = quant ? read(x.data()) : x.data();
      if (on_surface) {
        if (first) {
          std::copy(law, law + nls, kept.begin());
          const double fd = ref[(ny - 1) * (nref / ny)];  // ref[-1, 0]: f_nd(t)
          step_x(work, t, xr, ref, &fd, acting.data());
          std::copy(kept.begin(), kept.end(), law);
          first = false;
        }
        const double fn = loop.normal_force(s_, acting.data());
        last = step_x(work, t, xr, ref, sense(&fn), out);
        std::copy(out, out + nu, acting.begin());
        return;
      }
      if (nmeas) loop.wrench(s_, meas.data(), true);
      last = step_x(work, t, xr, ref, nmeas ? sense(meas.data()) : nullptr, out);
    };
    long rec = 0;
    auto record = [&](double t, const double* s_, const double* u_) {
      (void)t;
      std::memcpy(S + rec * ns, s_, sizeof(double) * ns);
      std::memcpy(U + rec * nu, u_, sizeof(double) * nu);
      if (on_surface) loop.surface_measure(s_, u_, Y + rec * ny, YD + rec * ny, W + rec * nw);
      else if (loop.measure(s_, Y + rec * ny, YD + rec * ny) != ny) throw std::runtime_error("fastsim: ny");
      status[rec] = last;
      if (nmeas) loop.wrench(s_, W + rec * nw, false);
      if (!loop.torque_arms.empty()) loop.contact_wrenches(s_, W + rec * nw + nmeas);
      if (nls) std::memcpy(LS + rec * nls, law, sizeof(double) * (size_t)nls);
      if (loop.chain) {  // simulate's record order: drift_state, then internal_state
        drift[rec] = loop.chain->drift(s_);
        loop.chain->internal(s_, s_ + loop.chain->nc, loop.link_torque(s_, u_), internal + rec * ni);
      }
      ++rec;
    };
    const bool hold = sub > 0;
    for (long k = 0; k < steps; ++k) {
      const double t = k * dt;
      const bool tick = hold ? (k % sub == 0) : true;
      if (hold && tick) control(t, s.data(), ref0 + k * nref, u.data());
      if (tick) {
        if (hold) record(t, s.data(), u.data());
        else { control(t, s.data(), ref0 + k * nref, uc.data()); record(t, s.data(), uc.data()); }
      }
      const double h = 0.5 * dt;
      auto f = [&](double tt, const double* ss, const double* ref, double* out) {
        if (hold) loop.derivative(ss, u.data(), out);
        else { control(tt, ss, ref, uc.data()); loop.derivative(ss, uc.data(), out); }
      };
      f(t, s.data(), ref0 + k * nref, k1.data());
      for (int i = 0; i < nd; ++i) dx[i] = h * k1[i];
      loop.advance(s.data(), dx.data(), st.data());
      f(t + 0.5 * dt, st.data(), refh + k * nref, k2.data());
      for (int i = 0; i < nd; ++i) dx[i] = h * k2[i];
      loop.advance(s.data(), dx.data(), st.data());
      f(t + 0.5 * dt, st.data(), refh + k * nref, k3.data());
      for (int i = 0; i < nd; ++i) dx[i] = dt * k3[i];
      loop.advance(s.data(), dx.data(), st.data());
      f(t + dt, st.data(), ref1 + k * nref, k4.data());
      const double w = dt / 6;
      for (int i = 0; i < nd; ++i) dx[i] = w * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
      loop.advance(s.data(), dx.data(), st.data());
      s.swap(st);
    }
    if (hold) record(steps * dt, s.data(), u.data());
    else { control(steps * dt, s.data(), ref0 + steps * nref, uc.data()); record(steps * dt, s.data(), uc.data()); }
    return 0;
  } catch (const std::exception& e) {
    std::snprintf(err, (size_t)nerr, "%s", e.what());
    return -1;
  }
}
