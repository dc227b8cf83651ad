// mobman's compiled kernels: the reduced dynamics of a differential-drive mobile manipulator
// integrated by classical RK4 (one call per control period), and the whole-body control law
// (output kinematics, damped least-norm decoupling solve, linearizing torque; one call per period).
//
// The Python side (mobman/backends/native/model.py) rebuilds the robot's Pinocchio model here joint by
// joint from the arrays of its Python model, then checks M(q) and h(q, v) of this copy against
// Pinocchio's Python bindings before it is used.  The maths is that of mobman/sim/integrators.py,
// mobman/core/dynamics.py, mobman/core/outputs.py, mobman/control/linearizing.py and mobman/control/whole_body.py:
//
//   x = (coords, nu),  q = q(coords),  v = S nu                           (seed eq. 14)
//   coords' = T(phi) v        (root's platform-frame velocity turned into world rates)
//   nu'     = H^-1 (tau - S^T h(q, v)),   H = S^T M(q) S                  (seed eq. 15-16)
//   outputs: y, y' = J v, J, Phi = J S, Phidot nu = classical acceleration at a = 0
//   torque:  tau = S^T rnea(q, S nu, S u) = H u + S^T h                   (seed eq. 18)
//
// with S constant in Pinocchio's coordinates (Sdot nu = 0, see mobman/core/constraints.py) and the
// torque held over an RK4 step.  Only header-only Pinocchio templates are used: nothing links
// against Pinocchio's shared libraries, so the result does not depend on their ABI.
//
// Python interface (pybind11, module _kernels; the compiler checks every argument type):
//   Robot(...)              build the model from the arrays of the Python model (ValueError if refused)
//   Robot.terms             M(q) (nv x nv) and h(q, v) (nv), for the cross-check
//   Robot.integrate         substeps RK4 steps of dt/substeps and a StepStatus
//   Robot.configuration     q of the minimal coordinates
//   Robot.set_points        the output points (parent joint, placement, 2 or 3 rows each)
//   Robot.outputs           y, y', J, Phi and Phidot nu of the points at (q, v)
//   Robot.reduced_rnea      tau = S^T rnea(q, v, S u)
//   Robot.decoupling        u = Phi^+ w, the damped weighted least-norm solve of mobman/control/linearizing.py
//   Robot.set_whole_body_law, Robot.whole_body   the whole-body law of mobman/control/whole_body.py in one call
//   Detour                  the obstacles Pr's target is moved round (C2-C3 of mobman/control/clearance.py):
//                           Robot.whole_body(..., detour) is then the law on the moved target
//   Robot.reduced_inertia   H = S^T M(q) S
//   LimitedQp               LimitedInput.apply of mobman/control/constrained.py around its QP solve (DAQP)
//   JOINT_CODES, AXIS_JOINT_CODES, StepStatus, SolveStatus   the constants the Python side needs
// Arrays go in as numpy arrays (converted to contiguous float64/int32 if they are not, sizes checked here) and
// come out as new numpy arrays written in place by the kernels.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

