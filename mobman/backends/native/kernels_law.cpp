// The decoupling solve, Pr's detour (C3, C4 of mobman/control/detour.py), the orientation rows (mobman/core/
// orientation.py), the whole-body law (Robot::whole_body), LimitedQp's methods and the limited velocity law
// (Robot::velocity_law, VelocityQp's methods): Eigen's dense solvers only; the kinematics, the torque and log3 /
// Jlog3 come from kernels_plant.cpp.

#include "kernels.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

namespace mobman_kernels {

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

namespace {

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

// pr_detour of mobman/control/detour.py (C3, C4): delta and its rate for Pr's target at (x, y) moving at (vx, vy),
// one push per body (its nearest piece within R), their sum no longer than the nearest body's push.
void pr_detour(const Detour& detour, double x, double y, double vx, double vy, double* delta, double* rate) {
  const double radius = detour.radius, inf = std::numeric_limits<double>::infinity();
  std::vector<int>& candidates = detour.candidates;
  if (detour.grid.active) {
    detour.grid.near(x - radius, y - radius, x + radius, y + radius, candidates);
  } else if (candidates.size() != detour.obstacles.size()) {
    candidates.resize(detour.obstacles.size());
    for (size_t k = 0; k < candidates.size(); ++k) candidates[k] = static_cast<int>(k);
  }
  std::vector<double>& nearest = detour.nearest;
  std::vector<int>& touched = detour.touched;  // the bodies within R, in the order their first piece came
  touched.clear();
  for (int k : candidates) {
    double d, ex, ey, rho = 0.0;
    nearest_on_floor(detour.obstacles[k], x, y, d, ex, ey, rho);
    if (d >= radius) continue;
    double* best = nearest.data() + 4 * detour.groups[k];
    if (best[0] == inf) touched.push_back(detour.groups[k]);
    if (d < best[0]) best[0] = d, best[1] = ex, best[2] = ey, best[3] = rho;
  }
  double dx = 0.0, dy = 0.0, rx = 0.0, ry = 0.0, closest = inf, cex = 1.0, cey = 0.0;
  for (int g : touched) {  // (C3) per body
    double* best = nearest.data() + 4 * g;
    const double d = best[0], ex = best[1], ey = best[2], rho = best[3];
    best[0] = inf;
    const double push = radius - d, along = ex * vx + ey * vy;
    dx += push * ex, dy += push * ey;
    rx -= along * ex, ry -= along * ey;
    if (0.0 < rho && rho < inf) rx += push * (vx - along * ex) / rho, ry += push * (vy - along * ey) / rho;
    if (d < closest) closest = d, cex = ex, cey = ey;
  }
  const double bound = radius - closest, size = std::hypot(dx, dy);
  if (touched.size() > 1 && size > bound) {  // (C4): no farther than the nearest body's own push
    const double ux = dx / size, uy = dy / size;
    const double bound_rate = -(cex * vx + cey * vy), across = ux * rx + uy * ry, scale = bound / size;
    rx = bound_rate * ux + scale * (rx - across * ux), ry = bound_rate * uy + scale * (ry - across * uy);
    dx = bound * ux, dy = bound * uy;
  }
  delta[0] = dx, delta[1] = dy, rate[0] = rx, rate[1] = ry;
}

// mobman.control.rows.base.within: lo - t s <= values <= hi + t s (s = max(1, |bound|)) for the first n rows, and
// the extra rows (clearances) above their lower bounds the same way.
bool rows_within(const VectorXd& values, const VectorXd& lo, const VectorXd& hi, int n, const VectorXd& extra_now,
                 const VectorXd& extra_lower, int n_extra, double tolerance) {
  for (int k = 0; k < n; ++k) {
    const double v = values[k];
    if (v >= lo[k] && v <= hi[k]) continue;
    if (!(v <= hi[k] + tolerance * std::max(1.0, std::abs(hi[k])))) return false;
    if (!(v >= lo[k] - tolerance * std::max(1.0, std::abs(lo[k])))) return false;
  }
  for (int k = 0; k < n_extra; ++k)
    if (!(extra_now[k] >= extra_lower[k] - tolerance * std::max(1.0, std::abs(extra_lower[k])))) return false;
  return true;
}

using Eigen::Matrix3d;
using Eigen::Vector3d;
using RowMatrix3d = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

// [x]x, the cross-product matrix
Matrix3d skew(const Vector3d& x) {
  Matrix3d m;
  m << 0.0, -x[2], x[1], x[2], 0.0, -x[0], -x[1], x[0], 0.0;
  return m;
}

// log_jacobian_rate of mobman/core/orientation.py: J_l' = d/dt Jlog3 along e' for the rotation vector e,
//   J_l' = [e']/2 + c ([e'][e] + [e][e']) + g (e . e') [e]^2,
//   c = 1/theta^2 - cot(theta/2) / (2 theta),  g = c'(theta) / theta,
// with their series below 0.1 rad (the closed forms cancel badly near 0).
Matrix3d log_jacobian_rate(const Vector3d& e, const Vector3d& e_rate) {
  const double theta = e.norm();
  double c, g;
  if (theta < 0.1) {
    const double t2 = theta * theta;
    c = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0;
    g = 1.0 / 360.0 + t2 / 7560.0 + t2 * t2 / 201600.0;
  } else {
    const double half_cot = 1.0 / std::tan(0.5 * theta);
    c = 1.0 / std::pow(theta, 2) - half_cot / (2.0 * theta);
    g = -2.0 / std::pow(theta, 4) + half_cot / (2.0 * std::pow(theta, 3)) +
        1.0 / (4.0 * std::pow(theta, 2) * std::pow(std::sin(0.5 * theta), 2));
  }
  const Matrix3d se = skew(e), sr = skew(e_rate);
  return 0.5 * sr + c * (sr * se + se * sr) + (g * e.dot(e_rate)) * (se * se);
}

}  // namespace

// orientation_rows of mobman/core/orientation.py (kernels.hpp), with A such that e' = A (omega - omega_d):
//   full:  e = log3(R_d^T R), J_l = Jlog3(R_d^T R), A = J_l R^T,
//          Phidot_o nu = J_l' R^T (omega - omega_d) + A (alpha_0 - omega_d' + omega x omega_d);
//   axis:  w = R_d^T R a, e = U^T w, A = -U^T [w] R_d^T, Omega = R_d^T (omega - omega_d),
//          Phidot_o nu = U^T ((R_d^T (alpha_0 - omega_d' - omega_d x omega)) x w + Omega x (Omega x w));
// Phi_o = A J_w S, the rows' Jacobian A J_w, c_o = A omega_d.
void orientation_rows(const OrientationTask& task, const HandState& hand, const OrientationTarget& target,
                      double* e_out, double* e_rate_out, double* jac, double* phi, double* drift_out,
                      double* target_rate) {
  const int k = task.rows;
  const Matrix3d r_d = Eigen::Map<const RowMatrix3d>(target.rotation);
  const Eigen::Map<const Vector3d> omega_d(target.omega), omega_d_rate(target.omega_rate);
  const Matrix3d& r = hand.rotation;
  const Vector3d& omega = hand.omega;
  const Vector3d relative = omega - omega_d;
  Eigen::Map<VectorXd> e(e_out, k), e_rate(e_rate_out, k), drift(drift_out, k);
  Matrix3d a = Matrix3d::Zero();  // its first k rows
  if (k == 3) {
    Vector3d log;
    Matrix3d j_l;
    rotation_log(r_d.transpose() * r, log, j_l);
    a.noalias() = j_l * r.transpose();
    const Vector3d rate = a * relative;
    const Vector3d rest = hand.alpha - omega_d_rate + omega.cross(omega_d);
    drift = log_jacobian_rate(log, rate) * (r.transpose() * relative);
    drift.noalias() += a * rest;
    e = log;
    e_rate = rate;
  } else {
    Eigen::Matrix<double, 2, 3> ut;
    ut.row(0) = task.u1.transpose(), ut.row(1) = task.u2.transpose();
    const Vector3d w = r_d.transpose() * (r * task.axis);
    a.topRows<2>().noalias() = (-ut * skew(w)) * r_d.transpose();
    const Vector3d big_omega = r_d.transpose() * relative;
    const Vector3d big_omega_rate_0 = r_d.transpose() * (hand.alpha - omega_d_rate - omega_d.cross(omega));
    e = ut * w;
    e_rate = a.topRows<2>() * relative;
    drift = ut * (big_omega_rate_0.cross(w) + big_omega.cross(big_omega.cross(w)));
  }
  const auto rows = a.topRows(k);
  Eigen::Map<RowMatrixXd>(jac, k, hand.jac.cols()).noalias() = rows * hand.jac;
  Eigen::Map<RowMatrixXd>(phi, k, hand.phi.cols()).noalias() = rows * hand.phi;
  Eigen::Map<VectorXd>(target_rate, k).noalias() = rows * omega_d;
}

void Robot::stacked_outputs(const double* q_in, const double* v_in, const OrientationTarget* target, double* y,
                            double* yd, double* jac, double* phi, double* acc) {
  outputs(q_in, v_in, y, yd, jac, phi, acc);
  if (!orientation.rows) return;
  const int m = n_out;
  orientation_rows(orientation, hand, *target, y + m, yd + m, jac + static_cast<std::ptrdiff_t>(m) * nv,
                   phi + static_cast<std::ptrdiff_t>(m) * n_nu, acc + m, target_rate.data());
}

// WholeBodyController.compute (kernels.hpp)
int Robot::whole_body(const double* q_in, const double* nu_in, const double* coords, const double* pos,
                      const double* vel, const double* accel, const OrientationTarget* orientation_target,
                      double* tau, double* u_out, double* vcmd_out, double* y, double* yd, double* jac, double* phi,
                      double* acc, double* sigma, int* damped_out, const Detour* detour, double* moved) {
  const int d = law.dims, k = orientation.rows, m = n_out + k, n_arm = n_nu - 2;
  Eigen::Map<const VectorXd> nu(nu_in, n_nu);
  law_v.noalias() = S * nu;
  stacked_outputs(q_in, law_v.data(), orientation_target, y, yd, jac, phi, acc);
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
  v_cmd.head(d + 2).noalias() = law.kd * err_rate;
  v_cmd.head(d + 2).noalias() += law.kp * err;
  for (int i = 0; i < d; ++i) v_cmd[i] += accel[i];
  for (int j = 0; j < 2; ++j) v_cmd[d + j] += law.pr_feedforward * v_cmd[j];
  if (k) {  // the orientation rows, -Kd_o e' - Kp_o e (target e = 0)
    v_cmd.tail(k).noalias() = -(law.kd_o * Yd.tail(k));
    v_cmd.tail(k).noalias() -= law.kp_o * Y.tail(k);
  }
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

// lo, hi and values of [effort rows; rate; upper; lower; platform] at (nu, coords) for (u*, tau*)
void LimitedQp::fill(const double* nu, const double* coords) {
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

bool LimitedQp::within() const {
  return rows_within(values, lo, hi, ne + ns, extra_now, extra_lower, n_extra, tolerance);
}

// whether u* meets every row; keeps the state for assemble and finish
bool LimitedQp::free(const double* u, const double* tau, const double* nu, const double* coords, const double* em,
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
void LimitedQp::assemble(const double* h_in, const double* phi_in, int m) {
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
// |Phi_o delta| (the orientation rows after Pr's), the largest violation of a soft or clearance row and how many
// clearance rows bind
void LimitedQp::finish(const double* x_in, double* u, double* tau, double* e, double* r, double* o,
                       double* violation, int* binding) {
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
  *r = (phi.middleRows(dims, 2) * x).norm();
  *o = (phi.bottomRows(phi.rows() - dims - 2) * x).norm();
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

// LimitedVelocityLaw.compute up to its QP (kernels.hpp):
//   v_e = yd_path + K_e (y_path - y_e),  e_r = y_e[:2] - y_r,
//   v_r = f (v_e[:2] + K_r e_r) + (1 - f) (2 K_r e_r + K_r^2 z),
//   nu* = Phi^# ([v_e; v_r] - Phi nu_0) + nu_0,  nu_0 = [0, 0, K_n (q_pref - q_arm)]
// (the Python expressions' order of operations, so that they round alike), then Pr's detour; with an orientation
// task, v_o = c_o - K_o e after v_r.
int Robot::velocity_law(VelocityQp& c, const double* q_in, const double* nu_in, const double* coords,
                        const double* pos, const double* vel, const double* z,
                        const OrientationTarget* orientation_target, double* y, double* yd, double* jac, double* phi,
                        double* acc, double* w_out, double* nu_out, double* sigma, int* damped_out,
                        const Detour* detour, double* moved) {
  const int d = c.dims, k = orientation.rows, m = n_out + k, n_arm = n_nu - 2;
  Eigen::Map<const VectorXd> nu(nu_in, n_nu);
  law_v.noalias() = S * nu;
  stacked_outputs(q_in, law_v.data(), orientation_target, y, yd, jac, phi, acc);
  Eigen::Map<const RowMatrixXd> Phi(phi, m, n_nu);
  Eigen::Map<VectorXd> w(w_out, m), u(nu_out, n_nu);
  for (int i = 0; i < d; ++i) w[i] = vel[i] + c.k_e * (pos[i] - y[i]);
  for (int i = 0; i < 2; ++i) {
    const double e_r = y[i] - y[d + i];
    w[d + i] = c.f * (w[i] + c.k_r * e_r) + (1.0 - c.f) * (2.0 * c.k_r * e_r + c.k_r * c.k_r * z[i]);
  }
  for (int i = 0; i < k; ++i) w[n_out + i] = target_rate[i] - c.k_o * y[n_out + i];  // v_o = c_o - K_o e
  const double* wi = c.weight_inv.empty() ? nullptr : c.weight_inv.data();
  bool damped = false;
  int status;
  if (c.redundant) {  // null_space_solve of mobman/control/whole_body.py
    for (int k = 0; k < n_arm; ++k) c.u0[k] = c.k_n * (c.preferred[k] - coords[c.arm_coords[k]]);
    c.w.noalias() = w - Phi.rightCols(n_arm) * c.u0;
    status = decouple(Phi, c.w, wi, c.eps, u, *sigma, damped);
    if (status == SOLVE_OK) u.tail(n_arm) += c.u0;
  } else {
    status = decouple(Phi, w, wi, c.eps, u, *sigma, damped);
  }
  *damped_out = damped ? 1 : 0;
  *moved = 0.0;
  if (status != SOLVE_OK) return status;
  c.wanted = u;
  if (detour) {  // LimitedVelocityLaw._detour: Pr's commanded velocity gains g delta + delta'
    double delta[2], rate[2];
    pr_detour(*detour, y[0], y[1], yd[0], yd[1], delta, rate);
    *moved = std::hypot(delta[0], delta[1]);
    if (*moved > 0.0) {
      c.shift.setZero(m);
      for (int i = 0; i < 2; ++i) c.shift[d + i] = c.pr_gain * delta[i] + rate[i];
      double sigma_shift = 0.0;
      bool damped_shift = false;
      status = decouple(Phi, c.shift, wi, c.eps, c.du, sigma_shift, damped_shift);
      if (status != SOLVE_OK) return status;
      c.wanted += c.du;
    }
  }
  return SOLVE_OK;
}

// lo, hi and values of [rates; positions; accelerations; twist] at coords after the twist command ``previous`` and
// the rate command ``last``.  Positions, h = q_max - q (and q - q_min): k h, with a braking curve min(k h, sqrt(c h))
// where h > 0; accelerations: last -+ a_max T.
void VelocityQp::fill(const double* coords, const double* previous, const double* last) {
  int k = 0;
  for (size_t i = 0; i < rate_rows.size(); ++i, ++k) lo[k] = -rate[i], hi[k] = rate[i], values[k] = wanted[rate_rows[i]];
  const bool braking = position_braking.size() > 0;
  for (size_t i = 0; i < position_rows.size(); ++i, ++k) {
    const double now = coords[position_coords[i]];
    const double up = position_upper[i] - now, down = now - position_lower[i];
    double upper = position_rate * up, lower = -(position_rate * down);
    if (braking) {  // CommandPositionRows.bounds: sqrt(c h) where h > 0
      const double c = position_braking[i];
      if (up > 0.0) upper = std::min(upper, std::sqrt(c * up));
      if (down > 0.0) lower = std::max(lower, -std::sqrt(c * down));
      if (lower > upper) std::swap(lower, upper);  // beyond a limit: never crossed (CommandPositionRows.bounds)
    }
    lo[k] = lower, hi[k] = upper, values[k] = wanted[position_rows[i]];
  }
  for (size_t i = 0; i < acceleration_rows.size(); ++i, ++k) {
    const int j = acceleration_rows[i];
    lo[k] = last[j] - acceleration_step[i], hi[k] = last[j] + acceleration_step[i], values[k] = wanted[j];
  }
  if (!has_twist) return;
  const double inf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 2; ++i, ++k) {  // TwistRows.bounds, velocity level
    const TwistAxis& axis = axes[i];
    const double v0 = previous[i];
    double dv_lo = -inf, dv_hi = inf;
    if (axis.change) {
      if (v0 > 0.0)
        dv_lo = axis.dec * dt, dv_hi = axis.acc * dt;
      else if (v0 < 0.0)
        dv_lo = axis.acc_rev * dt, dv_hi = axis.dec_rev * dt;
      else
        dv_lo = axis.acc_rev * dt, dv_hi = axis.acc * dt;
    }
    const double lower = std::max(axis.v_lo, v0 + dv_lo) + command_margin;
    const double upper = std::min(axis.v_hi, v0 + dv_hi) - command_margin;
    lo[k] = std::min(lower, upper), hi[k] = std::max(lower, upper);
    values[k] = twist_from_wheels(i, 0) * wanted[0] + twist_from_wheels(i, 1) * wanted[1];
  }
}

bool VelocityQp::within() const {
  return rows_within(values, lo, hi, ns, extra_now, extra_lower, n_extra, tolerance);
}

bool VelocityQp::free(const double* coords, const double* previous, const double* last, const double* em,
                      const double* el, int m_extra) {
  n_extra = m_extra;
  extra_matrix = Eigen::Map<const RowMatrixXd>(em, m_extra, n);
  extra_lower = Eigen::Map<const VectorXd>(el, m_extra);
  extra_now.noalias() = extra_matrix * wanted;
  fill(coords, previous, last);
  return within();
}

void VelocityQp::assemble(const double* phi_in, int m, double* hessian) {
  phi = Eigen::Map<const RowMatrixXd>(phi_in, m, n);
  Eigen::Map<RowMatrixXd> hm(hessian, n, n);
  hm.noalias() = phi.transpose() * task_weights.asDiagonal() * phi;
  hm.diagonal().array() += input_term;
  const int rows = ns + n_extra;
  a.setZero(rows, n);
  qp_lower.resize(rows);
  qp_upper.resize(rows);
  auto finite = [](double b) { return std::min(std::max(b, -1e30), 1e30); };
  int k = 0;
  for (int r : rate_rows) a(k++, r) = 1.0;
  for (int r : position_rows) a(k++, r) = 1.0;
  for (int r : acceleration_rows) a(k++, r) = 1.0;
  if (has_twist)
    for (int i = 0; i < 2; ++i, ++k) a(k, 0) = twist_from_wheels(i, 0), a(k, 1) = twist_from_wheels(i, 1);
  for (int i = 0; i < ns; ++i) qp_lower[i] = finite(lo[i] - values[i]), qp_upper[i] = finite(hi[i] - values[i]);
  for (int i = 0; i < n_extra; ++i) {
    a.row(ns + i) = extra_matrix.row(i);
    qp_lower[ns + i] = finite(extra_lower[i] - extra_now[i]), qp_upper[ns + i] = 1e30;
  }
}

bool VelocityQp::boxes() {
  box_lower.setConstant(n, -1e30);
  box_upper.setConstant(n, 1e30);
  for (size_t i = 0; i < unit_joints.size(); ++i) {
    const int j = unit_joints[i];
    box_lower[j] = std::max(box_lower[j], qp_lower[i]), box_upper[j] = std::min(box_upper[j], qp_upper[i]);
  }
  return (box_lower.array() <= box_upper.array()).all();
}

void VelocityQp::finish(const double* x_in, double* nu, double* twist, double* e, double* r, double* o,
                        double* violation, int* binding) {
  const Eigen::Map<const VectorXd> x(x_in, n);
  Eigen::Map<VectorXd> nu_out(nu, n);
  nu_out = wanted + x;
  for (int i = 0; i < 2; ++i) twist[i] = twist_from_wheels(i, 0) * nu_out[0] + twist_from_wheels(i, 1) * nu_out[1];
  *e = (phi.topRows(dims) * x).norm();
  *r = (phi.middleRows(dims, 2) * x).norm();
  *o = (phi.bottomRows(phi.rows() - dims - 2) * x).norm();
  const int rows = ns + n_extra;
  double worst = 0.0;
  int count = 0;
  for (int i = 0; i < rows; ++i) {
    if (i < ns && hard[i]) continue;  // LimitedInput counts the rows that may give way only
    const double value = a.row(i).dot(x);
    worst = std::max(worst, std::max(value - qp_upper[i], qp_lower[i] - value));
    if (i >= ns && value - qp_lower[i] <= tolerance * std::max(1.0, std::abs(qp_lower[i]))) ++count;
  }
  *violation = worst;
  *binding = count;
}

}  // namespace mobman_kernels
