// mobman's compiled distances: DistanceModel.evaluate of mobman/core/distances.py in one call.
//
// The Python side (mobman/backends/native/distances.py) hands over what DistanceModel prepared: the collision parts
// (their joint, placement, shape and bounding sphere), the obstacles (their coal shape and placement, prism and
// floor shape), the footprint, the pairs and their reaches.  Each call then takes the kinematics Pinocchio left in
// its Data (the joint placements oMi, data.J and data.dJ of computeJointJacobiansTimeVariation, read through NumPy
// views of that memory bound once) and v, and returns every pair within its influence distance with
//
//   d,  witness points p_a, p_b,  unit normal n (A to B),
//   J_d = n^T (J_pb - J_pa)                       (nv,)
//   drift = n^T (a_pb - a_pa) at zero joint acceleration
//
// and, with a vertex band, the vertex pairs of each polytope part near an obstacle (point to prism, closed form)
//
// computed as mobman/core/distances.py computes them (the same prefilters, the same pair order, the same closed
// forms for the footprint, coal's GJK for the other pairs), pinned by tests/test_native_distances.py.  A coal pair
// last measured beyond its influence is not measured again while its parts cannot have come closer than that
// (PairCache below): the pairs found are the same, with fewer GJK calls from one control period to the next.
//
// coal is its C++ library, libcoal.so of the pin wheel's prefix, the one its Python bindings use.  This file is
// compiled without -march=native: its Eigen types then have the alignment coal was built with (objects coal
// allocates are freed here).
//
// Python interface (pybind11, module _distances):
//   Distances(nv, supports, influence, arm_influence, gjk_tolerance, footprint_vertices, footprint_radius,
//             vertex_band, vertex_separation)
//   Distances.add_part      one collision part (joint, placement, shape, bounding sphere, polytope vertices)
//   Distances.add_obstacle  one obstacle (coal shape, prism, floor shape)
//   Distances.set_pairs     the arm and torso parts near obstacles and the self pairs, with their reaches
//   Distances.bind          the kinematics every call reads (views of the memory Pinocchio updates)
//   Distances.evaluate      the pairs at the bound oMi, J, dJ and at v
//   Distances.rows          the same pairs as the clearance rows (C1) of mobman/control/clearance.py:
//                           J_d S u >= -drift - 2 k J_d S nu - k^2 (d - d_m), with d_m, 2 k, k^2 per pair kind

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "floor_grid.hpp"

#include <coal/collision_data.h>
#include <coal/distance.h>
#include <coal/shape/convex.h>
#include <coal/shape/geometric_shapes.h>

namespace {

namespace py = pybind11;
using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;
using InArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using ColumnArray = py::array_t<double, py::array::f_style | py::array::forcecast>;
using IntArray = py::array_t<int, py::array::c_style | py::array::forcecast>;
using LongArray = py::array_t<int64_t, py::array::c_style | py::array::forcecast>;
using OutArray = py::array_t<double>;

enum PairKind { FOOTPRINT = 0, OBSTACLE = 1, SELF = 2, VERTEX = 3 };
enum ShapeKind { BOX = 0, SPHERE = 1, CYLINDER = 2, CONVEX = 3 };

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string shape_of(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t k = 0; k < a.ndim(); ++k) s += (k ? ", " : "") + std::to_string(a.shape(k));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

template <class T, int Flags>
const T* sized(const py::array_t<T, Flags>& a, py::ssize_t n, const char* name) {
  if (a.size() != n)
    throw std::invalid_argument(std::string(name) + " must have " + std::to_string(n) + " entries, got shape " +
                                shape_of(a));
  return a.data();
}

// a rigid placement: p_W = R p + t
struct Placement {
  Matrix3d R = Matrix3d::Identity();
  Vector3d t = Vector3d::Zero();
};

Placement placement_from(const double* hom16) {  // 4x4 homogeneous, row-major
  Placement p;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) p.R(i, j) = hom16[4 * i + j];
    p.t(i) = hom16[4 * i + 3];
  }
  return p;
}

struct Part {
  int joint;
  Placement in_joint;                          // the shape's frame in its joint's frame
  std::shared_ptr<coal::CollisionGeometry> shape;
  Vector3d sphere_centre;                      // bounding sphere, in the joint frame [m]
  double sphere_radius;
  std::vector<Vector3d> vertices;              // a polytope's vertices in the joint frame (vertex pairs) [m]
};

// A coal pair's last GJK distance and the pose of B's joint relative to A's (W for an obstacle) when it was taken.
// The points of B's part lie within its bounding sphere (centre c, radius r, in its joint frame), so when that pose
// turns from R0 to R1 and moves from t0 to t1, no point of the part moves by more than
//   |R1 - R0|_2 r + |(R1 - R0) c + t1 - t0|,   |R1 - R0|_2 = 2 sin(theta / 2) = sqrt(3 - tr(R0^T R1)),
// and the distance cannot have fallen by more than that.  A pair last measured beyond the influence by more than
// this bound (and kCacheSlack) is beyond it still and needs no GJK call: the pairs found are the same.
struct PairCache {
  double distance = -std::numeric_limits<double>::infinity();
  Matrix3d R = Matrix3d::Identity();
  Vector3d t = Vector3d::Zero();
};