namespace {

using pinocchio::Data;
using pinocchio::Inertia;
using pinocchio::Model;
using pinocchio::SE3;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

namespace py = pybind11;

// Joint type codes; the Python side gets them by Pinocchio class name (JOINT_CODES, built below).
enum JointCode {
  PLANAR = 0,
  RX = 1, RY = 2, RZ = 3,
  RUBX = 4, RUBY = 5, RUBZ = 6,
  PX = 7, PY = 8, PZ = 9,
  R_UNALIGNED = 10, RUB_UNALIGNED = 11, P_UNALIGNED = 12,
};

pinocchio::JointModel make_joint(int code, const double* axis) {
  const Eigen::Vector3d a(axis[0], axis[1], axis[2]);
  switch (code) {
    case PLANAR: return pinocchio::JointModelPlanar();
    case RX: return pinocchio::JointModelRX();
    case RY: return pinocchio::JointModelRY();
    case RZ: return pinocchio::JointModelRZ();
    case RUBX: return pinocchio::JointModelRUBX();
    case RUBY: return pinocchio::JointModelRUBY();
    case RUBZ: return pinocchio::JointModelRUBZ();
    case PX: return pinocchio::JointModelPX();
    case PY: return pinocchio::JointModelPY();
    case PZ: return pinocchio::JointModelPZ();
    case R_UNALIGNED: return pinocchio::JointModelRevoluteUnaligned(a);
    case RUB_UNALIGNED: return pinocchio::JointModelRevoluteUnboundedUnaligned(a);
    case P_UNALIGNED: return pinocchio::JointModelPrismaticUnaligned(a);
    default: throw std::invalid_argument("unknown joint code " + std::to_string(code));
  }
}

// DecouplingSolver.__call__ of mobman/control/linearizing.py for one right-hand side: with G = Phi W^-1 Phi^T =
// Q diag(g) Q^T and sigma^2 the smallest eigenvalue of Phi Phi^T,
//   u = W^-1 Phi^T Q diag(1 / (g + lambda^2)) Q^T w,  lambda^2 = eps^2 (1 - (sigma / eps)^2) if sigma < eps
// and LU for a square Phi (W = I) that needs no damping.  weight_inv may be NULL (W = I).
// Returns a SolveStatus (LAW_NOT_SET is whole_body's).
enum SolveStatus { SOLVE_OK = 0, NOT_FINITE = 1, SINGULAR = 2, EIGEN_FAILED = 3, LU_SINGULAR = 4, LAW_NOT_SET = 5 };

int decouple(const Eigen::Ref<const RowMatrixXd>& phi, const Eigen::Ref<const VectorXd>& w, const double* weight_inv,
             double eps, Eigen::Ref<VectorXd> u, double& sigma, bool& damped) {
  const Eigen::Index m = phi.rows(), n = phi.cols();
  if (!phi.allFinite()) return NOT_FINITE;  // as LAPACK in Python: a non-finite w passes through to u
  const MatrixXd pw = weight_inv ? MatrixXd(phi * Eigen::Map<const RowMatrixXd>(weight_inv, n, n)) : MatrixXd(phi);
  const MatrixXd g = pw * phi.transpose();
  const bool square = m == n && weight_inv == nullptr;
  Eigen::SelfAdjointEigenSolver<MatrixXd> eig(g, square ? Eigen::EigenvaluesOnly : Eigen::ComputeEigenvectors);
  if (eig.info() != Eigen::Success) return EIGEN_FAILED;
  double sigma2 = eig.eigenvalues()[0];
  if (weight_inv) {
    Eigen::SelfAdjointEigenSolver<MatrixXd> plain(MatrixXd(phi * phi.transpose()), Eigen::EigenvaluesOnly);
    if (plain.info() != Eigen::Success) return EIGEN_FAILED;
    sigma2 = plain.eigenvalues()[0];
  }
  sigma = std::sqrt(std::max(sigma2, 0.0));
  if (sigma == 0.0 && eps == 0.0) return SINGULAR;
  damped = sigma < eps;
  if (square && !damped) {
    Eigen::PartialPivLU<MatrixXd> lu(phi);
    if (!(std::abs(lu.determinant()) > 0.0)) return LU_SINGULAR;
    u = lu.solve(w);
    return SOLVE_OK;
  }
  Eigen::SelfAdjointEigenSolver<MatrixXd> vec(square ? Eigen::SelfAdjointEigenSolver<MatrixXd>(g) : eig);
  VectorXd evals = vec.eigenvalues();
  if (damped) evals.array() += eps * eps * (1.0 - (sigma / eps) * (sigma / eps));
  const VectorXd z = (vec.eigenvectors().transpose() * w).cwiseQuotient(evals);
  u.noalias() = pw.transpose() * (vec.eigenvectors() * z);
  return SOLVE_OK;
}

struct Point {
  pinocchio::JointIndex joint;
  SE3 placement;  // in the parent joint's frame
  int dims;       // rows kept: x, y (and z)
};

// The whole-body law of mobman/control/whole_body.py (compensation "full"); points = [end effector, Pr].
struct WholeBodyLaw {
  bool set = false;
  int dims = 0;                    // end-effector rows (2 or 3); Pr adds 2
  MatrixXd kp, kd;                 // blockdiag(K_e, K_r), (dims + 2) square
  double posture_kp = 0.0, posture_kd = 0.0;
  VectorXd preferred;              // the arm posture held in the null space
  std::vector<int> arm_coords;     // coords entries of the arm joints
  std::vector<double> weight_inv;  // W^-1 row-major, empty for W = I
  double eps = 0.0;                // damping threshold
  bool redundant = false;
  double pr_feedforward = 1.0;     // share of a_e's (x, y) in Pr's commanded acceleration (1 seed, 0 arm leads)
};

// An obstacle's floor shape for Pr's detour: a disc (centre, radius) or a rectangle (centre, half sizes, yaw).
struct FloorObstacle {
  bool disc = true;
  double cx = 0.0, cy = 0.0, radius = 0.0, hx = 0.0, hy = 0.0, cos_yaw = 1.0, sin_yaw = 0.0;
};

// _nearest_on_floor_shape of mobman/control/clearance.py: the signed distance D from (x, y) to the shape, the unit
// vector e from the shape to the point and the radius of curvature rho of the shape's level set through the point
// (infinite where it is flat).
void nearest_on_floor(const FloorObstacle& o, double x, double y, double& dist, double& ex, double& ey,
                      double& rho) {
  const double rx = x - o.cx, ry = y - o.cy;
  if (o.disc) {
    rho = std::hypot(rx, ry);
    if (rho == 0.0) {
      dist = -o.radius, ex = 1.0, ey = 0.0;
      return;
    }
    dist = rho - o.radius, ex = rx / rho, ey = ry / rho;
    return;
  }
  const double c = o.cos_yaw, s = o.sin_yaw;
  const double lx = c * rx + s * ry, ly = c * ry - s * rx;  // in the rectangle's axes
  const double ox = std::max(std::abs(lx) - o.hx, 0.0), oy = std::max(std::abs(ly) - o.hy, 0.0);
  double lex, ley;
  const double inf = std::numeric_limits<double>::infinity();
  if (ox > 0.0 || oy > 0.0) {
    const double gx = std::copysign(ox, lx), gy = std::copysign(oy, ly);
    dist = std::hypot(gx, gy);
    lex = gx / dist, ley = gy / dist;
    rho = ox > 0.0 && oy > 0.0 ? dist : inf;  // a corner, or a face
  } else if (o.hx - std::abs(lx) <= o.hy - std::abs(ly)) {  // inside: out through the nearest face
    dist = -(o.hx - std::abs(lx)), lex = std::copysign(1.0, lx), ley = 0.0, rho = inf;
  } else {
    dist = -(o.hy - std::abs(ly)), lex = 0.0, ley = std::copysign(1.0, ly), rho = inf;
  }
  ex = c * lex - s * ley, ey = s * lex + c * ley;  // back in W
}

// pr_detour of mobman/control/clearance.py (C3): delta and its rate for Pr's target at (x, y) moving at (vx, vy),
// summed over the obstacles closer than R.
// The obstacles of Pr's detour and R of (C2) [m].
struct Detour {
  std::vector<FloorObstacle> obstacles;
  double radius = 0.0;
};

void pr_detour(const Detour& detour, double x, double y, double vx, double vy, double* delta, double* rate) {
  double dx = 0.0, dy = 0.0, rx = 0.0, ry = 0.0;
  const double radius = detour.radius;
  for (const FloorObstacle& o : detour.obstacles) {
    double d, ex, ey, rho = 0.0;
    nearest_on_floor(o, x, y, d, ex, ey, rho);
    if (d >= radius) continue;
    const double push = radius - d, along = ex * vx + ey * vy;
    dx += push * ex, dy += push * ey;
    rx -= along * ex, ry -= along * ey;
    if (0.0 < rho && rho < std::numeric_limits<double>::infinity())
      rx += push * (vx - along * ex) / rho, ry += push * (vy - along * ey) / rho;
  }
  delta[0] = dx, delta[1] = dy, rate[0] = rx, rate[1] = ry;
}

// Results of Robot::integrate and of the Python method Robot.integrate (UNBOUNDED is the latter's).
enum StepStatus { STEP_OK = 0, NOT_SPD = 1, UNBOUNDED = 2 };

struct Robot {
  Model model;
  Data data;
  int nv = 0, nq = 0, n_nu = 0;
  MatrixXd S, St;                 // (nv, n_nu) and its transpose
  std::vector<int> angle_v;       // coords entries that enter q as (cos, sin)
  std::vector<int> q_from;        // q[i] = [coords, cos(angles), sin(angles)][q_from[i]]
  // work arrays, allocated once
  VectorXd buf, q, v, h, rhs, nudot, x1, k1, k2, k3, k4;
  MatrixXd M, MS, H;
  Eigen::LLT<MatrixXd> llt;
  // output points and their work arrays
  std::vector<Point> points;
  int n_out = 0;
  pinocchio::Data::Matrix6x frame_jac;
  MatrixXd out_jac;
  VectorXd zero_v, a;
  // the whole-body law and its work arrays
  WholeBodyLaw law;
  VectorXd law_v, err, err_rate, w, u0;

  Robot(Model m, const double* s_rowmajor, int n_nu_, const int* angle_v_, int n_angles, const int* q_from_)
      : model(std::move(m)), data(model), nv(model.nv), nq(model.nq), n_nu(n_nu_),
        angle_v(angle_v_, angle_v_ + n_angles), q_from(q_from_, q_from_ + model.nq) {
    S = Eigen::Map<const RowMatrixXd>(s_rowmajor, nv, n_nu);
    St = S.transpose();
    buf.resize(nv + 2 * n_angles);
    q.resize(nq);
    v.resize(nv);
    h.resize(nv);
    rhs.resize(n_nu);
    nudot.resize(n_nu);
    for (VectorXd* w : {&x1, &k1, &k2, &k3, &k4}) w->resize(nv + n_nu);
    M.resize(nv, nv);
    MS.resize(nv, n_nu);
    H.resize(n_nu, n_nu);
    llt = Eigen::LLT<MatrixXd>(n_nu);
    frame_jac = pinocchio::Data::Matrix6x::Zero(6, nv);
    zero_v = VectorXd::Zero(nv);
    a.resize(nv);
  }

