// The robot's Pinocchio model, its reduced dynamics and output kinematics (the Robot methods of kernels.hpp but
// whole_body).  Pinocchio's algorithms (forwardKinematics, computeJointJacobians, getFrameJacobian,
// getFrameClassicalAcceleration, rnea, crba, nonLinearEffects) and Model's and Data's constructors are declared
// here as explicit instantiations (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION, which library.py defines as
// Pinocchio's CMake export does for its users) and linked from libpinocchio_default.so, the library Pinocchio's
// Python bindings load, rather than compiled here; they are called for the argument types that library
// instantiates them for (Eigen::Ref of the vectors, which Pinocchio's wrappers make themselves but crba's).

#include "kernels.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>  // log3, Jlog3

#ifndef PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
#error "kernels_plant.cpp links Pinocchio's algorithms: define PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"
#endif

namespace mobman_kernels {

using pinocchio::Data;
using pinocchio::Inertia;
using pinocchio::Model;
using pinocchio::SE3;

namespace {

struct Point {
  pinocchio::JointIndex joint;
  SE3 placement;  // in the parent joint's frame
  int dims;       // rows kept: x, y (and z)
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

SE3 placement_at(const double* hom16) {
  Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> hom(hom16);
  return SE3(Eigen::Matrix3d(hom.topLeftCorner<3, 3>()), Eigen::Vector3d(hom.topRightCorner<3, 1>()));
}

}  // namespace

struct Plant {
  Model model;
  Data data;                  // made by Robot's constructor once the model is complete
  std::vector<Point> points;  // the output points
};

void PlantDeleter::operator()(Plant* plant) const { delete plant; }

template <class J>
static std::pair<std::string, int> joint_code(JointCode code) {
  return {J::classname(), static_cast<int>(code)};
}

std::vector<std::pair<std::string, int>> joint_codes() {
  return {
      joint_code<pinocchio::JointModelPlanar>(PLANAR),
      joint_code<pinocchio::JointModelRX>(RX),
      joint_code<pinocchio::JointModelRY>(RY),
      joint_code<pinocchio::JointModelRZ>(RZ),
      joint_code<pinocchio::JointModelRUBX>(RUBX),
      joint_code<pinocchio::JointModelRUBY>(RUBY),
      joint_code<pinocchio::JointModelRUBZ>(RUBZ),
      joint_code<pinocchio::JointModelPX>(PX),
      joint_code<pinocchio::JointModelPY>(PY),
      joint_code<pinocchio::JointModelPZ>(PZ),
      joint_code<pinocchio::JointModelRevoluteUnaligned>(R_UNALIGNED),
      joint_code<pinocchio::JointModelRevoluteUnboundedUnaligned>(RUB_UNALIGNED),
      joint_code<pinocchio::JointModelPrismaticUnaligned>(P_UNALIGNED),
  };
}

PlantPtr build_plant(int njoints, const int* code, const int* parent, const double* hom, const double* inertia,
                     const double* axis, int nq_expected, int nv_expected) {
  PlantPtr plant(new Plant);
  Model& model = plant->model;
  for (int j = 1; j < njoints; ++j) {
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
  return plant;
}

Robot::Robot(PlantPtr built, const double* gravity, const double* armature, const double* s_rowmajor, int n_nu_,
             const int* angle_v_, int n_angles, const int* q_from_)
    : plant(std::move(built)), nv(plant->model.nv), nq(plant->model.nq), n_nu(n_nu_), njoints(plant->model.njoints),
      angle_v(angle_v_, angle_v_ + n_angles), q_from(q_from_, q_from_ + nq) {
  Model& model = plant->model;
  model.gravity.linear(Eigen::Vector3d(gravity[0], gravity[1], gravity[2]));
  model.armature = Eigen::Map<const VectorXd>(armature, nv);
  plant->data = Data(model);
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
  frame_jac = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, nv);
  zero_v = VectorXd::Zero(nv);
  a.resize(nv);
}

void Robot::set_points(int n, const int* joint, const double* hom, const int* dim) {
  std::vector<Point> pts;
  std::vector<int> dims;
  int rows = 0;
  for (int i = 0; i < n; ++i) {
    if (joint[i] < 0 || joint[i] >= njoints || (dim[i] != 2 && dim[i] != 3))
      throw std::invalid_argument("point " + std::to_string(i) + ": joint " + std::to_string(joint[i]) +
                                  " or dims " + std::to_string(dim[i]) + " out of range");
    pts.push_back({static_cast<pinocchio::JointIndex>(joint[i]), placement_at(hom + 16 * i), dim[i]});
    dims.push_back(dim[i]);
    rows += dim[i];
  }
  plant->points = std::move(pts);
  point_dims = std::move(dims);
  n_out = rows;
  out_jac = MatrixXd::Zero(rows, nv);
  law.set = false;  // the law's points are gone
}

void Robot::set_orientation(const OrientationTask& task) {
  orientation = task;
  hand.jac = MatrixXd::Zero(3, nv);
  hand.phi = MatrixXd::Zero(3, n_nu);
  target_rate = VectorXd::Zero(task.rows);
  law.set = false;  // the law's gains are made for the task's rows
}

void rotation_log(const Eigen::Matrix3d& r, Eigen::Vector3d& e, Eigen::Matrix3d& jlog) {
  double theta = 0.0;
  e = pinocchio::log3(r, theta);  // as pinocchio.Jlog3(R) in Python: log3, then Jlog3(theta, log)
  pinocchio::Jlog3(theta, e, jlog);
}

// y (n_out), y' = J v, J (n_out x nv), Phi = J S (n_out x n_nu), Phidot nu = classical acceleration
void Robot::outputs(const double* q_in, const double* v_in, double* y, double* yd, double* jac, double* phi,
                    double* acc) {
  q = Eigen::Map<const VectorXd>(q_in, nq);
  v = Eigen::Map<const VectorXd>(v_in, nv);
  pinocchio::forwardKinematics(plant->model, plant->data, q, v, zero_v);
  pinocchio::computeJointJacobians(plant->model, plant->data);  // reuses the placements just computed
  int row = 0;
  for (const Point& p : plant->points) {
    const SE3 world = plant->data.oMi[p.joint] * p.placement;
    frame_jac.setZero();
    pinocchio::getFrameJacobian(plant->model, plant->data, p.joint, p.placement, pinocchio::LOCAL_WORLD_ALIGNED,
                                frame_jac);
    const auto classical = pinocchio::getFrameClassicalAcceleration(plant->model, plant->data, p.joint, p.placement,
                                                                      pinocchio::LOCAL_WORLD_ALIGNED);
    for (int k = 0; k < p.dims; ++k) {
      y[row + k] = world.translation()[k];
      acc[row + k] = classical.linear()[k];
      out_jac.row(row + k) = frame_jac.row(k);
    }
    if (row == 0 && orientation.rows) {  // the hand: the first point's frame (OutputMap.evaluate's hand_motion)
      hand.rotation = world.rotation();
      hand.jac = frame_jac.bottomRows<3>();
      hand.omega.noalias() = hand.jac * v;
      hand.phi.noalias() = hand.jac * S;
      hand.alpha = classical.angular();
    }
    row += p.dims;
  }
  Eigen::Map<RowMatrixXd>(jac, n_out, nv) = out_jac;
  Eigen::Map<VectorXd>(yd, n_out).noalias() = out_jac * v;
  Eigen::Map<RowMatrixXd>(phi, n_out, n_nu).noalias() = out_jac * S;
}

void Robot::reduced_rnea(const double* q_in, const double* v_in, const double* u_in, double* tau_out) {
  q = Eigen::Map<const VectorXd>(q_in, nq);
  v = Eigen::Map<const VectorXd>(v_in, nv);
  a.noalias() = S * Eigen::Map<const VectorXd>(u_in, n_nu);
  pinocchio::rnea(plant->model, plant->data, q, v, a);
  Eigen::Map<VectorXd>(tau_out, n_nu).noalias() = St * plant->data.tau;
}

// H = S^T M(q) S (seed eq. 15)
void Robot::reduced_inertia(const double* q_in, double* out) {
  q = Eigen::Map<const VectorXd>(q_in, nq);
  Data& data = plant->data;
  pinocchio::crba(plant->model, data, Eigen::Ref<const VectorXd>(q));
  data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
  MS.noalias() = data.M * S;
  Eigen::Map<RowMatrixXd>(out, n_nu, n_nu).noalias() = St * MS;
}

void Robot::configuration(const double* coords) {
  const int na = static_cast<int>(angle_v.size());
  for (int i = 0; i < nv; ++i) buf[i] = coords[i];
  for (int k = 0; k < na; ++k) {
    const double a = coords[angle_v[k]];
    buf[nv + k] = std::cos(a);
    buf[nv + na + k] = std::sin(a);
  }
  for (int i = 0; i < nq; ++i) q[i] = buf[q_from[i]];
}

void Robot::mass_matrix_and_bias() {
  Data& data = plant->data;
  pinocchio::crba(plant->model, data, Eigen::Ref<const VectorXd>(q));
  data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
  M = data.M;
  h = pinocchio::nonLinearEffects(plant->model, data, q, v);
}

// rate of the stacked state x = (coords, nu) for held torques tau; false if H is not SPD
bool Robot::rate(const VectorXd& x, const Eigen::Map<const VectorXd>& tau, VectorXd& out) {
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

int Robot::integrate(double* x_io, const double* tau_in, double dt, int substeps) {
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

}  // namespace mobman_kernels