// covers GJK's tolerance on the cached distance and the rounding of the bound [m]
constexpr double kCacheSlack = 1e-6;

// a 2-D convex polygon (counter-clockwise) grown by a radius, with its outward edge normals
struct FloorShape {
  std::vector<Vector2d> vertices;
  double radius = 0.0;
};

struct Obstacle {
  std::shared_ptr<coal::CollisionGeometry> shape;
  coal::Transform3s placement;
  Vector3d prism_centre;   // mid-height, in W [m]
  Matrix3d prism_axes;     // the prism's axes in W as columns
  Vector3d prism_half;     // half lengths [m] (a cylinder: 0, 0, half height)
  double prism_radius;     // a cylinder's radius, a box's 0 [m]
  FloorShape floor;
};

// one measured pair before its Jacobian (the _Witness of distances.py)
struct Witness {
  int kind, index_a, index_b, vertex, joint_a, joint_b;
  double distance;
  Vector3d point_a, point_b, normal, material_a;
};

// ------------------------------------------------------------------------------------------ 2-D closed forms
// (_segment_point, _edge_normals and _core_distance of distances.py)
Vector2d segment_point(const Vector2d& a, const Vector2d& b, const Vector2d& p) {
  const Vector2d ab = b - a;
  const double den = ab.dot(ab);
  const double t = den == 0.0 ? 0.0 : std::min(1.0, std::max(0.0, (p - a).dot(ab) / den));
  return a + t * ab;
}

std::vector<Vector2d> edge_normals(const std::vector<Vector2d>& v) {
  std::vector<Vector2d> out;
  const size_t n = v.size();
  if (n == 1) return out;
  const size_t edges = n == 2 ? 1 : n;
  for (size_t i = 0; i < edges; ++i) {
    const Vector2d e = v[(i + 1) % n] - v[i];
    out.push_back(Vector2d(e.y(), -e.x()) / std::hypot(e.y(), -e.x()));
  }
  if (n == 2) out.push_back(-out[0]);
  return out;
}

struct CoreDistance {
  double distance;
  Vector2d witness_a, witness_b, normal;
};

CoreDistance core_distance(const std::vector<Vector2d>& pa, const std::vector<Vector2d>& pb) {
  double best_sep = -kInf;
  CoreDistance best{0.0, Vector2d::Zero(), Vector2d::Zero(), Vector2d(1.0, 0.0)};
  for (int side = 0; side < 2; ++side) {
    const auto& own = side == 0 ? pa : pb;
    const auto& other = side == 0 ? pb : pa;
    const double sign = side == 0 ? 1.0 : -1.0;
    for (const Vector2d& n : edge_normals(own)) {
      size_t k = 0;
      double low = other[0].dot(n);
      for (size_t i = 1; i < other.size(); ++i)
        if (other[i].dot(n) < low) low = other[i].dot(n), k = i;
      double high = -kInf;
      for (const Vector2d& p : own) high = std::max(high, p.dot(n));
      const double sep = low - high;
      if (sep > best_sep) {
        best_sep = sep;
        const Vector2d deep = other[k];
        best.witness_a = sign > 0 ? Vector2d(deep - sep * n) : deep;
        best.witness_b = sign > 0 ? deep : Vector2d(deep - sep * n);
        best.normal = sign * n;
      }
    }
  }
  if (best_sep <= 0.0 && best_sep > -kInf) {
    best.distance = best_sep;
    return best;
  }
  double d = kInf;
  Vector2d wa = pa[0], wb = pb[0];
  for (int side = 0; side < 2; ++side) {
    const auto& own = side == 0 ? pa : pb;
    const auto& other = side == 0 ? pb : pa;
    for (const Vector2d& p : other) {
      for (size_t i = 0; i < own.size(); ++i) {
        const Vector2d c = segment_point(own[i], own[(i + 1) % own.size()], p);
        const double dist = std::hypot(p.x() - c.x(), p.y() - c.y());
        if (dist < d) {
          d = dist;
          wa = side == 0 ? c : p;
          wb = side == 0 ? p : c;
        }
      }
    }
  }
  const Vector2d n = d > 0.0 ? Vector2d((wb - wa) / d) : Vector2d(1.0, 0.0);
  return {d, wa, wb, n};
}

// ------------------------------------------------------------------------------------------ the model
class Distances {
 public:
  // vertex_band < 0: no vertex pairs
  Distances(int nv, const InArray& supports, double influence, double arm_influence, double gjk_tolerance,
            const InArray& footprint_vertices, double footprint_radius, double vertex_band, double vertex_separation)
      : nv_(nv), influence_(influence), arm_influence_(arm_influence), footprint_radius_(footprint_radius),
        vertex_band_(vertex_band), vertex_separation2_(vertex_separation * vertex_separation) {
    if (nv <= 0) throw std::invalid_argument("nv must be positive");
    if (supports.ndim() != 2 || supports.shape(1) != nv)
      throw std::invalid_argument("supports must have shape (njoints, nv), got " + shape_of(supports));
    njoints_ = static_cast<int>(supports.shape(0));
    supports_.assign(supports.data(), supports.data() + supports.size());
    if (footprint_vertices.ndim() != 2 || footprint_vertices.shape(1) != 2 || footprint_vertices.shape(0) < 1)
      throw std::invalid_argument("footprint_vertices must have shape (N, 2), got " + shape_of(footprint_vertices));
    for (py::ssize_t i = 0; i < footprint_vertices.shape(0); ++i)
      footprint_.push_back(Vector2d(footprint_vertices.at(i, 0), footprint_vertices.at(i, 1)));
    request_.gjk_tolerance = gjk_tolerance;
  }