  // y (n_out), y' = J v, J (n_out x nv), Phi = J S (n_out x n_nu), Phidot nu = classical acceleration
  void outputs(const double* q_in, const double* v_in, double* y, double* yd, double* jac, double* phi, double* acc) {
    q = Eigen::Map<const VectorXd>(q_in, nq);
    v = Eigen::Map<const VectorXd>(v_in, nv);
    pinocchio::forwardKinematics(model, data, q, v, zero_v);
    pinocchio::computeJointJacobians(model, data);  // reuses the placements just computed
    int row = 0;
    for (const Point& p : points) {
      const SE3 world = data.oMi[p.joint] * p.placement;
      frame_jac.setZero();
      pinocchio::getFrameJacobian(model, data, p.joint, p.placement, pinocchio::LOCAL_WORLD_ALIGNED, frame_jac);
      const auto classical = pinocchio::getFrameClassicalAcceleration(model, data, p.joint, p.placement,
                                                                        pinocchio::LOCAL_WORLD_ALIGNED);
      for (int k = 0; k < p.dims; ++k) {
        y[row + k] = world.translation()[k];
        acc[row + k] = classical.linear()[k];
        out_jac.row(row + k) = frame_jac.row(k);
      }
      row += p.dims;
    }
    Eigen::Map<RowMatrixXd>(jac, n_out, nv) = out_jac;
    Eigen::Map<VectorXd>(yd, n_out).noalias() = out_jac * v;
    Eigen::Map<RowMatrixXd>(phi, n_out, n_nu).noalias() = out_jac * S;
  }

  // WholeBodyController.compute: outputs, commanded output acceleration (eq. 23 with Pr tracking the end
  // effector), null-space posture term, decoupling solve, tau = S^T rnea(q, v, S u).  With a ``detour``, Pr's
  // target is moved round its obstacles first (C3: Pr's commanded acceleration gains Kp_r delta + Kd_r delta';
  // v_cmd is reported without it) and |delta| goes to ``moved``.  Returns decouple()'s status.
  int whole_body(const double* q_in, const double* nu_in, const double* coords, const double* pos, const double* vel,
                 const double* accel, double* tau, double* u_out, double* vcmd_out, double* y, double* yd, double* jac,
                 double* phi, double* acc, double* sigma, int* damped_out, const Detour* detour, double* moved) {
    const int d = law.dims, m = n_out, n_arm = n_nu - 2;
    Eigen::Map<const VectorXd> nu(nu_in, n_nu);
    law_v.noalias() = S * nu;
    outputs(q_in, law_v.data(), y, yd, jac, phi, acc);
    Eigen::Map<const VectorXd> Y(y, m), Yd(yd, m), Acc(acc, m);
    Eigen::Map<const RowMatrixXd> Phi(phi, m, n_nu);
    Eigen::Map<VectorXd> v_cmd(vcmd_out, m), u(u_out, n_nu);
    for (int i = 0; i < d; ++i) {
      err[i] = pos[i] - Y[i];
      err_rate[i] = vel[i] - Yd[i];
    }
    for (int j = 0; j < 2; ++j) {  // Pr's target is the end effector's (x, y)
      err[d + j] = Y[j] - Y[d + j];
      err_rate[d + j] = Yd[j] - Yd[d + j];
    }
    v_cmd.noalias() = law.kd * err_rate;
    v_cmd.noalias() += law.kp * err;
    for (int i = 0; i < d; ++i) v_cmd[i] += accel[i];
    for (int j = 0; j < 2; ++j) v_cmd[d + j] += law.pr_feedforward * v_cmd[j];
    w = v_cmd - Acc;
    *moved = 0.0;
    if (detour) {
      double delta[2], rate[2];
      pr_detour(*detour, Y[0], Y[1], Yd[0], Yd[1], delta, rate);
      *moved = std::hypot(delta[0], delta[1]);
      if (*moved > 0.0) {
        const Eigen::Map<const Eigen::Vector2d> dv(delta), rv(rate);
        w.segment<2>(d).noalias() += law.kp.block(d, d, 2, 2) * dv;
        w.segment<2>(d).noalias() += law.kd.block(d, d, 2, 2) * rv;
      }
    }
    if (law.redundant) {  // u = Phi^# (w - Phi u0) + u0, u0 zero on the wheels
      for (int k = 0; k < n_arm; ++k)
        u0[k] = law.posture_kp * (law.preferred[k] - coords[law.arm_coords[k]]) - law.posture_kd * nu[2 + k];
      w.noalias() -= Phi.rightCols(n_arm) * u0;
    }
    bool damped = false;
    const int status =
        decouple(Phi, w, law.weight_inv.empty() ? nullptr : law.weight_inv.data(), law.eps, u, *sigma, damped);
    *damped_out = damped ? 1 : 0;
    if (status != SOLVE_OK) return status;
    if (law.redundant) u.tail(n_arm) += u0;
    reduced_rnea(q_in, law_v.data(), u_out, tau);
    return SOLVE_OK;
  }

  void reduced_rnea(const double* q_in, const double* v_in, const double* u_in, double* tau_out) {
    q = Eigen::Map<const VectorXd>(q_in, nq);
    v = Eigen::Map<const VectorXd>(v_in, nv);
    a.noalias() = S * Eigen::Map<const VectorXd>(u_in, n_nu);
    pinocchio::rnea(model, data, q, v, a);
    Eigen::Map<VectorXd>(tau_out, n_nu).noalias() = St * data.tau;
  }

  // H = S^T M(q) S (seed eq. 15)
  void reduced_inertia(const double* q_in, double* out) {
    q = Eigen::Map<const VectorXd>(q_in, nq);
    pinocchio::crba(model, data, q);
    data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
    MS.noalias() = data.M * S;
    Eigen::Map<RowMatrixXd>(out, n_nu, n_nu).noalias() = St * MS;
  }

  void configuration(const double* coords) {
    const int na = static_cast<int>(angle_v.size());
    for (int i = 0; i < nv; ++i) buf[i] = coords[i];
    for (int k = 0; k < na; ++k) {
      const double a = coords[angle_v[k]];
      buf[nv + k] = std::cos(a);
      buf[nv + na + k] = std::sin(a);
    }
    for (int i = 0; i < nq; ++i) q[i] = buf[q_from[i]];
  }

  void mass_matrix_and_bias() {
    pinocchio::crba(model, data, q);
    data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
    M = data.M;
    h = pinocchio::nonLinearEffects(model, data, q, v);
  }

  // rate of the stacked state x = (coords, nu) for held torques tau; false if H is not SPD
  bool rate(const VectorXd& x, const Eigen::Map<const VectorXd>& tau, VectorXd& out) {
    configuration(x.data());
    v.noalias() = S * x.tail(n_nu);
    mass_matrix_and_bias();
    MS.noalias() = M * S;
    H.noalias() = St * MS;
    rhs = tau;
    rhs.noalias() -= St * h;
    llt.compute(H);
    if (llt.info() != Eigen::Success) return false;
    nudot = llt.solve(rhs);
    const double c = std::cos(x[2]), s = std::sin(x[2]);
    out.head(nv) = v;
    out[0] = c * v[0] - s * v[1];
    out[1] = s * v[0] + c * v[1];
    out.tail(n_nu) = nudot;
    return true;
  }

