// What the three translation units of the module _kernels share (kernels.cpp says what the module does):
//
//   kernels.cpp        the Python interface (pybind11): argument checks, result arrays, the module's contents
//   kernels_plant.cpp  the robot's Pinocchio model, its dynamics and output kinematics, and log3 / Jlog3 of SO(3)
//                      (the only one that includes Pinocchio's headers; its algorithms come from
//                      libpinocchio_default.so, see library.py)
//   kernels_law.cpp    the decoupling solve, Pr's detour, the orientation rows, the whole-body law, LimitedQp and the
//                      limited velocity law (Robot::velocity_law, VelocityQp; Eigen only)
//
// library.py compiles them one after the other and links them into one module: each alone needs a third of the
// memory the single file did.  Only Eigen's types cross from one to another (the Pinocchio model and data sit
// behind Plant), and all three are compiled with the same flags, so Eigen's alignment is the same in each.

#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "floor_grid.hpp"

namespace mobman_kernels {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Joint type codes; the Python side gets them by Pinocchio class name (JOINT_CODES, from joint_codes()).
enum JointCode {
  PLANAR = 0,
  RX = 1, RY = 2, RZ = 3,
  RUBX = 4, RUBY = 5, RUBZ = 6,
  PX = 7, PY = 8, PZ = 9,
  R_UNALIGNED = 10, RUB_UNALIGNED = 11, P_UNALIGNED = 12,
};

// Pinocchio's class name of each JointCode's joint (JointModel.shortname() in Python), in JointCode order.
std::vector<std::pair<std::string, int>> joint_codes();

// Results of decouple() and of Robot::whole_body (LAW_NOT_SET is the Python method's).
enum SolveStatus { SOLVE_OK = 0, NOT_FINITE = 1, SINGULAR = 2, EIGEN_FAILED = 3, LU_SINGULAR = 4, LAW_NOT_SET = 5 };

// DecouplingSolver.__call__ of mobman/control/linearizing.py for one right-hand side: with G = Phi W^-1 Phi^T =
// Q diag(g) Q^T and sigma^2 the smallest eigenvalue of Phi Phi^T,
//   u = W^-1 Phi^T Q diag(1 / (g + lambda^2)) Q^T w,  lambda^2 = eps^2 (1 - (sigma / eps)^2) if sigma < eps
// and LU for a square Phi (W = I) that needs no damping.  weight_inv may be NULL (W = I).  Returns a SolveStatus.
int decouple(const Eigen::Ref<const RowMatrixXd>& phi, const Eigen::Ref<const VectorXd>& w, const double* weight_inv,
             double eps, Eigen::Ref<VectorXd> u, double& sigma, bool& damped);

// An orientation task of mobman/core/orientation.py on the first output point's frame (the hand): its rows follow
// Pr's in the stacked outputs.
struct OrientationTask {
  int rows = 0;                                   // 0: none; 2: the tool axis ("axis"); 3: the whole rotation ("full")
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // a, the tool axis in the hand frame (unit)
  Eigen::Vector3d u1 = Eigen::Vector3d::UnitX(), u2 = Eigen::Vector3d::UnitY();  // U = (u1, u2), orthogonal to a
};

// The hand frame's rotation and angular motion (HandMotion of mobman/core/orientation.py, world axes), from the
// kinematic pass of Robot::outputs when an orientation task is set.
struct HandState {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // R
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();         // J_w v
  Eigen::Vector3d alpha = Eigen::Vector3d::Zero();         // alpha_0, the angular acceleration at v' = 0
  MatrixXd jac;                                            // J_w, (3, nv)
  MatrixXd phi;                                            // J_w S, (3, n_nu)
};

// The target orientation of one call: R_d (9 entries, row-major), omega_d, omega_d' (3 each), world axes.
struct OrientationTarget {
  const double* rotation = nullptr;
  const double* omega = nullptr;
  const double* omega_rate = nullptr;
};

// log3 and Jlog3 of Pinocchio (kernels_plant.cpp): e = log3(r), jlog = Jlog3(r).
void rotation_log(const Eigen::Matrix3d& r, Eigen::Vector3d& e, Eigen::Matrix3d& jlog);

// orientation_rows of mobman/core/orientation.py (kernels_law.cpp): for the task's k rows, e, e', the rows'
// Jacobian over v (k x nv, row-major), Phi_o (k x n_nu, row-major), Phidot_o nu and c_o.
void orientation_rows(const OrientationTask& task, const HandState& hand, const OrientationTarget& target,
                      double* e, double* e_rate, double* jac, double* phi, double* drift, double* target_rate);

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
  MatrixXd kp_o, kd_o;             // the orientation rows' gains, (k, k) for the Robot's task of k rows (0: none)
};