  // kind: ShapeKind; size: a box's full lengths, a sphere's (radius, 0, 0), a cylinder's (radius, full length, 0);
  // points (K, 3): a convex part's vertices in its own frame (its hull is rebuilt from them by coal's qhull);
  // vertices (V, 3): a polytope part's vertices in the joint frame, for its vertex pairs (none: no vertex pairs)
  void add_part(int joint, const InArray& placement, int kind, const InArray& size, const InArray& points,
                const InArray& sphere_centre, double sphere_radius, const InArray& vertices) {
    if (joint < 0 || joint >= njoints_) throw std::invalid_argument("part joint out of range");
    const double* s = sized(size, 3, "size");
    std::shared_ptr<coal::CollisionGeometry> shape;
    switch (kind) {
      case BOX: shape = std::make_shared<coal::Box>(s[0], s[1], s[2]); break;
      case SPHERE: shape = std::make_shared<coal::Sphere>(s[0]); break;
      case CYLINDER: shape = std::make_shared<coal::Cylinder>(s[0], s[1]); break;
      case CONVEX: shape = convex_hull(points); break;
      default: throw std::invalid_argument("unknown shape kind " + std::to_string(kind));
    }
    const double* c = sized(sphere_centre, 3, "sphere_centre");
    if (vertices.size() % 3) throw std::invalid_argument("vertices must have shape (V, 3), got " + shape_of(vertices));
    std::vector<Vector3d> corners;
    for (py::ssize_t i = 0; i < vertices.size() / 3; ++i)
      corners.push_back(Vector3d(vertices.data()[3 * i], vertices.data()[3 * i + 1], vertices.data()[3 * i + 2]));
    parts_.push_back({joint, placement_from(sized(placement, 16, "placement")), shape, Vector3d(c[0], c[1], c[2]),
                      sphere_radius, std::move(corners)});
  }