  int integrate(double* x_io, const double* tau_in, double dt, int substeps) {
    Eigen::Map<VectorXd> x(x_io, nv + n_nu);
    Eigen::Map<const VectorXd> tau(tau_in, n_nu);
    const double h_step = dt / substeps, half = 0.5 * h_step;
    VectorXd x0 = x;
    for (int step = 0; step < substeps; ++step) {
      if (!rate(x0, tau, k1)) return NOT_SPD;
      x1 = x0 + half * k1;
      if (!rate(x1, tau, k2)) return NOT_SPD;
      x1 = x0 + half * k2;
      if (!rate(x1, tau, k3)) return NOT_SPD;
      x1 = x0 + h_step * k3;
      if (!rate(x1, tau, k4)) return NOT_SPD;
      x0 += (h_step / 6.0) * (k1 + 2.0 * (k2 + k3) + k4);
    }
    x = x0;
    return STEP_OK;
  }
};

// LimitedInput.apply of mobman/control/constrained.py around its QP solve (which stays with DAQP in Python): the
// bounds of the effort, rate, position and platform rows at the state, whether u* meets them and the clearance
// rows (within the tolerance), the QP's Hessian, rows and bounds when it does not, and u, tau, the tasks' relaxation,
// the largest soft violation and the binding clearance rows from the QP's delta = u - u*.  Row order, bounds and
// tolerance tests are those of the Python class.
struct LimitedQp {
  int n = 0, nv = 0, dims = 0;
  std::vector<int> effort_rows, rate_rows, upper_rows, lower_rows, upper_coords, lower_coords;
  VectorXd effort, rate, upper, lower;                  // [N m or N], [rad/s or m/s], [rad or m]
  double horizon = 1.0, k2 = 0.0, two_k = 0.0, tolerance = 1e-9;
  RowMatrixXd platform;                                 // (np, n) rows on u
  VectorXd platform_rate, platform_hi_at_rest;          // per platform row
  VectorXd task_weights;                                // 2 W per output row
  double input_term = 0.0;                              // 2 W_u
  // work arrays and the state of the last call
  int ne = 0, ns = 0, n_extra = 0;
  VectorXd lo, hi, values, u_star, tau_star, extra_now, extra_lower;
  RowMatrixXd extra_matrix, phi, H, a;
  VectorXd qp_lower, qp_upper;

  int n_platform() const { return static_cast<int>(platform.rows()); }

  // lo, hi and values of [effort rows; rate; upper; lower; platform] at (nu, coords) for (u*, tau*)
  void fill(const double* nu, const double* coords) {
    int k = 0;
    for (int i = 0; i < ne; ++i, ++k) lo[k] = -effort[i], hi[k] = effort[i], values[k] = tau_star[effort_rows[i]];
    for (size_t i = 0; i < rate_rows.size(); ++i, ++k) {
      const double now = nu[rate_rows[i]];
      lo[k] = (-rate[i] - now) / horizon, hi[k] = (rate[i] - now) / horizon, values[k] = u_star[rate_rows[i]];
    }
    const double inf = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < upper_rows.size(); ++i, ++k)
      lo[k] = -inf, hi[k] = (upper[i] - coords[upper_coords[i]]) * k2 - two_k * nu[upper_rows[i]],
      values[k] = u_star[upper_rows[i]];
    for (size_t i = 0; i < lower_rows.size(); ++i, ++k)
      lo[k] = (lower[i] - coords[lower_coords[i]]) * k2 - two_k * nu[lower_rows[i]], hi[k] = inf,
      values[k] = u_star[lower_rows[i]];
    const Eigen::Map<const VectorXd> nu_map(nu, n);
    for (int i = 0; i < n_platform(); ++i, ++k) {
      const double now = platform.row(i).dot(nu_map) * platform_rate[i];
      lo[k] = -platform_hi_at_rest[i] - now, hi[k] = platform_hi_at_rest[i] - now;
      values[k] = platform.row(i).dot(u_star);
    }
  }

  bool within() const {
    for (int k = 0; k < ne + ns; ++k) {
      const double v = values[k];
      if (v >= lo[k] && v <= hi[k]) continue;
      if (!(v <= hi[k] + tolerance * std::max(1.0, std::abs(hi[k])))) return false;
      if (!(v >= lo[k] - tolerance * std::max(1.0, std::abs(lo[k])))) return false;
    }
    for (int k = 0; k < n_extra; ++k)
      if (!(extra_now[k] >= extra_lower[k] - tolerance * std::max(1.0, std::abs(extra_lower[k])))) return false;
    return true;
  }

  // whether u* meets every row; keeps the state for assemble and finish
  bool free(const double* u, const double* tau, const double* nu, const double* coords, const double* em,
            const double* el, int m_extra) {
    u_star = Eigen::Map<const VectorXd>(u, n);
    tau_star = Eigen::Map<const VectorXd>(tau, n);
    n_extra = m_extra;
    extra_matrix = Eigen::Map<const RowMatrixXd>(em, m_extra, n);
    extra_lower = Eigen::Map<const VectorXd>(el, m_extra);
    extra_now.noalias() = extra_matrix * u_star;
    fill(nu, coords);
    return within();
  }

  // the QP in delta = u - u*: Hessian Phi^T (2 W) Phi + 2 W_u I and rows [H effort rows; soft rows; clearance rows]
  // with their bounds (DAQP's +-1e30 for an absent side)
  void assemble(const double* h_in, const double* phi_in, int m) {
    H = Eigen::Map<const RowMatrixXd>(h_in, n, n);
    phi = Eigen::Map<const RowMatrixXd>(phi_in, m, n);
    const int rows = ne + ns + n_extra;
    a.setZero(rows, n);
    qp_lower.resize(rows);
    qp_upper.resize(rows);
    auto finite = [](double b) { return std::min(std::max(b, -1e30), 1e30); };
    for (int i = 0; i < ne; ++i) {
      a.row(i) = H.row(effort_rows[i]);
      qp_lower[i] = -effort[i] - tau_star[effort_rows[i]], qp_upper[i] = effort[i] - tau_star[effort_rows[i]];
    }
    int k = ne;
    for (int r : rate_rows) a(k++, r) = 1.0;
    for (int r : upper_rows) a(k++, r) = 1.0;
    for (int r : lower_rows) a(k++, r) = 1.0;
    for (int i = 0; i < n_platform(); ++i) a.row(k++) = platform.row(i);
    for (int i = ne; i < ne + ns; ++i)
      qp_lower[i] = finite(lo[i] - values[i]), qp_upper[i] = finite(hi[i] - values[i]);
    for (int i = 0; i < n_extra; ++i) {
      a.row(ne + ns + i) = extra_matrix.row(i);
      qp_lower[ne + ns + i] = finite(extra_lower[i] - extra_now[i]), qp_upper[ne + ns + i] = 1e30;
    }
  }

  // u = u* + delta, tau = H u + (tau* - H u*) (effort rows clipped to their limits), |Phi_e delta|, |Phi_r delta|,
  // the largest violation of a soft or clearance row and how many clearance rows bind
  void finish(const double* x_in, double* u, double* tau, double* e, double* r, double* violation, int* binding) {
    const Eigen::Map<const VectorXd> x(x_in, n);
    Eigen::Map<VectorXd> u_out(u, n), tau_out(tau, n);
    const VectorXd bias = tau_star - H * u_star;
    u_out = u_star + x;
    tau_out.noalias() = H * u_out;
    tau_out += bias;
    for (int i = 0; i < ne; ++i) {
      double& t = tau_out[effort_rows[i]];
      t = std::min(std::max(t, -effort[i]), effort[i]);
    }
    *e = (phi.topRows(dims) * x).norm();
    *r = (phi.bottomRows(phi.rows() - dims) * x).norm();
    const int rows = ne + ns + n_extra;
    double worst = 0.0;
    int count = 0;
    for (int i = ne; i < rows; ++i) {
      const double value = a.row(i).dot(x);
      worst = std::max(worst, std::max(value - qp_upper[i], qp_lower[i] - value));
      if (i >= ne + ns && value - qp_lower[i] <= tolerance * std::max(1.0, std::abs(qp_lower[i]))) ++count;
    }
    *violation = worst;
    *binding = count;
  }
};