// An obstacle's floor shape for Pr's detour: a disc (centre, radius) or a rectangle (centre, half sizes, yaw).
struct FloorObstacle {
  bool disc = true;
  double cx = 0.0, cy = 0.0, radius = 0.0, hx = 0.0, hy = 0.0, cos_yaw = 1.0, sin_yaw = 0.0;
};

// The obstacles of Pr's detour, R of (C2) [m], each obstacle's body (mobman.control.detour.obstacle_groups) and
// their broad phase; the scratch is the candidates and each body's nearest piece of one call.
struct Detour {
  std::vector<FloorObstacle> obstacles;
  double radius = 0.0;
  std::vector<int> groups;
  int group_count = 0;
  mobman_grid::FloorGrid grid;
  mutable std::vector<int> candidates, touched;
  mutable std::vector<double> nearest;  // per body: D, ex, ey, rho (D = inf: none this call)
};

struct VelocityQp;

// Results of Robot::integrate and of the Python method Robot.integrate (UNBOUNDED is the latter's).
enum StepStatus { STEP_OK = 0, NOT_SPD = 1, UNBOUNDED = 2 };

// A robot's Pinocchio model and data, its output points' joints and placements, and the frame Jacobian's work
// array: defined, made and destroyed in kernels_plant.cpp only.
struct Plant;
struct PlantDeleter {
  void operator()(Plant* plant) const;
};
using PlantPtr = std::unique_ptr<Plant, PlantDeleter>;

// The robot's model from the arrays of its Python model, whose sizes make_robot (kernels.cpp) has checked.
// njoints counts the universe (joint 0 is skipped).  Per joint j >= 1: code[j] (JointCode), parent[j], hom[16 j..]
// (4x4 homogeneous placement, row-major), inertia[10 j..] = (mass, com xyz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz about the
// com), axis[3 j..] (unaligned joints only).  std::invalid_argument for a parent that is not an earlier joint, an
// unknown code, or a model whose (nq, nv) are not the expected ones; Pinocchio's own exceptions pass through.
PlantPtr build_plant(int njoints, const int* code, const int* parent, const double* hom, const double* inertia,
                     const double* axis, int nq_expected, int nv_expected);

// The robot: its plant, null-space basis S and work arrays.  The methods that call Pinocchio are in
// kernels_plant.cpp, whole_body in kernels_law.cpp.
struct Robot {
  PlantPtr plant;
  int nv = 0, nq = 0, n_nu = 0, njoints = 0;
  MatrixXd S, St;                 // (nv, n_nu) and its transpose
  std::vector<int> angle_v;       // coords entries that enter q as (cos, sin)
  std::vector<int> q_from;        // q[i] = [coords, cos(angles), sin(angles)][q_from[i]]
  // work arrays, allocated once
  VectorXd buf, q, v, h, rhs, nudot, x1, k1, k2, k3, k4;
  MatrixXd M, MS, H;
  Eigen::LLT<MatrixXd> llt;
  // output points (their joints and placements are the plant's) and their work arrays
  std::vector<int> point_dims;    // rows kept per point: x, y (and z)
  int n_out = 0;
  Eigen::Matrix<double, 6, Eigen::Dynamic> frame_jac;
  MatrixXd out_jac;
  VectorXd zero_v, a;
  // the orientation task on the first point's frame (rows 0: none), the hand's motion at the last outputs() call
  // (kept only with a task) and the rows' c_o
  OrientationTask orientation;
  HandState hand;
  VectorXd target_rate;
  // the whole-body law and its work arrays
  WholeBodyLaw law;
  VectorXd law_v, err, err_rate, w, u0;

  // gravity (3) and armature (nv) complete the model before its data are made
  Robot(PlantPtr built, const double* gravity, const double* armature, const double* s_rowmajor, int n_nu_,
        const int* angle_v_, int n_angles, const int* q_from_);

  // n points: parent joints, placements (4x4 homogeneous, row-major, 16 entries each), dims (2 or 3);
  // std::invalid_argument for a joint or dims out of range
  void set_points(int n, const int* joints, const double* hom, const int* dims);

  // the orientation task (task.rows 0: none); unsets the whole-body law, whose gains are made for its rows
  void set_orientation(const OrientationTask& task);

  // y (n_out), y' = J v, J (n_out x nv), Phi = J S (n_out x n_nu), Phidot nu = classical acceleration; with an
  // orientation task also the hand's motion (hand)
  void outputs(const double* q_in, const double* v_in, double* y, double* yd, double* jac, double* phi, double* acc);

  // outputs() and, with an orientation task and its target, the task's rows after the points' (y: e, y': e', J,
  // Phi, Phidot nu: Phidot_o nu; target_rate: c_o): the arrays have n_out + orientation.rows rows
  void stacked_outputs(const double* q_in, const double* v_in, const OrientationTarget* target, double* y, double* yd,
                       double* jac, double* phi, double* acc);

