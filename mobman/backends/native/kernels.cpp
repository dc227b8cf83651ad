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
// C interface (ctypes), all arrays contiguous doubles/ints, row-major where 2-D:
//   mm_robot_new      build the model; returns a handle or NULL (message in mm_last_error)
//   mm_terms          M(q) (nv x nv) and h(q, v) (nv), for the cross-check
//   mm_integrate      substeps RK4 steps of dt/substeps; 0 ok, 1 H not positive definite, 2 beyond a bound
//   mm_configuration  q of the minimal coordinates
//   mm_set_points     the output points (parent joint, placement, 2 or 3 rows each)
//   mm_outputs        y, y', J, Phi and Phidot nu of the points at (q, v)
//   mm_reduced_rnea   tau = S^T rnea(q, v, S u)
//   mm_decoupling     u = Phi^+ w, the damped weighted least-norm solve of mobman/control/linearizing.py
//   mm_set_whole_body_law, mm_whole_body   the whole-body law of mobman/control/whole_body.py in one call
//   mm_robot_free

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <exception>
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

thread_local std::string last_error;

// Joint type codes, shared with mobman/backends/native/model.py (_JOINT_CODES).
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
// Returns 0 ok, 1 Phi not finite, 2 Phi singular and eps = 0, 3 eigensolver failed, 4 LU singular.
int decouple(const Eigen::Ref<const RowMatrixXd>& phi, const Eigen::Ref<const VectorXd>& w, const double* weight_inv,
             double eps, Eigen::Ref<VectorXd> u, double& sigma, bool& damped) {
  const Eigen::Index m = phi.rows(), n = phi.cols();
  if (!phi.allFinite()) return 1;  // as LAPACK in Python: a non-finite w passes through to u
  const MatrixXd pw = weight_inv ? MatrixXd(phi * Eigen::Map<const RowMatrixXd>(weight_inv, n, n)) : MatrixXd(phi);
  const MatrixXd g = pw * phi.transpose();
  const bool square = m == n && weight_inv == nullptr;
  Eigen::SelfAdjointEigenSolver<MatrixXd> eig(g, square ? Eigen::EigenvaluesOnly : Eigen::ComputeEigenvectors);
  if (eig.info() != Eigen::Success) return 3;
  double sigma2 = eig.eigenvalues()[0];
  if (weight_inv) {
    Eigen::SelfAdjointEigenSolver<MatrixXd> plain(MatrixXd(phi * phi.transpose()), Eigen::EigenvaluesOnly);
    if (plain.info() != Eigen::Success) return 3;
    sigma2 = plain.eigenvalues()[0];
  }
  sigma = std::sqrt(std::max(sigma2, 0.0));
  if (sigma == 0.0 && eps == 0.0) return 2;
  damped = sigma < eps;
  if (square && !damped) {
    Eigen::PartialPivLU<MatrixXd> lu(phi);
    if (!(std::abs(lu.determinant()) > 0.0)) return 4;
    u = lu.solve(w);
    return 0;
  }
  Eigen::SelfAdjointEigenSolver<MatrixXd> vec(square ? Eigen::SelfAdjointEigenSolver<MatrixXd>(g) : eig);
  VectorXd evals = vec.eigenvalues();
  if (damped) evals.array() += eps * eps * (1.0 - (sigma / eps) * (sigma / eps));
  const VectorXd z = (vec.eigenvectors().transpose() * w).cwiseQuotient(evals);
  u.noalias() = pw.transpose() * (vec.eigenvectors() * z);
  return 0;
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
};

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
  // effector), null-space posture term, decoupling solve, tau = S^T rnea(q, v, S u).  Returns decouple()'s status.
  int whole_body(const double* q_in, const double* nu_in, const double* coords, const double* pos, const double* vel,
                 const double* accel, double* tau, double* u_out, double* vcmd_out, double* y, double* yd, double* jac,
                 double* phi, double* acc, double* sigma, int* damped_out) {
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
    for (int j = 0; j < 2; ++j) v_cmd[d + j] += v_cmd[j];
    w = v_cmd - Acc;
    if (law.redundant) {  // u = Phi^# (w - Phi u0) + u0, u0 zero on the wheels
      for (int k = 0; k < n_arm; ++k)
        u0[k] = law.posture_kp * (law.preferred[k] - coords[law.arm_coords[k]]) - law.posture_kd * nu[2 + k];
      w.noalias() -= Phi.rightCols(n_arm) * u0;
    }
    bool damped = false;
    const int status =
        decouple(Phi, w, law.weight_inv.empty() ? nullptr : law.weight_inv.data(), law.eps, u, *sigma, damped);
    *damped_out = damped ? 1 : 0;
    if (status != 0) return status;
    if (law.redundant) u.tail(n_arm) += u0;
    reduced_rnea(q_in, law_v.data(), u_out, tau);
    return 0;
  }

  void reduced_rnea(const double* q_in, const double* v_in, const double* u_in, double* tau_out) {
    q = Eigen::Map<const VectorXd>(q_in, nq);
    v = Eigen::Map<const VectorXd>(v_in, nv);
    a.noalias() = S * Eigen::Map<const VectorXd>(u_in, n_nu);
    pinocchio::rnea(model, data, q, v, a);
    Eigen::Map<VectorXd>(tau_out, n_nu).noalias() = St * data.tau;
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
      if (!rate(x0, tau, k1)) return 1;
      x1 = x0 + half * k1;
      if (!rate(x1, tau, k2)) return 1;
      x1 = x0 + half * k2;
      if (!rate(x1, tau, k3)) return 1;
      x1 = x0 + h_step * k3;
      if (!rate(x1, tau, k4)) return 1;
      x0 += (h_step / 6.0) * (k1 + 2.0 * (k2 + k3) + k4);
    }
    x = x0;
    return 0;
  }
};