// largest |x_i| <= bound, false for NaN too
bool within(const double* x, int n, double bound) {
  for (int i = 0; i < n; ++i)
    if (!(std::abs(x[i]) <= bound)) return false;
  return true;
}

// ---------------------------------------------------------------------------------------- Python interface
// Inputs: numpy arrays, converted by pybind11 to C-contiguous float64 (int32) when they are not already (no copy
// when they are); their sizes are checked here (std::invalid_argument, a ValueError in Python).  Outputs: new
// numpy arrays the kernels write into.

using InArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using IntArray = py::array_t<int, py::array::c_style | py::array::forcecast>;
using OutArray = py::array_t<double>;

std::string shape_of(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t k = 0; k < a.ndim(); ++k) s += (k ? ", " : "") + std::to_string(a.shape(k));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// a vector input of n entries (any shape with n entries, as numpy's assignment to a flat buffer accepted)
template <class T>
const T* entries(const py::array_t<T, py::array::c_style | py::array::forcecast>& a, py::ssize_t n, const char* name) {
  if (a.size() != n)
    throw std::invalid_argument(std::string(name) + " must have " + std::to_string(n) + " entries, got shape " +
                                shape_of(a));
  return a.data();
}

const double* matrix(const InArray& a, py::ssize_t rows, py::ssize_t cols, const char* name) {
  if (a.ndim() != 2 || a.shape(0) != rows || a.shape(1) != cols)
    throw std::invalid_argument(std::string(name) + " must have shape (" + std::to_string(rows) + ", " +
                                std::to_string(cols) + "), got " + shape_of(a));
  return a.data();
}

OutArray vector_out(py::ssize_t n) { return OutArray(n); }
OutArray matrix_out(py::ssize_t rows, py::ssize_t cols) { return OutArray({rows, cols}); }

SE3 placement_at(const double* hom16) {
  Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> hom(hom16);
  return SE3(Eigen::Matrix3d(hom.topLeftCorner<3, 3>()), Eigen::Vector3d(hom.topRightCorner<3, 1>()));
}

// The robot's model from the arrays of its Python model.  njoints = codes.size() counts the universe (joint 0 is
// skipped).  Per joint j >= 1: codes[j] (JointCode), parents[j], placements[j] (4x4 homogeneous), inertias[j] =
// (mass, com xyz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz about the com), axes[j] (unaligned joints only).  S is (nv, n_nu);
// q[i] = [coords, cos(coords[angle_v]), sin(coords[angle_v])][q_from[i]].
std::unique_ptr<Robot> make_robot(const IntArray& codes, const IntArray& parents, const InArray& placements,
                                  const InArray& inertias, const InArray& axes, const InArray& gravity,
                                  const InArray& armature, const InArray& s_matrix, const IntArray& angle_v,
                                  const IntArray& q_from, int nq_expected, int nv_expected) {
  try {
    const py::ssize_t njoints = codes.size();
    const int* code = codes.data();
    const int* parent = entries(parents, njoints, "parents");
    const double* hom = entries(placements, 16 * njoints, "placements");
    const double* inertia = entries(inertias, 10 * njoints, "inertias");
    const double* axis = entries(axes, 3 * njoints, "axes");
    Model model;
    for (py::ssize_t j = 1; j < njoints; ++j) {
      if (parent[j] < 0 || parent[j] >= j)
        throw std::invalid_argument("joint " + std::to_string(j) + " has parent " + std::to_string(parent[j]));
      const auto id = model.addJoint(static_cast<pinocchio::JointIndex>(parent[j]), make_joint(code[j], axis + 3 * j),
                                     placement_at(hom + 16 * j), "joint_" + std::to_string(j));
      const double* in = inertia + 10 * j;
      const pinocchio::Symmetric3 rot(in[4], in[5], in[6], in[7], in[8], in[9]);
      model.inertias[id] = Inertia(in[0], Eigen::Vector3d(in[1], in[2], in[3]), rot);
    }
    if (model.nv != nv_expected || model.nq != nq_expected)
      throw std::invalid_argument("rebuilt model has nq=" + std::to_string(model.nq) + ", nv=" +
                                  std::to_string(model.nv) + ", expected nq=" + std::to_string(nq_expected) +
                                  ", nv=" + std::to_string(nv_expected));
    const double* g = entries(gravity, 3, "gravity");
    model.gravity.linear(Eigen::Vector3d(g[0], g[1], g[2]));
    model.armature = Eigen::Map<const VectorXd>(entries(armature, model.nv, "armature"), model.nv);
    if (s_matrix.ndim() != 2) throw std::invalid_argument("S must be 2-D, got shape " + shape_of(s_matrix));
    const int n_nu = static_cast<int>(s_matrix.shape(1));
    const double* s = matrix(s_matrix, model.nv, n_nu, "S");
    const int n_angles = static_cast<int>(angle_v.size());
    const int* angles = angle_v.data();
    const int* from = entries(q_from, model.nq, "q_from");
    for (int k = 0; k < n_angles; ++k)
      if (angles[k] < 0 || angles[k] >= model.nv) throw std::invalid_argument("angle_v entry out of range");
    for (int i = 0; i < model.nq; ++i)
      if (from[i] < 0 || from[i] >= model.nv + 2 * n_angles) throw std::invalid_argument("q_from entry out of range");
    return std::make_unique<Robot>(std::move(model), s, n_nu, angles, n_angles, from);
  } catch (const std::invalid_argument&) {
    throw;
  } catch (const std::exception& e) {  // Pinocchio's own checks: the same ValueError
    throw std::invalid_argument(e.what());
  }
}

// (x after substeps RK4 steps of dt / substeps with tau held, StepStatus): UNBOUNDED if an entry of the new state
// is beyond max_abs or not finite
py::tuple integrate(Robot& r, const InArray& x, const InArray& tau, double dt, int substeps, double max_abs) {
  const int n = r.nv + r.n_nu;
  const double* x_in = entries(x, n, "x");
  const double* tau_in = entries(tau, r.n_nu, "tau");
  OutArray out = vector_out(n);
  double* x_io = out.mutable_data();
  std::copy(x_in, x_in + n, x_io);
  int status = r.integrate(x_io, tau_in, dt, substeps);
  if (status == STEP_OK && !within(x_io, n, max_abs)) status = UNBOUNDED;
  return py::make_tuple(std::move(out), status);
}

py::tuple terms(Robot& r, const InArray& q, const InArray& v) {
  r.q = Eigen::Map<const VectorXd>(entries(q, r.nq, "q"), r.nq);
  r.v = Eigen::Map<const VectorXd>(entries(v, r.nv, "v"), r.nv);
  r.mass_matrix_and_bias();
  OutArray mass = matrix_out(r.nv, r.nv), bias = vector_out(r.nv);
  Eigen::Map<RowMatrixXd>(mass.mutable_data(), r.nv, r.nv) = r.M;
  Eigen::Map<VectorXd>(bias.mutable_data(), r.nv) = r.h;
  return py::make_tuple(std::move(mass), std::move(bias));
}

OutArray configuration(Robot& r, const InArray& coords) {
  r.configuration(entries(coords, r.nv, "coords"));
  OutArray q = vector_out(r.nq);
  Eigen::Map<VectorXd>(q.mutable_data(), r.nq) = r.q;
  return q;
}