  // kind: 0 a cylinder (size: radius, height), 1 a box (size: x, y and z lengths); placement: the coal shape's;
  // prism: centre (3), axes (3 x 3, row-major), half lengths (3), radius (1); floor: vertices (N, 2) and radius
  void add_obstacle(int kind, const InArray& size, const InArray& placement, const InArray& prism,
                    const InArray& floor_vertices, double floor_radius) {
    const double* s = sized(size, 3, "size");
    Obstacle o;
    if (kind == 0)
      o.shape = std::make_shared<coal::Cylinder>(s[0], s[1]);
    else if (kind == 1)
      o.shape = std::make_shared<coal::Box>(s[0], s[1], s[2]);
    else
      throw std::invalid_argument("unknown obstacle kind " + std::to_string(kind));
    const Placement p = placement_from(sized(placement, 16, "placement"));
    o.placement = coal::Transform3s(p.R, p.t);
    const double* m = sized(prism, 16, "prism");
    o.prism_centre = Vector3d(m[0], m[1], m[2]);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) o.prism_axes(i, j) = m[3 + 3 * i + j];
    o.prism_half = Vector3d(m[12], m[13], m[14]);
    o.prism_radius = m[15];
    if (floor_vertices.ndim() != 2 || floor_vertices.shape(1) != 2 || floor_vertices.shape(0) < 1)
      throw std::invalid_argument("floor_vertices must have shape (N, 2), got " + shape_of(floor_vertices));
    for (py::ssize_t i = 0; i < floor_vertices.shape(0); ++i)
      o.floor.vertices.push_back(Vector2d(floor_vertices.at(i, 0), floor_vertices.at(i, 1)));
    o.floor.radius = floor_radius;
    obstacles_.push_back(std::move(o));
  }

  // the obstacles' broad phase (mobman.core.distances.broad_phase.FloorGrid's arrays) and the reaches of
  // DistanceModel._near: the footprint's about the platform's origin, and the near parts' largest [m]
  void set_grid(double cell, const LongArray& keys, const LongArray& starts, const LongArray& members,
                const LongArray& always, double footprint_reach, double arm_reach) {
    auto copy = [](const LongArray& a) { return std::vector<int64_t>(a.data(), a.data() + a.size()); };
    if (!(cell > 0.0)) throw std::invalid_argument("the grid's cell must be > 0");
    grid_.active = true, grid_.cell = cell;
    grid_.keys = copy(keys), grid_.starts = copy(starts), grid_.members = copy(members), grid_.always = copy(always);
    if (grid_.starts.size() != grid_.keys.size() + 1)
      throw std::invalid_argument("the grid needs one start per key, and one more");
    for (int64_t k : grid_.members)
      if (k < 0 || k >= static_cast<int64_t>(obstacles_.size())) throw std::invalid_argument("grid member out of range");
    for (int64_t k : grid_.always)
      if (k < 0 || k >= static_cast<int64_t>(obstacles_.size())) throw std::invalid_argument("grid member out of range");
    footprint_reach_ = footprint_reach, arm_reach_ = arm_reach;
  }

  // near (M,): the parts measured against the obstacles, near_reach (M,): their reach [m]; self (S, 2) the self
  // pairs, self_reach2 (S,): the squared reach of their bounding spheres' centres [m^2]
  void set_pairs(const IntArray& near, const InArray& near_reach, const IntArray& self, const InArray& self_reach2) {
    const py::ssize_t m = near.size(), n_self = self_reach2.size();
    const int* ids = near.data();
    const double* reach = sized(near_reach, m, "near_reach");
    const int* pairs = sized(self, 2 * n_self, "self");
    const double* reach2 = self_reach2.data();
    near_.assign(ids, ids + m);
    near_reach_.assign(reach, reach + m);
    self_.clear();
    for (py::ssize_t k = 0; k < n_self; ++k) self_.push_back({pairs[2 * k], pairs[2 * k + 1]});
    self_reach2_.assign(reach2, reach2 + n_self);
    for (int i : near_)
      if (i < 0 || i >= static_cast<int>(parts_.size())) throw std::invalid_argument("near part out of range");
    for (const auto& p : self_)
      for (int i : p)
        if (i < 0 || i >= static_cast<int>(parts_.size())) throw std::invalid_argument("self part out of range");
    placed_.assign(parts_.size(), 0);
    transforms_.assign(parts_.size(), coal::Transform3s());
    centres_.assign(parts_.size(), Vector3d::Zero());
    self_cache_.assign(self_.size(), PairCache());
    obstacle_cache_.clear();
  }

  // The kinematics every call reads, kept by reference: oMi (njoints, 12), each joint's placement in W as R
  // (column-major) then t, C-contiguous; J and dJ (6, nv), Fortran-contiguous; all float64 views of the memory
  // Pinocchio updates in place (no copy is made: other layouts are refused)
  void bind(const py::array& omi, const py::array& jac, const py::array& jac_rate) {
    const auto is_doubles = [](const py::array& a) { return a.dtype().is(py::dtype::of<double>()); };
    if (!is_doubles(omi) || !(omi.flags() & py::array::c_style) || omi.size() != 12 * njoints_)
      throw std::invalid_argument("oMi must be a C-contiguous float64 (njoints, 12) array, got " + shape_of(omi));
    for (const py::array* a : {&jac, &jac_rate})
      if (!is_doubles(*a) || !(a->flags() & py::array::f_style) || a->size() != 6 * nv_)
        throw std::invalid_argument("J and dJ must be Fortran-contiguous float64 (6, nv) arrays, got " +
                                    shape_of(*a));
    bound_ = {omi, jac, jac_rate};
    placements_ = static_cast<const double*>(omi.data());
    j_ = static_cast<const double*>(jac.data());
    dj_ = static_cast<const double*>(jac_rate.data());
  }

  // the pairs at the bound kinematics and v (nv,)
  py::tuple evaluate(const InArray& v) {
    const double* vel = sized(v, nv_, "v");
    const int skipped = find();
    return finish(j_, dj_, vel, skipped);
  }

  // The rows (C1) of the pairs at the bound kinematics and v = S nu: (codes (m, 4) of kind, a, b, vertex; J_d S
  // (m, n_nu); lower (m,); d - d_m (m,); skipped).  S: (nv, n_nu); constants: (4, 3), d_m, 2 k and k^2 of each
  // pair kind.
  py::tuple rows(const InArray& v, const InArray& nu, const InArray& s_matrix, const InArray& constants) {
    const double *j = j_, *dj = dj_;
    const double* vel = sized(v, nv_, "v");
    if (s_matrix.ndim() != 2 || s_matrix.shape(0) != nv_)
      throw std::invalid_argument("S must be (nv, n_nu), got " + shape_of(s_matrix));
    const py::ssize_t n_nu = s_matrix.shape(1);
    const double* inputs = sized(nu, n_nu, "nu");
    const double* c = sized(constants, 12, "constants");
    const int skipped = find();
    const py::ssize_t m = static_cast<py::ssize_t>(found_.size());
    IntArray codes({m, py::ssize_t(4)});
    OutArray matrix({m, n_nu}), lower(m), headroom(m);
    int* code = codes.mutable_data();
    double *out = matrix.mutable_data(), *low = lower.mutable_data(), *head = headroom.mutable_data();
    jd_.assign(static_cast<size_t>(nv_), 0.0);
    const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> s(
        s_matrix.data(), nv_, n_nu);
    const Eigen::Map<const Eigen::VectorXd> nu_map(inputs, n_nu);
    for (py::ssize_t k = 0; k < m; ++k) {
      const Witness& w = found_[k];
      code[4 * k] = w.kind, code[4 * k + 1] = w.index_a, code[4 * k + 2] = w.index_b, code[4 * k + 3] = w.vertex;
      std::fill(jd_.begin(), jd_.end(), 0.0);
      const double drift = pair_row(w, j, dj, vel, jd_.data());
      Eigen::Map<Eigen::RowVectorXd> row(out + k * n_nu, n_nu);
      row.noalias() = Eigen::Map<const Eigen::RowVectorXd>(jd_.data(), nv_) * s;
      const double* kc = c + 3 * w.kind;  // d_m, 2 k, k^2 of the pair's kind
      head[k] = w.distance - kc[0];
      low[k] = -drift - kc[1] * row.dot(nu_map) - kc[2] * head[k];
    }
    return py::make_tuple(codes, matrix, lower, headroom, skipped);
  }

 private:
  // the pairs within influence at the joint placements oMi into found_; returns the pairs the prefilters skipped
  int find() {
    const double* placements = placements_;
    if (placed_.size() != parts_.size()) throw std::invalid_argument("set_pairs was not called");
    if (!placements) throw std::invalid_argument("bind was not called");
    joints_.resize(njoints_);
    for (int k = 0; k < njoints_; ++k) {
      const double* p = placements + 12 * k;
      joints_[k].R = Eigen::Map<const Matrix3d>(p);
      joints_[k].t = Vector3d(p[9], p[10], p[11]);
    }
    for (size_t i = 0; i < parts_.size(); ++i) {
      const Placement& jp = joints_[parts_[i].joint];
      centres_[i] = jp.R * parts_[i].sphere_centre + jp.t;
      placed_[i] = 0;
    }
    found_.clear();
    near_obstacles();
    int skipped = 0;
    footprint_pairs();
    skipped += obstacle_pairs();
    skipped += self_pairs();
    return skipped;
  }

  // DistanceModel._near: the obstacles the footprint or a near part may be near, into candidates_
  void near_obstacles() {
    if (!grid_.active) {
      if (candidates_.size() != obstacles_.size()) {
        candidates_.resize(obstacles_.size());
        for (size_t k = 0; k < candidates_.size(); ++k) candidates_[k] = static_cast<int>(k);
      }
      return;
    }
    const Vector3d& origin = joints_[1].t;
    const double r = footprint_reach_;
    double lo_x = origin.x() - r, lo_y = origin.y() - r, hi_x = origin.x() + r, hi_y = origin.y() + r;
    if (!near_.empty()) {
      double cx0 = centres_[near_[0]].x(), cy0 = centres_[near_[0]].y(), cx1 = cx0, cy1 = cy0;
      for (int i : near_) {
        const Vector3d& c = centres_[i];
        cx0 = std::min(cx0, c.x()), cy0 = std::min(cy0, c.y()), cx1 = std::max(cx1, c.x()), cy1 = std::max(cy1, c.y());
      }
      const double a = arm_reach_;
      lo_x = std::min(lo_x, cx0 - a), lo_y = std::min(lo_y, cy0 - a);
      hi_x = std::max(hi_x, cx1 + a), hi_y = std::max(hi_y, cy1 + a);
    }
    grid_.near(lo_x, lo_y, hi_x, hi_y, candidates_);
  }

  static std::shared_ptr<coal::CollisionGeometry> convex_hull(const InArray& points) {
    if (points.ndim() != 2 || points.shape(1) != 3 || points.shape(0) < 4)
      throw std::invalid_argument("a convex part needs (K >= 4, 3) points, got " + shape_of(points));
    auto pts = std::make_shared<std::vector<coal::Vec3s>>();
    for (py::ssize_t i = 0; i < points.shape(0); ++i)
      pts->push_back(coal::Vec3s(points.at(i, 0), points.at(i, 1), points.at(i, 2)));
    coal::ConvexBase* hull = coal::ConvexBase::convexHull(pts, static_cast<unsigned int>(pts->size()), false, "Qt");
    if (!hull) throw std::invalid_argument("coal could not build the convex hull of a part");
    return std::shared_ptr<coal::CollisionGeometry>(hull);
  }

  const coal::Transform3s& transform(int i) {
    if (!placed_[i]) {
      const Placement& jp = joints_[parts_[i].joint];
      const Placement& pp = parts_[i].in_joint;
      transforms_[i].setTransform(Matrix3d(jp.R * pp.R), Vector3d(jp.R * pp.t + jp.t));
      placed_[i] = 1;
    }
    return transforms_[i];
  }

  // whether a pair of ``cache`` is beyond ``influence`` still at the relative pose (R1, t1) of B's part (``part``)
  static bool still_beyond(const PairCache& cache, const Matrix3d& R1, const Vector3d& t1, const Part& part,
                           double influence) {
    if (!(cache.distance > influence + kCacheSlack)) return false;
    const double turn = std::sqrt(std::max(3.0 - (cache.R.transpose() * R1).trace(), 0.0));
    const double shift = ((R1 - cache.R) * part.sphere_centre + (t1 - cache.t)).norm();
    return cache.distance - turn * part.sphere_radius - shift > influence + kCacheSlack;
  }

  // coal's signed distance of parts or obstacles, and its witness points and normal (_coal_witness); whether the
  // pair is within the influence (the distance goes to last_distance_)
  bool coal_pair(int kind, int a, int b, int joint_a, int joint_b, const coal::CollisionGeometry* s1,
                 const coal::Transform3s& t1, const coal::CollisionGeometry* s2, const coal::Transform3s& t2,
                 double influence) {
    result_.clear();
    const double d = coal::distance(s1, t1, s2, t2, request_, result_);
    last_distance_ = d;
    if (!(d <= influence)) return false;
    const Vector3d p1 = result_.nearest_points[0], p2 = result_.nearest_points[1];
    const Vector3d gap = p2 - p1;
    const double length = gap.norm();
    Vector3d n = length > 1e-9 && d > 0.0 ? Vector3d(gap / length) : Vector3d(result_.normal);
    n /= n.norm();
    found_.push_back({kind, a, b, -1, joint_a, joint_b, d, p1, p2, n, p1});
    return true;
  }

  // the vertex pairs of part i against obstacle k, after their pair (the last one found): _vertex_pairs
  void vertex_pairs(int i, int k) {
    const Witness pair = found_.back();
    const Part& part = parts_[i];
    const Obstacle& o = obstacles_[k];
    const Placement& jp = joints_[part.joint];
    // the vertices go into the prism's axes in one transform (joint frame to prism axes)
    const Matrix3d to_prism = o.prism_axes.transpose() * jp.R;
    const Vector3d offset = o.prism_axes.transpose() * (jp.t - o.prism_centre);
    for (size_t v = 0; v < part.vertices.size(); ++v) {
      const PrismPoint w = prism_local(to_prism * part.vertices[v] + offset, o);
      if (!(w.distance > 0.0 && w.distance <= pair.distance + vertex_band_)) continue;
      const Vector3d p = jp.R * part.vertices[v] + jp.t;
      if (!((p - pair.point_a).squaredNorm() > vertex_separation2_)) continue;
      Vector3d gap(std::copysign(w.outside.x(), w.local.x()), std::copysign(w.outside.y(), w.local.y()),
                   std::copysign(w.outside.z(), w.local.z()));  // from the nearest point to p, in the prism's axes
      const double scale = w.planar > 0.0 ? w.floor / w.planar : 0.0;
      gap.x() *= scale, gap.y() *= scale;
      const Vector3d nearest = o.prism_axes * (w.local - gap) + o.prism_centre;
      const Vector3d normal = -(o.prism_axes * gap) / w.distance;
      found_.push_back({VERTEX, i, k, static_cast<int>(v), part.joint, 0, w.distance, p, nearest, normal, p});
    }
  }

  void footprint_pairs() {
    if (obstacles_.empty()) return;
    const Placement& platform = joints_[1];
    std::vector<Vector2d> verts;
    for (const Vector2d& v : footprint_) {
      const Vector3d w = platform.R.leftCols<2>() * v + platform.t;
      verts.push_back(Vector2d(w.x(), w.y()));
    }
    for (int k : candidates_) {
      const FloorShape& shape = obstacles_[k].floor;
      const CoreDistance c = core_distance(verts, shape.vertices);
      const double d = c.distance - footprint_radius_ - shape.radius;
      if (!(d <= influence_)) continue;
      const Vector2d pa = c.witness_a + footprint_radius_ * c.normal, pb = c.witness_b - shape.radius * c.normal;
      found_.push_back({FOOTPRINT, -1, static_cast<int>(k), -1, 1, 0, d, Vector3d(pa.x(), pa.y(), 0.0),
                        Vector3d(pb.x(), pb.y(), 0.0), Vector3d(c.normal.x(), c.normal.y(), 0.0),
                        Vector3d(c.witness_a.x(), c.witness_a.y(), 0.0)});
    }
  }

  // a point in W against an obstacle's prism (_prism_outside and _prism_distances)
  struct PrismPoint {
    Vector3d local;    // in the prism's axes about its centre [m]
    Vector3d outside;  // max(|local| - half, 0) [m]
    double planar;     // |(outside.x, outside.y)| [m]
    double floor;      // how far outside the prism in the floor plane [m]
    double distance;   // to the prism, 0 inside [m]
  };

  // a point given in the prism's axes about its centre (square roots rather than std::hypot: the vertex pairs
  // call this for every vertex of a part, and hypot's care for overflow costs several times as much)
  static PrismPoint prism_local(const Vector3d& local, const Obstacle& o) {
    PrismPoint w;
    w.local = local;
    w.outside = (local.cwiseAbs() - o.prism_half).cwiseMax(0.0);
    w.planar = std::sqrt(w.outside.x() * w.outside.x() + w.outside.y() * w.outside.y());
    w.floor = std::max(w.planar - o.prism_radius, 0.0);
    w.distance = std::sqrt(w.floor * w.floor + w.outside.z() * w.outside.z());
    return w;
  }

  static PrismPoint prism_point(const Vector3d& p, const Obstacle& o) {
    return prism_local(o.prism_axes.transpose() * (p - o.prism_centre), o);
  }

  int obstacle_pairs() {
    if (obstacles_.empty() || near_.empty()) return 0;
    if (obstacle_cache_.size() != obstacles_.size() * near_.size())  // obstacles added since set_pairs
      obstacle_cache_.assign(obstacles_.size() * near_.size(), PairCache());
    int near_count = 0;
    for (int k : candidates_) {
      const Obstacle& o = obstacles_[k];
      for (size_t m = 0; m < near_.size(); ++m) {
        const int i = near_[m];
        if (!(prism_point(centres_[i], o).distance <= near_reach_[m])) continue;
        ++near_count;
        PairCache& cache = obstacle_cache_[k * near_.size() + m];
        const Placement& jp = joints_[parts_[i].joint];
        if (still_beyond(cache, jp.R, jp.t, parts_[i], arm_influence_)) continue;
        const bool within = coal_pair(OBSTACLE, i, static_cast<int>(k), parts_[i].joint, 0, parts_[i].shape.get(),
                                      transform(i), o.shape.get(), o.placement, arm_influence_);
        cache = {last_distance_, jp.R, jp.t};
        if (within && vertex_band_ >= 0.0 && !parts_[i].vertices.empty()) vertex_pairs(i, static_cast<int>(k));
      }
    }
    return static_cast<int>(obstacles_.size() * near_.size()) - near_count;
  }

  int self_pairs() {
    int near_count = 0;
    for (size_t k = 0; k < self_.size(); ++k) {
      const auto& pr = self_[k];
      if (!((centres_[pr[0]] - centres_[pr[1]]).squaredNorm() <= self_reach2_[k])) continue;
      ++near_count;
      const Part& a = parts_[pr[0]];
      const Part& b = parts_[pr[1]];
      const Placement &ja = joints_[a.joint], &jb = joints_[b.joint];
      const Matrix3d rel_r = ja.R.transpose() * jb.R;  // B's joint in A's
      const Vector3d rel_t = ja.R.transpose() * (jb.t - ja.t);
      PairCache& cache = self_cache_[k];
      if (still_beyond(cache, rel_r, rel_t, b, arm_influence_)) continue;
      coal_pair(SELF, pr[0], pr[1], a.joint, b.joint, a.shape.get(), transform(pr[0]), b.shape.get(),
                transform(pr[1]), arm_influence_);
      cache = {last_distance_, rel_r, rel_t};
    }
    return static_cast<int>(self_.size()) - near_count;
  }

  // the spatial velocity (v0, w) and acceleration at zero joint acceleration (a0, alpha) in W at W's origin of
  // joint j's body: (J * supports[j]) v and (dJ * supports[j]) v
  void body_motion(int joint, const double* j, const double* dj, const double* v, double* motion) const {
    std::fill(motion, motion + 12, 0.0);
    const double* mask = supports_.data() + static_cast<size_t>(joint) * nv_;
    for (int c = 0; c < nv_; ++c) {
      const double vc = mask[c] * v[c];
      if (vc == 0.0) continue;
      for (int r = 0; r < 6; ++r) {
        motion[r] += j[6 * c + r] * vc;
        motion[6 + r] += dj[6 * c + r] * vc;
      }
    }
  }

  // (n, p x n) and n . a_p of _along_normal, then its row n^T J_p (added with ``sign``) into ``row``
  double along_normal(const Vector3d& n, const Vector3d& p, const double* motion, int joint, const double* j,
                      double sign, double* row) const {
    const Vector3d lin(motion[0], motion[1], motion[2]), ang(motion[3], motion[4], motion[5]);
    const Vector3d acc(motion[6], motion[7], motion[8]), alpha(motion[9], motion[10], motion[11]);
    const Vector3d moment = p.cross(n);
    const Vector3d u = lin + ang.cross(p);
    const double centripetal = n.dot(ang.cross(u));
    const double* mask = supports_.data() + static_cast<size_t>(joint) * nv_;
    for (int c = 0; c < nv_; ++c) {
      if (mask[c] == 0.0) continue;
      const double* col = j + 6 * c;
      const double value = n.x() * col[0] + n.y() * col[1] + n.z() * col[2] + moment.x() * col[3] +
                           moment.y() * col[4] + moment.z() * col[5];
      row[c] += sign * value * mask[c];
    }
    return n.dot(acc) + moment.dot(alpha) + centripetal;
  }

  // J_d of a pair added into ``row`` (nv, zeroed), and its drift n^T (a_pb - a_pa)
  double pair_row(const Witness& w, const double* j, const double* dj, const double* v, double* row) const {
    double motion[12];
    body_motion(w.joint_a, j, dj, v, motion);
    const double acc_a = along_normal(w.normal, w.material_a, motion, w.joint_a, j, -1.0, row);
    body_motion(w.joint_b, j, dj, v, motion);
    const double acc_b = along_normal(w.normal, w.point_b, motion, w.joint_b, j, 1.0, row);
    return acc_b - acc_a;
  }

  py::tuple finish(const double* j, const double* dj, const double* v, int skipped) {
    const py::ssize_t m = static_cast<py::ssize_t>(found_.size());
    IntArray kinds(m), a_index(m), b_index(m), vertex_index(m);
    OutArray distance(m), points_a({m, py::ssize_t(3)}), points_b({m, py::ssize_t(3)}), normals({m, py::ssize_t(3)});
    OutArray jacobians({m, static_cast<py::ssize_t>(nv_)}), drifts(m);
    int *kind = kinds.mutable_data(), *ia = a_index.mutable_data(), *ib = b_index.mutable_data();
    int* iv = vertex_index.mutable_data();
    double *dist = distance.mutable_data(), *pa = points_a.mutable_data(), *pb = points_b.mutable_data();
    double *nn = normals.mutable_data(), *rows = jacobians.mutable_data(), *drift = drifts.mutable_data();
    std::fill(rows, rows + m * nv_, 0.0);
    for (py::ssize_t k = 0; k < m; ++k) {
      const Witness& w = found_[k];
      kind[k] = w.kind, ia[k] = w.index_a, ib[k] = w.index_b, iv[k] = w.vertex, dist[k] = w.distance;
      for (int c = 0; c < 3; ++c) pa[3 * k + c] = w.point_a[c], pb[3 * k + c] = w.point_b[c], nn[3 * k + c] = w.normal[c];
      drift[k] = pair_row(w, j, dj, v, rows + k * nv_);
    }
    return py::make_tuple(kinds, a_index, b_index, vertex_index, distance, points_a, points_b, normals, jacobians, drifts,
                          skipped);
  }

  int nv_, njoints_ = 0;
  double influence_, arm_influence_, footprint_radius_, vertex_band_, vertex_separation2_;
  std::vector<double> supports_;  // (njoints, nv), row-major
  std::vector<Vector2d> footprint_;
  std::vector<Part> parts_;
  std::vector<Obstacle> obstacles_;
  mobman_grid::FloorGrid grid_;  // inactive: every obstacle is a candidate
  double footprint_reach_ = 0.0, arm_reach_ = 0.0;
  std::vector<int> candidates_;
  std::vector<int> near_;
  std::vector<double> near_reach_;
  std::vector<std::array<int, 2>> self_;
  std::vector<double> self_reach2_;
  coal::DistanceRequest request_;
  coal::DistanceResult result_;
  // work arrays of evaluate
  std::vector<Placement> joints_;
  std::vector<Vector3d> centres_;
  std::vector<char> placed_;
  std::vector<coal::Transform3s> transforms_;
  std::vector<Witness> found_;
  std::vector<double> jd_;
  // the coal pairs' last GJK distances and poses: obstacle k with near part m at k * near + m, self pair k at k
  std::vector<PairCache> obstacle_cache_, self_cache_;
  double last_distance_ = 0.0;
  // the bound kinematics (bind) and the arrays that own them
  std::vector<py::array> bound_;
  const double *placements_ = nullptr, *j_ = nullptr, *dj_ = nullptr;
};

}  // namespace