// largest |x_i| <= bound, false for NaN too
bool within(const double* x, int n, double bound) {
  for (int i = 0; i < n; ++i)
    if (!(std::abs(x[i]) <= bound)) return false;
  return true;
}

}  // namespace

#define MM_EXPORT __attribute__((visibility("default")))

extern "C" {

MM_EXPORT const char* mm_last_error() { return last_error.c_str(); }

MM_EXPORT int mm_abi_version() { return 5; }

// njoints counts the universe (joint 0 is skipped).  Per joint j >= 1: codes[j], parents[j],
// placements[16 j ...] (4x4 homogeneous, row-major), inertias[10 j ...] = (mass, com xyz,
// Ixx, Ixy, Iyy, Ixz, Iyz, Izz about the com), axes[3 j ...] (unaligned joints only).
MM_EXPORT void* mm_robot_new(int njoints, const int* codes, const int* parents, const double* placements,
                   const double* inertias, const double* axes, const double* gravity, const double* armature,
                   int nv_expected, const double* s_rowmajor, int n_nu, const int* angle_v, int n_angles,
                   const int* q_from, int nq_expected) {
  try {
    Model model;
    for (int j = 1; j < njoints; ++j) {
      Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> hom(placements + 16 * j);
      const SE3 placement(Eigen::Matrix3d(hom.topLeftCorner<3, 3>()), Eigen::Vector3d(hom.topRightCorner<3, 1>()));
      const auto id = model.addJoint(static_cast<pinocchio::JointIndex>(parents[j]), make_joint(codes[j], axes + 3 * j),
                                     placement, "joint_" + std::to_string(j));
      const double* in = inertias + 10 * j;
      const pinocchio::Symmetric3 rot(in[4], in[5], in[6], in[7], in[8], in[9]);
      model.inertias[id] = Inertia(in[0], Eigen::Vector3d(in[1], in[2], in[3]), rot);
    }
    if (model.nv != nv_expected || model.nq != nq_expected) {
      last_error = "rebuilt model has nq=" + std::to_string(model.nq) + ", nv=" + std::to_string(model.nv) +
                   ", expected nq=" + std::to_string(nq_expected) + ", nv=" + std::to_string(nv_expected);
      return nullptr;
    }
    model.gravity.linear(Eigen::Vector3d(gravity[0], gravity[1], gravity[2]));
    model.armature = Eigen::Map<const VectorXd>(armature, model.nv);
    return new Robot(std::move(model), s_rowmajor, n_nu, angle_v, n_angles, q_from);
  } catch (const std::exception& e) {
    last_error = e.what();
    return nullptr;
  }
}

MM_EXPORT void mm_terms(void* handle, const double* q_in, const double* v_in, double* m_out, double* h_out) {
  auto* p = static_cast<Robot*>(handle);
  p->q = Eigen::Map<const VectorXd>(q_in, p->nq);
  p->v = Eigen::Map<const VectorXd>(v_in, p->nv);
  p->mass_matrix_and_bias();
  Eigen::Map<RowMatrixXd>(m_out, p->nv, p->nv) = p->M;
  Eigen::Map<VectorXd>(h_out, p->nv) = p->h;
}

// Returns 0 ok, 1 H not positive definite, 2 the new state has an entry beyond max_abs or not finite.
MM_EXPORT int mm_integrate(void* handle, double* x_io, const double* tau, double dt, int substeps, double max_abs) {
  auto* r = static_cast<Robot*>(handle);
  const int status = r->integrate(x_io, tau, dt, substeps);
  if (status != 0) return status;
  return within(x_io, r->nv + r->n_nu, max_abs) ? 0 : 2;
}

// q (nq) of the minimal coordinates coords (nv), as MobileManipulator.configuration_unchecked
MM_EXPORT void mm_configuration(void* handle, const double* coords, double* q_out) {
  auto* r = static_cast<Robot*>(handle);
  r->configuration(coords);
  Eigen::Map<VectorXd>(q_out, r->nq) = r->q;
}

// n points: parent joints, placements (16 each, homogeneous row-major), dims (2 or 3); 0 ok, 1 bad input
MM_EXPORT int mm_set_points(void* handle, int n, const int* joints, const double* placements, const int* dims) {
  auto* r = static_cast<Robot*>(handle);
  std::vector<Point> pts;
  int rows = 0;
  for (int i = 0; i < n; ++i) {
    if (joints[i] < 0 || joints[i] >= r->model.njoints || (dims[i] != 2 && dims[i] != 3)) {
      last_error = "point " + std::to_string(i) + ": joint " + std::to_string(joints[i]) + " or dims " +
                   std::to_string(dims[i]) + " out of range";
      return 1;
    }
    Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> hom(placements + 16 * i);
    pts.push_back({static_cast<pinocchio::JointIndex>(joints[i]),
                   SE3(Eigen::Matrix3d(hom.topLeftCorner<3, 3>()), Eigen::Vector3d(hom.topRightCorner<3, 1>())),
                   dims[i]});
    rows += dims[i];
  }
  r->points = std::move(pts);
  r->n_out = rows;
  r->out_jac = MatrixXd::Zero(rows, r->nv);
  return 0;
}

MM_EXPORT void mm_outputs(void* handle, const double* q, const double* v, double* y, double* yd, double* jac,
                          double* phi, double* acc) {
  static_cast<Robot*>(handle)->outputs(q, v, y, yd, jac, phi, acc);
}

MM_EXPORT void mm_reduced_rnea(void* handle, const double* q, const double* v, const double* u, double* tau) {
  static_cast<Robot*>(handle)->reduced_rnea(q, v, u, tau);
}

// DecouplingSolver.__call__ of mobman/control/linearizing.py for one right-hand side (see decouple()).
MM_EXPORT int mm_decoupling(int m, int n, const double* phi_in, const double* w_in, const double* weight_inv,
                            double eps, double* u_out, double* sigma_out, int* damped_out) {
  Eigen::Map<VectorXd> u(u_out, n);
  bool damped = false;
  const int status = decouple(Eigen::Map<const RowMatrixXd>(phi_in, m, n), Eigen::Map<const VectorXd>(w_in, m),
                              weight_inv, eps, u, *sigma_out, damped);
  *damped_out = damped ? 1 : 0;
  return status;
}

// The whole-body law's constants; the output points must be set first as [end effector (dims), Pr (2)].
// kp, kd: (dims + 2)^2 row-major; preferred, arm_coords: n_nu - 2 entries; weight_inv: n_nu^2 or NULL.
MM_EXPORT int mm_set_whole_body_law(void* handle, int dims, const double* kp, const double* kd, double posture_kp,
                                    double posture_kd, const double* preferred, const int* arm_coords,
                                    const double* weight_inv, double eps, int redundant) {
  auto* r = static_cast<Robot*>(handle);
  const int m = dims + 2, n_arm = r->n_nu - 2;
  if ((dims != 2 && dims != 3) || r->n_out != m || r->points.size() != 2 || r->points[0].dims != dims ||
      r->points[1].dims != 2) {
    last_error = "the output points must be [end effector (" + std::to_string(dims) + " rows), Pr (2 rows)]";
    return 1;
  }
  WholeBodyLaw& law = r->law;
  law.dims = dims;
  law.kp = Eigen::Map<const RowMatrixXd>(kp, m, m);
  law.kd = Eigen::Map<const RowMatrixXd>(kd, m, m);
  law.posture_kp = posture_kp;
  law.posture_kd = posture_kd;
  law.preferred = Eigen::Map<const VectorXd>(preferred, n_arm);
  law.arm_coords.assign(arm_coords, arm_coords + n_arm);
  law.weight_inv.assign(weight_inv ? weight_inv : nullptr, weight_inv ? weight_inv + r->n_nu * r->n_nu : nullptr);
  law.eps = eps;
  law.redundant = redundant != 0;
  law.set = true;
  r->law_v.resize(r->nv);
  r->err.resize(m);
  r->err_rate.resize(m);
  r->w.resize(m);
  r->u0.resize(n_arm);
  return 0;
}

// One call of the whole-body law (mm_set_whole_body_law first), m = dims + 2 outputs:
//   in  = [q (nq), nu (n_nu), coords (nv), target position, velocity, acceleration (dims each)]
//   out = [tau (n_nu), u (n_nu), v_cmd (m), y (m), y' (m), Phidot nu (m), J (m x nv), Phi (m x n_nu), sigma_min,
//          damped (0 or 1)]
// Returns decouple()'s status, or 5 if the law is not set.
MM_EXPORT int mm_whole_body(void* handle, const double* in, double* out) {
  auto* r = static_cast<Robot*>(handle);
  if (!r->law.set) return 5;
  const int d = r->law.dims, m = d + 2, nu = r->n_nu;
  const double* q = in;
  const double* nu_in = q + r->nq;
  const double* coords = nu_in + nu;
  const double* pos = coords + r->nv;
  double* tau = out;
  double* u = tau + nu;
  double* v_cmd = u + nu;
  double* y = v_cmd + m;
  double* yd = y + m;
  double* acc = yd + m;
  double* jac = acc + m;
  double* phi = jac + m * r->nv;
  double* sigma = phi + m * nu;
  int damped = 0;
  const int status =
      r->whole_body(q, nu_in, coords, pos, pos + d, pos + 2 * d, tau, u, v_cmd, y, yd, jac, phi, acc, sigma, &damped);
  sigma[1] = damped;
  return status;
}

MM_EXPORT void mm_robot_free(void* handle) { delete static_cast<Robot*>(handle); }

}  // extern "C"