// n points: parent joints, placements (4x4 homogeneous each), dims (2 or 3)
void set_points(Robot& r, const IntArray& joints, const InArray& placements, const IntArray& dims) {
  const py::ssize_t n = joints.size();
  const int* joint = joints.data();
  const double* hom = entries(placements, 16 * n, "placements");
  const int* dim = entries(dims, n, "dims");
  std::vector<Point> pts;
  int rows = 0;
  for (py::ssize_t i = 0; i < n; ++i) {
    if (joint[i] < 0 || joint[i] >= r.model.njoints || (dim[i] != 2 && dim[i] != 3))
      throw std::invalid_argument("point " + std::to_string(i) + ": joint " + std::to_string(joint[i]) +
                                  " or dims " + std::to_string(dim[i]) + " out of range");
    pts.push_back({static_cast<pinocchio::JointIndex>(joint[i]), placement_at(hom + 16 * i), dim[i]});
    rows += dim[i];
  }
  r.points = std::move(pts);
  r.n_out = rows;
  r.out_jac = MatrixXd::Zero(rows, r.nv);
  r.law.set = false;  // the law's points are gone
}

py::tuple outputs(Robot& r, const InArray& q, const InArray& v) {
  const double* q_in = entries(q, r.nq, "q");
  const double* v_in = entries(v, r.nv, "v");
  if (r.points.empty()) throw std::invalid_argument("the output points are not set (set_points)");
  const int m = r.n_out;
  OutArray y = vector_out(m), yd = vector_out(m), jac = matrix_out(m, r.nv), phi = matrix_out(m, r.n_nu),
           acc = vector_out(m);
  r.outputs(q_in, v_in, y.mutable_data(), yd.mutable_data(), jac.mutable_data(), phi.mutable_data(),
            acc.mutable_data());
  return py::make_tuple(std::move(y), std::move(yd), std::move(jac), std::move(phi), std::move(acc));
}

OutArray reduced_rnea(Robot& r, const InArray& q, const InArray& v, const InArray& u) {
  const double* q_in = entries(q, r.nq, "q");
  const double* v_in = entries(v, r.nv, "v");
  const double* u_in = entries(u, r.n_nu, "u");
  OutArray tau = vector_out(r.n_nu);
  r.reduced_rnea(q_in, v_in, u_in, tau.mutable_data());
  return tau;
}

// (SolveStatus, sigma_min, (u, sigma_min, damped)) of decouple() for Phi (m, n_nu), w (m), W^-1 (n_nu, n_nu) or None
py::tuple decoupling(Robot& r, const InArray& phi, const InArray& w, const std::optional<InArray>& weight_inv,
                     double eps) {
  if (phi.ndim() != 2) throw std::invalid_argument("phi must be 2-D, got shape " + shape_of(phi));
  const py::ssize_t m = phi.shape(0), n = r.n_nu;
  const double* phi_in = matrix(phi, m, n, "phi");
  const double* w_in = entries(w, m, "w");
  const double* wi = weight_inv ? matrix(*weight_inv, n, n, "weight_inv") : nullptr;
  OutArray u = vector_out(n);
  Eigen::Map<VectorXd> u_map(u.mutable_data(), n);
  double sigma = 0.0;
  bool damped = false;
  const int status =
      decouple(Eigen::Map<const RowMatrixXd>(phi_in, m, n), Eigen::Map<const VectorXd>(w_in, m), wi, eps, u_map,
               sigma, damped);
  py::float_ sigma_py(sigma);
  return py::make_tuple(status, sigma_py, py::make_tuple(std::move(u), sigma_py, damped));
}

// The whole-body law's constants; the output points must be set first as [end effector (dims), Pr (2)].
// kp, kd: (dims + 2) square; preferred, arm_coords: n_nu - 2 entries; weight_inv: (n_nu, n_nu) or None.
void set_whole_body_law(Robot& r, int dims, const InArray& kp, const InArray& kd, double posture_kp,
                        double posture_kd, const InArray& preferred, const IntArray& arm_coords,
                        const std::optional<InArray>& weight_inv, double eps, bool redundant,
                        double pr_feedforward) {
  const int m = dims + 2, n_arm = r.n_nu - 2;
  if ((dims != 2 && dims != 3) || r.n_out != m || r.points.size() != 2 || r.points[0].dims != dims ||
      r.points[1].dims != 2)
    throw std::invalid_argument("the output points must be [end effector (" + std::to_string(dims) +
                                " rows), Pr (2 rows)]");
  const double* kp_in = entries(kp, m * m, "kp");
  const double* kd_in = entries(kd, m * m, "kd");
  const double* pref = entries(preferred, n_arm, "preferred_arm_q");
  const int* arm = entries(arm_coords, n_arm, "arm_coords");
  for (int k = 0; k < n_arm; ++k)
    if (arm[k] < 0 || arm[k] >= r.nv) throw std::invalid_argument("arm_coords entry out of range");
  const double* wi = weight_inv ? entries(*weight_inv, r.n_nu * r.n_nu, "weight_inv") : nullptr;
  WholeBodyLaw& law = r.law;
  law.dims = dims;
  law.kp = Eigen::Map<const RowMatrixXd>(kp_in, m, m);
  law.kd = Eigen::Map<const RowMatrixXd>(kd_in, m, m);
  law.posture_kp = posture_kp;
  law.posture_kd = posture_kd;
  law.preferred = Eigen::Map<const VectorXd>(pref, n_arm);
  law.arm_coords.assign(arm, arm + n_arm);
  law.weight_inv.assign(wi, wi ? wi + r.n_nu * r.n_nu : nullptr);
  law.eps = eps;
  law.redundant = redundant;
  law.pr_feedforward = pr_feedforward;
  law.set = true;
  r.law_v.resize(r.nv);
  r.err.resize(m);
  r.err_rate.resize(m);
  r.w.resize(m);
  r.u0.resize(n_arm);
}

// One call of the whole-body law (set_whole_body_law first), m = dims + 2 outputs: (SolveStatus, sigma_min,
// (tau, u, v_cmd, (y, y', J, Phi, Phidot nu), sigma_min, damped), |delta|); the result is None for LAW_NOT_SET.
// With a ``detour`` (None: none), the law on Pr's target moved round its obstacles (|delta| 0 when none is near).
py::tuple whole_body(Robot& r, const InArray& q, const InArray& nu, const InArray& coords, const InArray& position,
                     const InArray& velocity, const InArray& acceleration, const Detour* detour) {
  if (!r.law.set) return py::make_tuple(static_cast<int>(LAW_NOT_SET), std::nan(""), py::none(), 0.0);
  const int d = r.law.dims, m = d + 2;
  const double* q_in = entries(q, r.nq, "q");
  const double* nu_in = entries(nu, r.n_nu, "nu");
  const double* coords_in = entries(coords, r.nv, "coords");
  const double* pos = entries(position, d, "position");
  const double* vel = entries(velocity, d, "velocity");
  const double* accel = entries(acceleration, d, "acceleration");
  OutArray tau = vector_out(r.n_nu), u = vector_out(r.n_nu), v_cmd = vector_out(m), y = vector_out(m),
           yd = vector_out(m), acc = vector_out(m), jac = matrix_out(m, r.nv), phi = matrix_out(m, r.n_nu);
  double sigma = 0.0, moved = 0.0;
  int damped = 0;
  const int status = r.whole_body(q_in, nu_in, coords_in, pos, vel, accel, tau.mutable_data(), u.mutable_data(),
                                  v_cmd.mutable_data(), y.mutable_data(), yd.mutable_data(), jac.mutable_data(),
                                  phi.mutable_data(), acc.mutable_data(), &sigma, &damped, detour, &moved);
  py::float_ sigma_py(sigma);
  py::tuple outs = py::make_tuple(std::move(y), std::move(yd), std::move(jac), std::move(phi), std::move(acc));
  return py::make_tuple(status, sigma_py,
                        py::make_tuple(std::move(tau), std::move(u), std::move(v_cmd), std::move(outs), sigma_py,
                                       damped != 0),
                        moved);
}