  // WholeBodyController.compute: outputs, commanded output acceleration (eq. 23 with Pr tracking the end
  // effector), null-space posture term, decoupling solve, tau = S^T rnea(q, v, S u).  With a ``detour``, Pr's
  // target is moved round its obstacles first (C3: Pr's commanded acceleration gains Kp_r delta + Kd_r delta';
  // v_cmd is reported without it) and |delta| goes to ``moved``.  With an orientation task, ``orientation`` is its
  // target: the task's rows follow Pr's (commanded -Kd_o e' - Kp_o e) in v_cmd and the outputs, which then have
  // n_out + orientation.rows rows.  Returns decouple()'s status.
  int whole_body(const double* q_in, const double* nu_in, const double* coords, const double* pos, const double* vel,
                 const double* accel, const OrientationTarget* orientation, double* tau, double* u_out,
                 double* vcmd_out, double* y, double* yd, double* jac, double* phi, double* acc, double* sigma,
                 int* damped_out, const Detour* detour, double* moved);

  // LimitedVelocityLaw.compute of mobman/control/velocity_qp.py up to its QP (constants in ``c``): the outputs at
  // (q, S nu), [v_e; v_r] for the integral z (velocity.py), nu* = Phi^# (w - Phi nu_0) + nu_0 with nu_0 = [0, 0,
  // K_n (q_pref - q_arm)] (the free law, into nu_out), and into c.wanted nu* on Pr's target moved round the
  // obstacles of ``detour`` (nu* + Phi^# [0; g delta + delta'], |delta| into ``moved``; nu* itself without).
  // Returns decouple()'s status.
  // With an orientation task, ``orientation`` is its target: the task's rows follow Pr's in w (c_o - K_o e) and the
  // outputs.
  int velocity_law(VelocityQp& c, const double* q_in, const double* nu_in, const double* coords, const double* pos,
                   const double* vel, const double* z, const OrientationTarget* orientation, double* y, double* yd,
                   double* jac, double* phi, double* acc, double* w_out, double* nu_out, double* sigma,
                   int* damped_out, const Detour* detour, double* moved);

  void reduced_rnea(const double* q_in, const double* v_in, const double* u_in, double* tau_out);

  // H = S^T M(q) S (seed eq. 15)
  void reduced_inertia(const double* q_in, double* out);

  void configuration(const double* coords);

  // M (upper and lower triangle) and h at (q, v)
  void mass_matrix_and_bias();

  // rate of the stacked state x = (coords, nu) for held torques tau; false if H is not SPD
  bool rate(const VectorXd& x, const Eigen::Map<const VectorXd>& tau, VectorXd& out);

  int integrate(double* x_io, const double* tau_in, double dt, int substeps);
};

// LimitedInput.apply of mobman/control/constrained.py around its QP solve (which stays with DAQP in Python): the
// bounds of the effort, rate, position and platform rows at the state, whether u* meets them and the clearance
// rows (within the tolerance), the QP's Hessian, rows and bounds when it does not, and u, tau, the tasks' relaxation,
// the largest soft violation and the binding clearance rows from the QP's delta = u - u*.  Row order, bounds and
// tolerance tests are those of the Python class.  Its methods are in kernels_law.cpp.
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
  void fill(const double* nu, const double* coords);

  bool within() const;

  // whether u* meets every row; keeps the state for assemble and finish
  bool free(const double* u, const double* tau, const double* nu, const double* coords, const double* em,
            const double* el, int m_extra);

  // the QP in delta = u - u*: Hessian Phi^T (2 W) Phi + 2 W_u I and rows [H effort rows; soft rows; clearance rows]
  // with their bounds (DAQP's +-1e30 for an absent side)
  void assemble(const double* h_in, const double* phi_in, int m);

  // u = u* + delta, tau = H u + (tau* - H u*) (effort rows clipped to their limits), |Phi_e delta|, |Phi_r delta|,
  // |Phi_o delta| (the orientation rows after Pr's; 0 without), the largest violation of a soft or clearance row and
  // how many clearance rows bind
  void finish(const double* x_in, double* u, double* tau, double* e, double* r, double* o, double* violation,
              int* binding);
};

// One axis of a base profile (AxisProfile of mobman/description/base_profile.py) as the velocity-level twist rows
// use it: the command's range [v_lo, v_hi] and, with ``change``, the change over one period after a command v0,
// [dec, acc] dt for v0 > 0, [acc_rev, dec_rev] dt for v0 < 0, [acc_rev, acc] dt at rest.
struct TwistAxis {
  double v_lo = -std::numeric_limits<double>::infinity(), v_hi = std::numeric_limits<double>::infinity();
  bool change = false;
  double dec = 0.0, acc = 0.0, acc_rev = 0.0, dec_rev = 0.0;
};

