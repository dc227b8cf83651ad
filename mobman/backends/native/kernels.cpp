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
// torque held over an RK4 step.  This file is the Python interface; the kernels are in kernels_plant.cpp (the
// model, dynamics and kinematics, on Pinocchio's algorithms from libpinocchio_default.so, the library of
// Pinocchio's own Python bindings) and kernels_law.cpp (the law's solves), declared in kernels.hpp.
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
//   Robot.set_orientation, Robot.whole_body_oriented   the hand's orientation task (mobman/core/orientation.py):
//                           its rows after Pr's in the outputs and the law, its target with the position's
//   Detour                  the obstacles Pr's target is moved round (C2-C4 of mobman/control/detour.py):
//                           Robot.whole_body(..., detour) is then the law on the moved target
//   Robot.reduced_inertia   H = S^T M(q) S
//   LimitedQp               LimitedInput.apply of mobman/control/constrained.py around its QP solve (DAQP)
//   VelocityQp, Robot.velocity_law   LimitedVelocityLaw.compute of mobman/control/velocity_qp.py around its QP solve:
//                           the velocity law, Pr's detour, the test of the rows and the QP's assembly in one call,
//                           VelocityQp.finish the command from DAQP's solution; Robot.velocity_law_oriented the same
//                           with the orientation task's rows
//   JOINT_CODES, AXIS_JOINT_CODES, StepStatus, SolveStatus   the constants the Python side needs
// Arrays go in as numpy arrays (converted to contiguous float64/int32 if they are not, sizes checked here) and
// come out as new numpy arrays written in place by the kernels.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels.hpp"