// A Detour: one row (disc, cx, cy, radius, hx, hy, yaw) per obstacle's floor shape (disc 1: a disc of that
// radius; 0: a rectangle of half sizes hx, hy turned by yaw) and R of (C2) [m].
Detour make_detour(const InArray& shapes, double radius) {
  if (shapes.ndim() != 2 || shapes.shape(1) != 7)
    throw std::invalid_argument("the detour's shapes must be (k, 7), got " + shape_of(shapes));
  if (!(radius >= 0.0 && std::isfinite(radius))) throw std::invalid_argument("the detour's radius must be >= 0");
  std::vector<FloorObstacle> obstacles;
  for (py::ssize_t k = 0; k < shapes.shape(0); ++k) {
    FloorObstacle o;
    o.disc = shapes.at(k, 0) != 0.0;
    o.cx = shapes.at(k, 1), o.cy = shapes.at(k, 2), o.radius = shapes.at(k, 3);
    o.hx = shapes.at(k, 4), o.hy = shapes.at(k, 5);
    o.cos_yaw = std::cos(shapes.at(k, 6)), o.sin_yaw = std::sin(shapes.at(k, 6));
    obstacles.push_back(o);
  }
  return Detour{std::move(obstacles), radius};
}

// H = S^T M(q) S, (n_nu, n_nu)
OutArray reduced_inertia(Robot& r, const InArray& q) {
  const double* q_in = entries(q, r.nq, "q");
  OutArray out = matrix_out(r.n_nu, r.n_nu);
  r.reduced_inertia(q_in, out.mutable_data());
  return out;
}

// LimitedQp from LimitedInput's constants (the rows' indices, bounds and rates; see mobman/control/constrained.py)
std::vector<int> index_list(const IntArray& a, int n, const char* name) {
  std::vector<int> out(a.data(), a.data() + a.size());
  for (int i : out)
    if (i < 0 || i >= n) throw std::invalid_argument(std::string(name) + " entry out of range");
  return out;
}

VectorXd vector_of(const InArray& a, py::ssize_t n, const char* name) {
  return Eigen::Map<const VectorXd>(entries(a, n, name), n);
}

LimitedQp make_limited_qp(int n, int nv, int dims, const IntArray& effort_rows, const InArray& effort,
                          const IntArray& rate_rows, const InArray& rate, double horizon, const IntArray& upper_rows,
                          const InArray& upper, const IntArray& upper_coords, const IntArray& lower_rows,
                          const InArray& lower, const IntArray& lower_coords, double k2, double two_k,
                          const InArray& platform, const InArray& platform_rate, const InArray& platform_hi_at_rest,
                          double tolerance, const InArray& task_weights, double input_term) {
  LimitedQp c;
  c.n = n, c.nv = nv, c.dims = dims;
  c.effort_rows = index_list(effort_rows, n, "effort_rows");
  c.rate_rows = index_list(rate_rows, n, "rate_rows");
  c.upper_rows = index_list(upper_rows, n, "upper_rows");
  c.lower_rows = index_list(lower_rows, n, "lower_rows");
  c.upper_coords = index_list(upper_coords, nv, "upper_coords");
  c.lower_coords = index_list(lower_coords, nv, "lower_coords");
  if (c.upper_coords.size() != c.upper_rows.size() || c.lower_coords.size() != c.lower_rows.size())
    throw std::invalid_argument("each position row needs its coordinate");
  c.effort = vector_of(effort, static_cast<py::ssize_t>(c.effort_rows.size()), "effort");
  c.rate = vector_of(rate, static_cast<py::ssize_t>(c.rate_rows.size()), "rate");
  c.upper = vector_of(upper, static_cast<py::ssize_t>(c.upper_rows.size()), "upper");
  c.lower = vector_of(lower, static_cast<py::ssize_t>(c.lower_rows.size()), "lower");
  if (platform.ndim() != 2 || platform.shape(1) != n)
    throw std::invalid_argument("platform rows must be (k, n), got " + shape_of(platform));
  const py::ssize_t np_rows = platform.shape(0);
  c.platform = Eigen::Map<const RowMatrixXd>(platform.data(), np_rows, n);
  c.platform_rate = vector_of(platform_rate, np_rows, "platform_rate");
  c.platform_hi_at_rest = vector_of(platform_hi_at_rest, np_rows, "platform_hi_at_rest");
  c.task_weights = Eigen::Map<const VectorXd>(task_weights.data(), task_weights.size());
  if (c.task_weights.size() <= dims) throw std::invalid_argument("task_weights needs the end effector's and Pr's");
  c.horizon = horizon, c.k2 = k2, c.two_k = two_k, c.tolerance = tolerance, c.input_term = input_term;
  c.ne = static_cast<int>(c.effort_rows.size());
  c.ns = static_cast<int>(c.rate_rows.size() + c.upper_rows.size() + c.lower_rows.size() + np_rows);
  c.lo.resize(c.ne + c.ns);
  c.hi.resize(c.ne + c.ns);
  c.values.resize(c.ne + c.ns);
  return c;
}

// whether u* (with tau* = H u* + S^T h) meets every row at (nu, coords); clearance rows ``extra_matrix`` u >=
// ``extra_lower``, (k, n) and (k,)
bool limited_free(LimitedQp& c, const InArray& u, const InArray& tau, const InArray& nu, const InArray& coords,
                  const InArray& extra_matrix, const InArray& extra_lower) {
  const py::ssize_t k = extra_lower.size();
  return c.free(entries(u, c.n, "u"), entries(tau, c.n, "tau"), entries(nu, c.n, "nu"), entries(coords, c.nv, "coords"),
                entries(extra_matrix, k * c.n, "extra_matrix"), extra_lower.data(), static_cast<int>(k));
}

// (Hessian, A, upper, lower, sense) of the QP after a free() that returned False; H (n, n), Phi (m, n)
py::tuple limited_assemble(LimitedQp& c, const InArray& big_h, const InArray& phi) {
  const int m = static_cast<int>(phi.size() / std::max(c.n, 1));
  if (phi.ndim() != 2 || phi.shape(1) != c.n || m != static_cast<int>(c.task_weights.size()))
    throw std::invalid_argument("Phi must be (" + std::to_string(c.task_weights.size()) + ", n), got " +
                                shape_of(phi));
  c.assemble(entries(big_h, c.n * c.n, "H"), phi.data(), m);
  OutArray hessian = matrix_out(c.n, c.n);
  Eigen::Map<RowMatrixXd> hm(hessian.mutable_data(), c.n, c.n);
  hm.noalias() = c.phi.transpose() * c.task_weights.asDiagonal() * c.phi;
  hm.diagonal().array() += c.input_term;
  const py::ssize_t rows = c.a.rows();
  OutArray a = matrix_out(rows, c.n), upper = vector_out(rows), lower = vector_out(rows);
  Eigen::Map<RowMatrixXd>(a.mutable_data(), rows, c.n) = c.a;
  Eigen::Map<VectorXd>(upper.mutable_data(), rows) = c.qp_upper;
  Eigen::Map<VectorXd>(lower.mutable_data(), rows) = c.qp_lower;
  IntArray sense(rows);
  std::fill(sense.mutable_data(), sense.mutable_data() + rows, 0);
  return py::make_tuple(hessian, a, upper, lower, sense);
}