// LimitedVelocityLaw of mobman/control/velocity_qp.py around its QP solve (which stays with DAQP in Python): the
// velocity law's constants (Robot::velocity_law), the bounds of the command-rate, command-position (with their
// braking curves), command-acceleration and twist rows (mobman/control/rows/command_rates.py, command_positions.py,
// command_accelerations.py, twist.py) at the state, whether the wanted command meets them and the clearance rows
// given (within the tolerance), the QP's Hessian, rows and bounds when it does not, and nu, its twist, the tasks'
// relaxation, the largest violation of a row that may give way and the binding clearance rows from the QP's
// delta = nu - nu*.  Row order, bounds and tolerance tests are those of the Python classes.  Methods in
// kernels_law.cpp.
struct VelocityQp {
  int n = 0, nv = 0, dims = 0;
  // the velocity law (mobman/control/velocity.py)
  double k_e = 0.0, k_r = 0.0, f = 1.0, k_n = 0.0;  // K_e, K_r, f (PR_FEEDFORWARD), K_n [1/s]
  int orientation_rows = 0;                          // the orientation task's rows after Pr's (the Robot's task)
  double k_o = 0.0;                                  // K_o of those rows [1/s]
  double pr_gain = 0.0;                              // g of Pr's detour: f K_r + (1 - f) 2 K_r [1/s]
  VectorXd preferred;                                // the arm posture held in the null space
  std::vector<int> arm_coords;                       // coords entries of the arm joints
  std::vector<double> weight_inv;                    // W^-1 row-major, empty for W = I
  double eps = 0.0;                                  // damping threshold
  bool redundant = false;
  Eigen::Matrix2d twist_from_wheels = Eigen::Matrix2d::Zero();  // T: (v, omega) = T (w_r, w_l)
  // the rows
  std::vector<int> rate_rows, position_rows, position_coords;
  VectorXd rate, position_lower, position_upper;    // (1 - m) nud_max; the narrowed limits (+-inf: no side)
  double position_rate = 0.0;                        // k of the position barrier [1/s]
  VectorXd position_braking;                         // c = a / 2 per position row (empty: no braking curves)
  std::vector<int> acceleration_rows;                // the command-acceleration rows' joints
  VectorXd acceleration_step;                        // their a_max T [rad/s or m/s]
  bool has_twist = false;                            // the twist rows of a base profile
  TwistAxis axes[2];                                 // v, omega
  double dt = 0.0, command_margin = 0.0;             // the rows' period [s] and eps [m/s or rad/s]
  double tolerance = 1e-9;
  std::vector<char> hard;                            // per row before the clearances: HARD (never given way)
  std::vector<int> unit_joints;                      // the joint of each unit row (rates, positions, accelerations)
  VectorXd task_weights;                             // 2 W per output row
  double input_term = 0.0;                           // 2 W_u
  // work arrays and the state of the last call
  int ns = 0, n_extra = 0;
  VectorXd lo, hi, values, wanted, extra_now, extra_lower, w, u0, shift, du;
  RowMatrixXd extra_matrix, phi, a;
  VectorXd qp_lower, qp_upper, box_lower, box_upper;

  // lo, hi and values of [rates; positions; accelerations; twist] at coords after the twist command ``previous``
  // (v0, omega0) and the rate command ``last`` (n entries)
  void fill(const double* coords, const double* previous, const double* last);

  bool within() const;

  // whether c.wanted meets every row and the clearance rows em nu >= el (m_extra of them); keeps the state for
  // assemble and finish
  bool free(const double* coords, const double* previous, const double* last, const double* em, const double* el,
            int m_extra);

  // the QP in delta = nu - nu*: Hessian Phi^T (2 W) Phi + 2 W_u I (into hessian, n x n row-major) and rows [rates;
  // positions; accelerations; twist; clearances] with their bounds (DAQP's +-1e30 for an absent side)
  void assemble(const double* phi_in, int m, double* hessian);

  // after assemble: the unit rows (each bounds one joint's delta) merged into one box per joint, box_lower <= delta
  // <= box_upper (the largest lower and smallest upper bound on each joint, +-1e30 for none); false when a box is
  // empty.  With the other rows (twist, clearances: the last rows of a) the same feasible set as the rows'.
  bool boxes();

  // nu = nu* + delta, its twist T nu[:2], |Phi_e delta|, |Phi_r delta|, |Phi_o delta| (0 without orientation rows),
  // the largest violation of a row that is not HARD and how many clearance rows bind
  void finish(const double* x_in, double* nu, double* twist, double* e, double* r, double* o, double* violation,
              int* binding);
};

}  // namespace mobman_kernels