namespace {

using namespace mobman_kernels;
namespace py = pybind11;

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
using LongArray = py::array_t<int64_t, py::array::c_style | py::array::forcecast>;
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

// The robot's model from the arrays of its Python model.  njoints = codes.size() counts the universe (joint 0 is
// skipped).  Per joint j >= 1: codes[j] (JointCode), parents[j], placements[j] (4x4 homogeneous), inertias[j] =
// (mass, com xyz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz about the com), axes[j] (unaligned joints only).  S is (nv, n_nu);
// q[i] = [coords, cos(coords[angle_v]), sin(coords[angle_v])][q_from[i]].
std::unique_ptr<Robot> make_robot(const IntArray& codes, const IntArray& parents, const InArray& placements,
                                  const InArray& inertias, const InArray& axes, const InArray& gravity,
                                  const InArray& armature, const InArray& s_matrix, const IntArray& angle_v,
                                  const IntArray& q_from, int nq_expected, int nv_expected) {
  try {
    const int njoints = static_cast<int>(codes.size());
    const int* code = codes.data();
    const int* parent = entries(parents, njoints, "parents");
    const double* hom = entries(placements, 16 * njoints, "placements");
    const double* inertia = entries(inertias, 10 * njoints, "inertias");
    const double* axis = entries(axes, 3 * njoints, "axes");
    PlantPtr plant = build_plant(njoints, code, parent, hom, inertia, axis, nq_expected, nv_expected);
    const int nv = nv_expected, nq = nq_expected;  // the rebuilt model's
    const double* g = entries(gravity, 3, "gravity");
    const double* arm = entries(armature, nv, "armature");
    if (s_matrix.ndim() != 2) throw std::invalid_argument("S must be 2-D, got shape " + shape_of(s_matrix));
    const int n_nu = static_cast<int>(s_matrix.shape(1));
    const double* s = matrix(s_matrix, nv, n_nu, "S");
    const int n_angles = static_cast<int>(angle_v.size());
    const int* angles = angle_v.data();
    const int* from = entries(q_from, nq, "q_from");
    for (int k = 0; k < n_angles; ++k)
      if (angles[k] < 0 || angles[k] >= nv) throw std::invalid_argument("angle_v entry out of range");
    for (int i = 0; i < nq; ++i)
      if (from[i] < 0 || from[i] >= nv + 2 * n_angles) throw std::invalid_argument("q_from entry out of range");
    return std::make_unique<Robot>(std::move(plant), g, arm, s, n_nu, angles, n_angles, from);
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
  const double* hom = entries(placements, 16 * n, "placements");
  const int* dim = entries(dims, n, "dims");
  r.set_points(static_cast<int>(n), joints.data(), hom, dim);
}

py::tuple outputs(Robot& r, const InArray& q, const InArray& v) {
  const double* q_in = entries(q, r.nq, "q");
  const double* v_in = entries(v, r.nv, "v");
  if (r.point_dims.empty()) throw std::invalid_argument("the output points are not set (set_points)");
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
// With an orientation task (set_orientation first) of k rows, kp_o and kd_o: its gains, (k, k).
void set_whole_body_law(Robot& r, int dims, const InArray& kp, const InArray& kd, double posture_kp,
                        double posture_kd, const InArray& preferred, const IntArray& arm_coords,
                        const std::optional<InArray>& weight_inv, double eps, bool redundant,
                        double pr_feedforward, const std::optional<InArray>& kp_o,
                        const std::optional<InArray>& kd_o) {
  const int m = dims + 2, n_arm = r.n_nu - 2, k_o = r.orientation.rows;
  if ((dims != 2 && dims != 3) || r.n_out != m || r.point_dims.size() != 2 || r.point_dims[0] != dims ||
      r.point_dims[1] != 2)
    throw std::invalid_argument("the output points must be [end effector (" + std::to_string(dims) +
                                " rows), Pr (2 rows)]");
  const double* kp_in = entries(kp, m * m, "kp");
  const double* kd_in = entries(kd, m * m, "kd");
  const double* pref = entries(preferred, n_arm, "preferred_arm_q");
  const int* arm = entries(arm_coords, n_arm, "arm_coords");
  for (int k = 0; k < n_arm; ++k)
    if (arm[k] < 0 || arm[k] >= r.nv) throw std::invalid_argument("arm_coords entry out of range");
  const double* wi = weight_inv ? entries(*weight_inv, r.n_nu * r.n_nu, "weight_inv") : nullptr;
  if (k_o && !(kp_o && kd_o))
    throw std::invalid_argument("the orientation task's " + std::to_string(k_o) + " rows need their gains kp_o, kd_o");
  const double* kp_o_in = k_o ? entries(*kp_o, k_o * k_o, "kp_o") : nullptr;
  const double* kd_o_in = k_o ? entries(*kd_o, k_o * k_o, "kd_o") : nullptr;
  WholeBodyLaw& law = r.law;
  law.kp_o = Eigen::Map<const RowMatrixXd>(kp_o_in, k_o, k_o);
  law.kd_o = Eigen::Map<const RowMatrixXd>(kd_o_in, k_o, k_o);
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
  r.w.resize(m + k_o);
  r.u0.resize(n_arm);
}

// The orientation task on the first output point's frame: rows 0 (none), 2 ("axis") or 3 ("full"), the tool axis a
// (3) and U (3, 2), OrientationTask.tangent_axes().  It unsets the whole-body law (set it again with the task's
// gains); a VelocityQp must be made for the same rows.
void set_orientation(Robot& r, int rows, const InArray& axis, const InArray& tangent) {
  if (rows != 0 && rows != 2 && rows != 3)
    throw std::invalid_argument("orientation rows must be 0, 2 or 3, got " + std::to_string(rows));
  const double* a = entries(axis, 3, "tool_axis");
  const double* u = matrix(tangent, 3, 2, "tangent_axes");
  OrientationTask task;
  task.rows = rows;
  task.axis = Eigen::Vector3d(a[0], a[1], a[2]);
  task.u1 = Eigen::Vector3d(u[0], u[2], u[4]);
  task.u2 = Eigen::Vector3d(u[1], u[3], u[5]);
  r.set_orientation(task);
}

// The target orientation of one call: R_d (3x3, 9 entries), omega_d, omega_d' (3 each)
OrientationTarget orientation_target(const InArray& rotation, const InArray& angular_velocity,
                                     const InArray& angular_acceleration) {
  OrientationTarget target;
  target.rotation = entries(rotation, 9, "rotation");
  target.omega = entries(angular_velocity, 3, "angular_velocity");
  target.omega_rate = entries(angular_acceleration, 3, "angular_acceleration");
  return target;
}

// (R, omega, J_w S, J_w, alpha_0) of the hand at the last call (HandMotion's order)
py::tuple hand_tuple(const Robot& r) {
  OutArray rotation = matrix_out(3, 3), omega = vector_out(3), phi = matrix_out(3, r.n_nu), jac = matrix_out(3, r.nv),
           alpha = vector_out(3);
  Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(rotation.mutable_data()) = r.hand.rotation;
  Eigen::Map<Eigen::Vector3d>(omega.mutable_data()) = r.hand.omega;
  Eigen::Map<RowMatrixXd>(phi.mutable_data(), 3, r.n_nu) = r.hand.phi;
  Eigen::Map<RowMatrixXd>(jac.mutable_data(), 3, r.nv) = r.hand.jac;
  Eigen::Map<Eigen::Vector3d>(alpha.mutable_data()) = r.hand.alpha;
  return py::make_tuple(std::move(rotation), std::move(omega), std::move(phi), std::move(jac), std::move(alpha));
}

// One call of the whole-body law (set_whole_body_law first), m = dims + 2 outputs: (SolveStatus, sigma_min,
// (tau, u, v_cmd, (y, y', J, Phi, Phidot nu), sigma_min, damped), |delta|); the result is None for LAW_NOT_SET.
// With a ``detour`` (None: none), the law on Pr's target moved round its obstacles (|delta| 0 when none is near).
// whole_body_call is both whole_body and whole_body_oriented (``orientation``: the target, m = dims + 2 + k).
py::tuple whole_body_call(Robot& r, const InArray& q, const InArray& nu, const InArray& coords,
                          const InArray& position, const InArray& velocity, const InArray& acceleration,
                          const OrientationTarget* orientation, const Detour* detour) {
  const int d = r.law.dims, m = d + 2 + r.orientation.rows;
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
  const int status = r.whole_body(q_in, nu_in, coords_in, pos, vel, accel, orientation, tau.mutable_data(),
                                  u.mutable_data(), v_cmd.mutable_data(), y.mutable_data(), yd.mutable_data(),
                                  jac.mutable_data(), phi.mutable_data(), acc.mutable_data(), &sigma, &damped, detour,
                                  &moved);
  py::float_ sigma_py(sigma);
  py::tuple outs = py::make_tuple(std::move(y), std::move(yd), std::move(jac), std::move(phi), std::move(acc));
  return py::make_tuple(status, sigma_py,
                        py::make_tuple(std::move(tau), std::move(u), std::move(v_cmd), std::move(outs), sigma_py,
                                       damped != 0),
                        moved);
}

py::tuple whole_body(Robot& r, const InArray& q, const InArray& nu, const InArray& coords, const InArray& position,
                     const InArray& velocity, const InArray& acceleration, const Detour* detour) {
  if (!r.law.set) return py::make_tuple(static_cast<int>(LAW_NOT_SET), std::nan(""), py::none(), 0.0);
  if (r.orientation.rows)
    throw std::invalid_argument("the law holds an orientation task: whole_body_oriented takes its target");
  return whole_body_call(r, q, nu, coords, position, velocity, acceleration, nullptr, detour);
}

// whole_body with the orientation task's target R_d (3x3), omega_d, omega_d' (set_orientation, then
// set_whole_body_law): (SolveStatus, sigma_min, result, |delta|, hand) with m = dims + 2 + k outputs, the task's k
// rows after Pr's, and hand (R, omega, J_w S, J_w, alpha_0) (None for LAW_NOT_SET).
py::tuple whole_body_oriented(Robot& r, const InArray& q, const InArray& nu, const InArray& coords,
                              const InArray& position, const InArray& velocity, const InArray& acceleration,
                              const InArray& rotation, const InArray& angular_velocity,
                              const InArray& angular_acceleration, const Detour* detour) {
  if (!r.law.set) return py::make_tuple(static_cast<int>(LAW_NOT_SET), std::nan(""), py::none(), 0.0, py::none());
  if (!r.orientation.rows) throw std::invalid_argument("no orientation task is set (set_orientation)");
  const OrientationTarget target = orientation_target(rotation, angular_velocity, angular_acceleration);
  py::tuple result = whole_body_call(r, q, nu, coords, position, velocity, acceleration, &target, detour);
  return py::make_tuple(result[0], result[1], result[2], result[3], hand_tuple(r));
}

// entries of ``a``, each in [0, n)
std::vector<int> index_list(const IntArray& a, int n, const char* name) {
  std::vector<int> out(a.data(), a.data() + a.size());
  for (int i : out)
    if (i < 0 || i >= n) throw std::invalid_argument(std::string(name) + " entry out of range");
  return out;
}

// A Detour: one row (disc, cx, cy, radius, hx, hy, yaw) per obstacle's floor shape (disc 1: a disc of that
// radius; 0: a rectangle of half sizes hx, hy turned by yaw), R of (C2) [m], each obstacle's body (0, 1, ...) and
// the broad phase's arrays (mobman.core.distances.broad_phase.FloorGrid; cell 0: none).
Detour make_detour(const InArray& shapes, double radius, const IntArray& groups, double cell, const LongArray& keys,
                   const LongArray& starts, const LongArray& members, const LongArray& always) {
  if (shapes.ndim() != 2 || shapes.shape(1) != 7)
    throw std::invalid_argument("the detour's shapes must be (k, 7), got " + shape_of(shapes));
  if (!(radius >= 0.0 && std::isfinite(radius))) throw std::invalid_argument("the detour's radius must be >= 0");
  Detour detour;
  for (py::ssize_t k = 0; k < shapes.shape(0); ++k) {
    FloorObstacle o;
    o.disc = shapes.at(k, 0) != 0.0;
    o.cx = shapes.at(k, 1), o.cy = shapes.at(k, 2), o.radius = shapes.at(k, 3);
    o.hx = shapes.at(k, 4), o.hy = shapes.at(k, 5);
    o.cos_yaw = std::cos(shapes.at(k, 6)), o.sin_yaw = std::sin(shapes.at(k, 6));
    detour.obstacles.push_back(o);
  }
  detour.radius = radius;
  detour.groups = index_list(groups, static_cast<int>(shapes.shape(0)), "groups");
  if (detour.groups.size() != detour.obstacles.size())
    throw std::invalid_argument("the detour needs one group per obstacle");
  for (int g : detour.groups) detour.group_count = std::max(detour.group_count, g + 1);
  detour.nearest.assign(4 * detour.group_count, std::numeric_limits<double>::infinity());
  if (cell > 0.0) {
    detour.grid.active = true, detour.grid.cell = cell;
    auto copy = [](const LongArray& a) { return std::vector<int64_t>(a.data(), a.data() + a.size()); };
    detour.grid.keys = copy(keys), detour.grid.starts = copy(starts), detour.grid.members = copy(members);
    detour.grid.always = copy(always);
    if (detour.grid.starts.size() != detour.grid.keys.size() + 1)
      throw std::invalid_argument("the detour's grid needs one start per key, and one more");
  }
  return detour;
}

// H = S^T M(q) S, (n_nu, n_nu)
OutArray reduced_inertia(Robot& r, const InArray& q) {
  const double* q_in = entries(q, r.nq, "q");
  OutArray out = matrix_out(r.n_nu, r.n_nu);
  r.reduced_inertia(q_in, out.mutable_data());
  return out;
}

// LimitedQp from LimitedInput's constants (the rows' indices, bounds and rates; see mobman/control/constrained.py)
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
  if (c.task_weights.size() < dims + 2) throw std::invalid_argument("task_weights needs the end effector's and Pr's");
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

// The first QP's Hessian of LimitedInput's solve with the position strictly first (an orientation task's rows after
// Pr's; mobman.control.constrained.prioritized_delta): Phi_e^T (2 W_e) Phi_e + 2 W_u I, (n, n)
OutArray position_hessian(const RowMatrixXd& phi, const VectorXd& task_weights, int dims, double input_term) {
  const auto n = phi.cols();
  OutArray out = matrix_out(n, n);
  Eigen::Map<RowMatrixXd> h(out.mutable_data(), n, n);
  h.noalias() = phi.topRows(dims).transpose() * task_weights.head(dims).asDiagonal() * phi.topRows(dims);
  h.diagonal().array() += input_term;
  return out;
}

// (Hessian, A, upper, lower, sense, first) of the QP after a free() that returned False; H (n, n), Phi (m, n).  first:
// the position's Hessian (position_hessian) when Phi has orientation rows after Pr's, else None.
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
  py::object first = py::none();
  if (m > c.dims + 2) first = position_hessian(c.phi, c.task_weights, c.dims, c.input_term);
  return py::make_tuple(hessian, a, upper, lower, sense, first);
}

// (u, tau, |Phi_e delta|, |Phi_r delta|, violation, binding, |Phi_o delta|) for the QP's delta
py::tuple limited_finish(LimitedQp& c, const InArray& x) {
  OutArray u = vector_out(c.n), tau = vector_out(c.n);
  double e = 0.0, r = 0.0, o = 0.0, violation = 0.0;
  int binding = 0;
  c.finish(entries(x, c.n, "x"), u.mutable_data(), tau.mutable_data(), &e, &r, &o, &violation, &binding);
  return py::make_tuple(u, tau, e, r, violation, binding, o);
}

// VelocityQp from LimitedVelocityLaw's constants (mobman/backends/native/velocity_law.py says which is which);
// position_braking: None (no braking curves) or c per position row; twist_axes: None (no twist rows) or (2, 7) rows
// (v_lo, v_hi, change, dec, acc, acc_rev, dec_rev) for v and omega; hard: per row before the clearances, nonzero
// for a HARD row
VelocityQp make_velocity_qp(int n, int nv, int dims, double k_e, double k_r, double f, double k_n, double pr_gain,
                            const InArray& preferred, const IntArray& arm_coords,
                            const std::optional<InArray>& weight_inv, double eps, bool redundant,
                            const InArray& twist_from_wheels, const IntArray& rate_rows, const InArray& rate,
                            const IntArray& position_rows, const IntArray& position_coords,
                            const InArray& position_lower, const InArray& position_upper, double position_rate,
                            const std::optional<InArray>& position_braking, const IntArray& acceleration_rows,
                            const InArray& acceleration_step, const std::optional<InArray>& twist_axes, double dt,
                            double command_margin, double tolerance, const IntArray& hard,
                            const InArray& task_weights, double input_term, int orientation_rows, double k_o) {
  VelocityQp c;
  if (dims != 2 && dims != 3) throw std::invalid_argument("dims must be 2 or 3");
  if (n < 2) throw std::invalid_argument("n must count the two wheels");
  if (orientation_rows != 0 && orientation_rows != 2 && orientation_rows != 3)
    throw std::invalid_argument("orientation_rows must be 0, 2 or 3");
  const int n_arm = n - 2, m = dims + 2 + orientation_rows;
  c.n = n, c.nv = nv, c.dims = dims;
  c.k_e = k_e, c.k_r = k_r, c.f = f, c.k_n = k_n, c.pr_gain = pr_gain;
  c.orientation_rows = orientation_rows, c.k_o = k_o;
  c.preferred = vector_of(preferred, n_arm, "preferred_arm_q");
  c.arm_coords = index_list(arm_coords, nv, "arm_coords");
  if (static_cast<int>(c.arm_coords.size()) != n_arm) throw std::invalid_argument("arm_coords needs n - 2 entries");
  const double* wi = weight_inv ? matrix(*weight_inv, n, n, "weight_inv") : nullptr;
  c.weight_inv.assign(wi, wi ? wi + n * n : nullptr);
  c.eps = eps, c.redundant = redundant;
  c.twist_from_wheels = Eigen::Map<const Eigen::Matrix<double, 2, 2, Eigen::RowMajor>>(
      matrix(twist_from_wheels, 2, 2, "twist_from_wheels"));
  c.rate_rows = index_list(rate_rows, n, "rate_rows");
  c.rate = vector_of(rate, static_cast<py::ssize_t>(c.rate_rows.size()), "rate");
  c.position_rows = index_list(position_rows, n, "position_rows");
  c.position_coords = index_list(position_coords, nv, "position_coords");
  const auto n_positions = static_cast<py::ssize_t>(c.position_rows.size());
  if (static_cast<py::ssize_t>(c.position_coords.size()) != n_positions)
    throw std::invalid_argument("each position row needs its coordinate");
  c.position_lower = vector_of(position_lower, n_positions, "position_lower");
  c.position_upper = vector_of(position_upper, n_positions, "position_upper");
  c.position_rate = position_rate;
  if (position_braking) c.position_braking = vector_of(*position_braking, n_positions, "position_braking");
  c.acceleration_rows = index_list(acceleration_rows, n, "acceleration_rows");
  c.acceleration_step =
      vector_of(acceleration_step, static_cast<py::ssize_t>(c.acceleration_rows.size()), "acceleration_step");
  c.has_twist = twist_axes.has_value();
  if (c.has_twist) {
    const double* t = matrix(*twist_axes, 2, 7, "twist_axes");
    for (int i = 0; i < 2; ++i, t += 7) {
      TwistAxis& axis = c.axes[i];
      axis.v_lo = t[0], axis.v_hi = t[1], axis.change = t[2] != 0.0;
      axis.dec = t[3], axis.acc = t[4], axis.acc_rev = t[5], axis.dec_rev = t[6];
    }
  }
  c.dt = dt, c.command_margin = command_margin, c.tolerance = tolerance, c.input_term = input_term;
  c.task_weights = vector_of(task_weights, m, "task_weights");
  for (const std::vector<int>* rows : {&c.rate_rows, &c.position_rows, &c.acceleration_rows})
    c.unit_joints.insert(c.unit_joints.end(), rows->begin(), rows->end());
  c.ns = static_cast<int>(c.unit_joints.size()) + (c.has_twist ? 2 : 0);
  const int* h = entries(hard, c.ns, "hard");
  c.hard.assign(h, h + c.ns);
  c.lo.resize(c.ns), c.hi.resize(c.ns), c.values.resize(c.ns);
  c.w.resize(m), c.shift.resize(m), c.u0.resize(n_arm), c.du.resize(n), c.wanted.resize(n);
  return c;
}

// (A, upper, lower) of the last QP velocity_law formed, its rows unmerged: [rates; positions; accelerations; twist;
// clearances] (DAQP's +-1e30 for an absent side)
py::tuple velocity_rows(const VelocityQp& c) {
  if (c.phi.rows() != c.dims + 2 + c.orientation_rows)
    throw std::invalid_argument("rows before a velocity_law that formed the QP");
  const py::ssize_t rows = c.a.rows();
  OutArray a = matrix_out(rows, c.n), upper = vector_out(rows), lower = vector_out(rows);
  Eigen::Map<RowMatrixXd>(a.mutable_data(), rows, c.n) = c.a;
  Eigen::Map<VectorXd>(upper.mutable_data(), rows) = c.qp_upper;
  Eigen::Map<VectorXd>(lower.mutable_data(), rows) = c.qp_lower;
  return py::make_tuple(std::move(a), std::move(upper), std::move(lower));
}

// One period of the limited velocity law up to DAQP (kernels.hpp, Robot::velocity_law and VelocityQp::free):
// (SolveStatus, sigma_min, result) with result None for a failed solve, else (nu*, T nu*[:2], [v_e; v_r], (y, y', J,
// Phi, Phidot nu), damped, nu wanted, its twist, |delta|, qp): qp None when the wanted command meets every row,
// else (Hessian, A, upper, lower, boxed, first) of the QP in delta with the unit rows merged (VelocityQp::boxes):
// upper and lower are [the boxes (n); the bounds of A's rows, the twist and clearance rows], boxed false when a box
// is empty (VelocityQp.rows gives the QP's rows unmerged), first None.  With orientation rows, A, upper and lower are
// the QP's rows unmerged (those of VelocityQp.rows), boxed false, and first the position's Hessian
// (position_hessian).  previous: the twist rows' last command (v0, omega0); last_command: the acceleration rows' last
// rate command (n); clearance rows extra_matrix nu >= extra_lower, (k, n) and (k,).
py::tuple velocity_law_call(Robot& r, VelocityQp& c, const InArray& q, const InArray& nu, const InArray& coords,
                            const InArray& position, const InArray& velocity, const InArray& pr_integral,
                            const InArray& previous, const InArray& last_command, const InArray& extra_matrix,
                            const InArray& extra_lower, const OrientationTarget* orientation, const Detour* detour) {
  const int d = c.dims, m = d + 2 + c.orientation_rows, n = r.n_nu;
  if (c.n != n || c.nv != r.nv) throw std::invalid_argument("the VelocityQp is for another robot");
  if (r.n_out != d + 2)
    throw std::invalid_argument("the output points must be [end effector (dims rows), Pr (2 rows)]");
  if (c.orientation_rows != r.orientation.rows)
    throw std::invalid_argument("the VelocityQp has " + std::to_string(c.orientation_rows) +
                                " orientation rows, the robot's task " + std::to_string(r.orientation.rows));
  const double* q_in = entries(q, r.nq, "q");
  const double* nu_in = entries(nu, n, "nu");
  const double* coords_in = entries(coords, r.nv, "coords");
  const double* pos = entries(position, d, "position");
  const double* vel = entries(velocity, d, "velocity");
  const double* z = entries(pr_integral, 2, "pr_integral");
  const double* prev = entries(previous, 2, "previous");
  const double* last = entries(last_command, n, "last_command");
  const py::ssize_t k = extra_lower.size();
  const double* em = entries(extra_matrix, k * n, "extra_matrix");
  OutArray nu_free = vector_out(n), w = vector_out(m), y = vector_out(m), yd = vector_out(m), acc = vector_out(m),
           jac = matrix_out(m, r.nv), phi = matrix_out(m, n), twist_free = vector_out(2);
  double sigma = 0.0, moved = 0.0;
  int damped = 0;
  const int status = r.velocity_law(c, q_in, nu_in, coords_in, pos, vel, z, orientation, y.mutable_data(),
                                    yd.mutable_data(), jac.mutable_data(), phi.mutable_data(), acc.mutable_data(),
                                    w.mutable_data(), nu_free.mutable_data(), &sigma, &damped, detour, &moved);
  py::float_ sigma_py(sigma);
  if (status != SOLVE_OK) return py::make_tuple(status, sigma_py, py::none());
  const Eigen::Matrix2d& t = c.twist_from_wheels;
  double* tf = twist_free.mutable_data();
  const double* u = nu_free.data();
  for (int i = 0; i < 2; ++i) tf[i] = t(i, 0) * u[0] + t(i, 1) * u[1];
  py::object wanted = nu_free, twist_wanted = twist_free;
  if (moved > 0.0) {
    OutArray nu_w = vector_out(n), tw = vector_out(2);
    Eigen::Map<VectorXd>(nu_w.mutable_data(), n) = c.wanted;
    double* twd = tw.mutable_data();
    for (int i = 0; i < 2; ++i) twd[i] = t(i, 0) * c.wanted[0] + t(i, 1) * c.wanted[1];
    wanted = std::move(nu_w), twist_wanted = std::move(tw);
  }
  py::object qp = py::none();
  if (!c.free(coords_in, prev, last, em, extra_lower.data(), static_cast<int>(k))) {
    OutArray hessian = matrix_out(n, n);
    c.assemble(phi.data(), m, hessian.mutable_data());
    if (c.orientation_rows) {  // the position first: the reference's two solves on the rows unmerged
      py::tuple rows = velocity_rows(c);
      qp = py::make_tuple(std::move(hessian), rows[0], rows[1], rows[2], false,
                          position_hessian(c.phi, c.task_weights, c.dims, c.input_term));
    } else {
      const bool boxed = c.boxes();
      const auto units = static_cast<py::ssize_t>(c.unit_joints.size()), rows = c.a.rows() - units;
      OutArray a = matrix_out(rows, n), upper = vector_out(n + rows), lower = vector_out(n + rows);
      Eigen::Map<RowMatrixXd>(a.mutable_data(), rows, n) = c.a.bottomRows(rows);
      Eigen::Map<VectorXd> up(upper.mutable_data(), n + rows), lo(lower.mutable_data(), n + rows);
      up.head(n) = c.box_upper, up.tail(rows) = c.qp_upper.tail(rows);
      lo.head(n) = c.box_lower, lo.tail(rows) = c.qp_lower.tail(rows);
      qp = py::make_tuple(std::move(hessian), std::move(a), std::move(upper), std::move(lower), boxed, py::none());
    }
  }
  py::tuple outs = py::make_tuple(std::move(y), std::move(yd), std::move(jac), std::move(phi), std::move(acc));
  return py::make_tuple(status, sigma_py,
                        py::make_tuple(std::move(nu_free), std::move(twist_free), std::move(w), std::move(outs),
                                       damped != 0, wanted, twist_wanted, moved, qp));
}

py::tuple velocity_law(Robot& r, VelocityQp& c, const InArray& q, const InArray& nu, const InArray& coords,
                       const InArray& position, const InArray& velocity, const InArray& pr_integral,
                       const InArray& previous, const InArray& last_command, const InArray& extra_matrix,
                       const InArray& extra_lower, const Detour* detour) {
  return velocity_law_call(r, c, q, nu, coords, position, velocity, pr_integral, previous, last_command, extra_matrix,
                           extra_lower, nullptr, detour);
}

// velocity_law with the orientation task's target R_d (3x3), omega_d, omega_d' (the VelocityQp made for the task's
// k rows): (SolveStatus, sigma_min, result, hand), the task's rows after Pr's in w and the outputs, hand (R, omega,
// J_w S, J_w, alpha_0).
py::tuple velocity_law_oriented(Robot& r, VelocityQp& c, const InArray& q, const InArray& nu, const InArray& coords,
                                const InArray& position, const InArray& velocity, const InArray& pr_integral,
                                const InArray& previous, const InArray& last_command, const InArray& extra_matrix,
                                const InArray& extra_lower, const InArray& rotation,
                                const InArray& angular_velocity, const InArray& angular_acceleration,
                                const Detour* detour) {
  if (!r.orientation.rows) throw std::invalid_argument("no orientation task is set (set_orientation)");
  const OrientationTarget target = orientation_target(rotation, angular_velocity, angular_acceleration);
  py::tuple result = velocity_law_call(r, c, q, nu, coords, position, velocity, pr_integral, previous, last_command,
                                       extra_matrix, extra_lower, &target, detour);
  return py::make_tuple(result[0], result[1], result[2], hand_tuple(r));
}

// (nu, twist, |Phi_e delta|, |Phi_r delta|, violation, binding, |Phi_o delta|) for the QP's delta (after a
// velocity_law whose qp was not None)
py::tuple velocity_finish(VelocityQp& c, const InArray& x) {
  if (c.phi.rows() != c.dims + 2 + c.orientation_rows)
    throw std::invalid_argument("finish before a velocity_law that formed the QP");
  OutArray nu = vector_out(c.n), twist = vector_out(2);
  double e = 0.0, r = 0.0, o = 0.0, violation = 0.0;
  int binding = 0;
  c.finish(entries(x, c.n, "x"), nu.mutable_data(), twist.mutable_data(), &e, &r, &o, &violation, &binding);
  return py::make_tuple(std::move(nu), std::move(twist), e, r, violation, binding, o);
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
  for (const auto& [name, code] : joint_codes()) codes[py::str(name)] = code;
  m.attr("JOINT_CODES") = codes;
  m.attr("AXIS_JOINT_CODES") = py::make_tuple(static_cast<int>(R_UNALIGNED), static_cast<int>(RUB_UNALIGNED),
                                              static_cast<int>(P_UNALIGNED));

  using py::arg;
  py::class_<Detour>(m, "Detour", py::module_local(), "The obstacles Pr's target is moved round, and R [m]")
      .def(py::init(&make_detour), arg("shapes"), arg("radius"), arg("groups"), arg("cell"), arg("keys"),
           arg("starts"), arg("members"), arg("always"));
  py::class_<LimitedQp>(m, "LimitedQp", py::module_local(), "LimitedInput.apply around its QP solve")
      .def(py::init(&make_limited_qp), arg("n"), arg("nv"), arg("dims"), arg("effort_rows"), arg("effort"),
           arg("rate_rows"), arg("rate"), arg("horizon"), arg("upper_rows"), arg("upper"), arg("upper_coords"),
           arg("lower_rows"), arg("lower"), arg("lower_coords"), arg("k2"), arg("two_k"), arg("platform"),
           arg("platform_rate"), arg("platform_hi_at_rest"), arg("tolerance"), arg("task_weights"),
           arg("input_term"))
      .def("free", &limited_free, arg("u"), arg("tau"), arg("nu"), arg("coords"), arg("extra_matrix"),
           arg("extra_lower"), "whether u* meets every row")
      .def("assemble", &limited_assemble, arg("H"), arg("phi"), "(Hessian, A, upper, lower, sense, first)")
      .def("finish", &limited_finish, arg("x"), "(u, tau, |Phi_e x|, |Phi_r x|, violation, binding, |Phi_o x|)");
  py::class_<VelocityQp>(m, "VelocityQp", py::module_local(), "LimitedVelocityLaw.compute around its QP solve")
      .def(py::init(&make_velocity_qp), arg("n"), arg("nv"), arg("dims"), arg("k_e"), arg("k_r"), arg("f"),
           arg("k_n"), arg("pr_gain"), arg("preferred_arm_q"), arg("arm_coords"), arg("weight_inv").none(true),
           arg("eps"), arg("redundant"), arg("twist_from_wheels"), arg("rate_rows"), arg("rate"),
           arg("position_rows"), arg("position_coords"), arg("position_lower"), arg("position_upper"),
           arg("position_rate"), arg("position_braking").none(true), arg("acceleration_rows"),
           arg("acceleration_step"), arg("twist_axes").none(true), arg("dt"), arg("command_margin"),
           arg("tolerance"), arg("hard"), arg("task_weights"), arg("input_term"), arg("orientation_rows") = 0,
           arg("k_o") = 0.0)
      .def("rows", &velocity_rows, "(A, upper, lower) of the last QP, its rows unmerged")
      .def("finish", &velocity_finish, arg("x"),
           "(nu, twist, |Phi_e x|, |Phi_r x|, violation, binding, |Phi_o x|)");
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
           arg("redundant"), arg("pr_feedforward") = 1.0, arg("kp_o").none(true) = py::none(),
           arg("kd_o").none(true) = py::none())
      .def("set_orientation", &set_orientation, arg("rows"), arg("tool_axis"), arg("tangent_axes"),
           "the orientation task on the first point's frame (rows 0: none, 2: tool axis, 3: full rotation)")
      .def("whole_body", &whole_body, arg("q"), arg("nu"), arg("coords"), arg("position"), arg("velocity"),
           arg("acceleration"), arg("detour").none(true) = nullptr,
           "(SolveStatus, sigma_min, (tau, u, v_cmd, (y, y', J, Phi, Phidot nu), sigma, damped), |delta|)")
      .def("whole_body_oriented", &whole_body_oriented, arg("q"), arg("nu"), arg("coords"), arg("position"),
           arg("velocity"), arg("acceleration"), arg("rotation"), arg("angular_velocity"),
           arg("angular_acceleration"), arg("detour").none(true) = nullptr,
           "(SolveStatus, sigma_min, (tau, u, v_cmd, (y, y', J, Phi, Phidot nu), sigma, damped), |delta|, "
           "(R, omega, J_w S, J_w, alpha_0))")
      .def("reduced_inertia", &reduced_inertia, arg("q"), "H = S^T M(q) S")
      .def("velocity_law", &velocity_law, arg("qp"), arg("q"), arg("nu"), arg("coords"), arg("position"),
           arg("velocity"), arg("pr_integral"), arg("previous"), arg("last_command"), arg("extra_matrix"),
           arg("extra_lower"), arg("detour").none(true) = nullptr,
           "(SolveStatus, sigma_min, (nu*, twist, w, outputs, damped, nu wanted, its twist, |delta|, qp or None))")
      .def("velocity_law_oriented", &velocity_law_oriented, arg("qp"), arg("q"), arg("nu"), arg("coords"),
           arg("position"), arg("velocity"), arg("pr_integral"), arg("previous"), arg("last_command"),
           arg("extra_matrix"), arg("extra_lower"), arg("rotation"), arg("angular_velocity"),
           arg("angular_acceleration"), arg("detour").none(true) = nullptr,
           "velocity_law with the orientation task's target: (SolveStatus, sigma_min, result, (R, omega, J_w S, J_w, "
           "alpha_0))");
}