// (u, tau, |Phi_e delta|, |Phi_r delta|, violation, binding) for the QP's delta
py::tuple limited_finish(LimitedQp& c, const InArray& x) {
  OutArray u = vector_out(c.n), tau = vector_out(c.n);
  double e = 0.0, r = 0.0, violation = 0.0;
  int binding = 0;
  c.finish(entries(x, c.n, "x"), u.mutable_data(), tau.mutable_data(), &e, &r, &violation, &binding);
  return py::make_tuple(u, tau, e, r, violation, binding);
}

template <class J>
void add_joint_code(py::dict& codes, JointCode code) {
  codes[py::str(J::classname())] = static_cast<int>(code);
}

}  // namespace

PYBIND11_MODULE(_kernels, m) {
  m.doc() = "mobman's compiled kernels (kernels.cpp): the RK4 plant, output kinematics and whole-body law";

  py::enum_<StepStatus>(m, "StepStatus", py::arithmetic(), py::module_local(), "Result of Robot.integrate")
      .value("OK", STEP_OK)
      .value("NOT_SPD", NOT_SPD, "the reduced mass matrix H = S^T M S is not positive definite")
      .value("UNBOUNDED", UNBOUNDED, "an entry of the new state is beyond max_abs or not finite");
  py::enum_<SolveStatus>(m, "SolveStatus", py::arithmetic(), py::module_local(),
                         "Result of Robot.decoupling and Robot.whole_body")
      .value("OK", SOLVE_OK)
      .value("NOT_FINITE", NOT_FINITE, "Phi is not finite")
      .value("SINGULAR", SINGULAR, "Phi is singular and the damping threshold is 0")
      .value("EIGEN_FAILED", EIGEN_FAILED, "the symmetric eigensolver failed")
      .value("LU_SINGULAR", LU_SINGULAR, "the LU factorization of a square Phi is singular")
      .value("LAW_NOT_SET", LAW_NOT_SET, "whole_body before set_whole_body_law");

  // Pinocchio's class names (JointModel.shortname() in Python) -> JointCode, from the joint types themselves
  py::dict codes;
  add_joint_code<pinocchio::JointModelPlanar>(codes, PLANAR);
  add_joint_code<pinocchio::JointModelRX>(codes, RX);
  add_joint_code<pinocchio::JointModelRY>(codes, RY);
  add_joint_code<pinocchio::JointModelRZ>(codes, RZ);
  add_joint_code<pinocchio::JointModelRUBX>(codes, RUBX);
  add_joint_code<pinocchio::JointModelRUBY>(codes, RUBY);
  add_joint_code<pinocchio::JointModelRUBZ>(codes, RUBZ);
  add_joint_code<pinocchio::JointModelPX>(codes, PX);
  add_joint_code<pinocchio::JointModelPY>(codes, PY);
  add_joint_code<pinocchio::JointModelPZ>(codes, PZ);
  add_joint_code<pinocchio::JointModelRevoluteUnaligned>(codes, R_UNALIGNED);
  add_joint_code<pinocchio::JointModelRevoluteUnboundedUnaligned>(codes, RUB_UNALIGNED);
  add_joint_code<pinocchio::JointModelPrismaticUnaligned>(codes, P_UNALIGNED);
  m.attr("JOINT_CODES") = codes;
  m.attr("AXIS_JOINT_CODES") = py::make_tuple(static_cast<int>(R_UNALIGNED), static_cast<int>(RUB_UNALIGNED),
                                              static_cast<int>(P_UNALIGNED));

  using py::arg;
  py::class_<Detour>(m, "Detour", py::module_local(), "The obstacles Pr's target is moved round, and R [m]")
      .def(py::init(&make_detour), arg("shapes"), arg("radius"));
  py::class_<LimitedQp>(m, "LimitedQp", py::module_local(), "LimitedInput.apply around its QP solve")
      .def(py::init(&make_limited_qp), arg("n"), arg("nv"), arg("dims"), arg("effort_rows"), arg("effort"),
           arg("rate_rows"), arg("rate"), arg("horizon"), arg("upper_rows"), arg("upper"), arg("upper_coords"),
           arg("lower_rows"), arg("lower"), arg("lower_coords"), arg("k2"), arg("two_k"), arg("platform"),
           arg("platform_rate"), arg("platform_hi_at_rest"), arg("tolerance"), arg("task_weights"),
           arg("input_term"))
      .def("free", &limited_free, arg("u"), arg("tau"), arg("nu"), arg("coords"), arg("extra_matrix"),
           arg("extra_lower"), "whether u* meets every row")
      .def("assemble", &limited_assemble, arg("H"), arg("phi"), "(Hessian, A, upper, lower, sense)")
      .def("finish", &limited_finish, arg("x"), "(u, tau, |Phi_e x|, |Phi_r x|, violation, binding)");
  py::class_<Robot>(m, "Robot", py::module_local(), "A robot's model, null-space basis S and work arrays")
      .def(py::init(&make_robot), arg("codes"), arg("parents"), arg("placements"), arg("inertias"), arg("axes"),
           arg("gravity"), arg("armature"), arg("S"), arg("angle_v"), arg("q_from"), arg("nq"), arg("nv"))
      .def_readonly("nq", &Robot::nq)
      .def_readonly("nv", &Robot::nv)
      .def_readonly("n_nu", &Robot::n_nu)
      .def_readonly("n_out", &Robot::n_out)
      .def("terms", &terms, arg("q"), arg("v"), "(M(q), h(q, v))")
      .def("integrate", &integrate, arg("x"), arg("tau"), arg("dt"), arg("substeps"), arg("max_abs"),
           "(new state, StepStatus)")
      .def("configuration", &configuration, arg("coords"), "q of the minimal coordinates")
      .def("set_points", &set_points, arg("joints"), arg("placements"), arg("dims"))
      .def("outputs", &outputs, arg("q"), arg("v"), "(y, y', J, Phi, Phidot nu)")
      .def("reduced_rnea", &reduced_rnea, arg("q"), arg("v"), arg("u"), "S^T rnea(q, v, S u)")
      .def("decoupling", &decoupling, arg("phi"), arg("w"), arg("weight_inv").none(true), arg("eps"),
           "(SolveStatus, sigma_min, (u, sigma_min, damped))")
      .def("set_whole_body_law", &set_whole_body_law, arg("dims"), arg("kp"), arg("kd"), arg("posture_kp"),
           arg("posture_kd"), arg("preferred_arm_q"), arg("arm_coords"), arg("weight_inv").none(true), arg("eps"),
           arg("redundant"), arg("pr_feedforward") = 1.0)
      .def("whole_body", &whole_body, arg("q"), arg("nu"), arg("coords"), arg("position"), arg("velocity"),
           arg("acceleration"), arg("detour").none(true) = nullptr,
           "(SolveStatus, sigma_min, (tau, u, v_cmd, (y, y', J, Phi, Phidot nu), sigma, damped), |delta|)")
      .def("reduced_inertia", &reduced_inertia, arg("q"), "H = S^T M(q) S");
}