PYBIND11_MODULE(_distances, m) {
  m.doc() = "mobman's compiled distances (distances.cpp): DistanceModel.evaluate with coal's C++ library";
  m.attr("FOOTPRINT") = static_cast<int>(FOOTPRINT);
  m.attr("OBSTACLE") = static_cast<int>(OBSTACLE);
  m.attr("SELF") = static_cast<int>(SELF);
  m.attr("VERTEX") = static_cast<int>(VERTEX);
  m.attr("SHAPE_KINDS") = py::make_tuple(static_cast<int>(BOX), static_cast<int>(SPHERE), static_cast<int>(CYLINDER),
                                         static_cast<int>(CONVEX));
  using py::arg;
  py::class_<Distances>(m, "Distances", py::module_local(), "The collision parts, obstacles and pairs of one robot")
      .def(py::init<int, const InArray&, double, double, double, const InArray&, double, double, double>(),
           arg("nv"), arg("supports"), arg("influence"), arg("arm_influence"), arg("gjk_tolerance"),
           arg("footprint_vertices"), arg("footprint_radius"), arg("vertex_band"), arg("vertex_separation"))
      .def("add_part", &Distances::add_part, arg("joint"), arg("placement"), arg("kind"), arg("size"), arg("points"),
           arg("sphere_centre"), arg("sphere_radius"), arg("vertices"))
      .def("add_obstacle", &Distances::add_obstacle, arg("kind"), arg("size"), arg("placement"), arg("prism"),
           arg("floor_vertices"), arg("floor_radius"))
      .def("set_grid", &Distances::set_grid, arg("cell"), arg("keys"), arg("starts"), arg("members"), arg("always"),
           arg("footprint_reach"), arg("arm_reach"))
      .def("set_pairs", &Distances::set_pairs, arg("near"), arg("near_reach"), arg("self"), arg("self_reach2"))
      .def("bind", &Distances::bind, arg("oMi"), arg("J"), arg("dJ"), "the kinematics every call reads")
      .def("evaluate", &Distances::evaluate, arg("v"), "(kinds, a, b, vertex, d, p_a, p_b, n, J_d, drift, skipped)")
      .def("rows", &Distances::rows, arg("v"), arg("nu"), arg("S"), arg("constants"),
           "(codes, J_d S, lower, d - d_m, skipped)");
}
