// gripwalk's semi-implicit Euler step, compiled (issue 8).
//
// One call advances a segment of steps exactly as gripwalk.engine.steppers.PythonStepper
// does with the "euler" integrator and the built-in parts, per step:
//   gripper positions and linear velocities (from ABA's first pass, aba.hpp)
//   -> Eq. (2) forces masked by `held`, the ground's push on the others (when a
//      terrain is set and `ground` is 1: gripwalk.world.contact.ground_force), or on every
//      gripper (`ground` 2: ContactModel.ground_under_grip), with the rock's friction
//      where it pushes (gw_set_feet: coulomb_friction, their stick anchors committed)
//   -> the bodies' contact with the rock (when gw_set_bodies was called and `bodies`
//      is 1: gripwalk.world.bodies.BodyTouch.generalised, its stick anchors committed)
//   -> PD torques (Eq. 5, optional clip)
//   -> ABA (aba.hpp) with tau and the forces F as external forces (J^T F)
//   -> v += a dt -> q = integrate(q, v dt).
// With a record (record.hpp), each step's statistics and, on the log interval, its
// log row. It stops after the first step whose largest gripper force exceeds the
// holding force, whose new velocity leaves the divergence bound (or is NaN), or
// whose base leaves the terrain: Python runs the detachment logic and what else
// happens at events. Header-only Pinocchio; called
// through ctypes (extern "C"), no Python headers (a Python part's calls are
// pycall.cpp's).
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/aba.hpp>

#include "aba.hpp"
#include "record.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <exception>
#include <limits>
#include <string>
#include <vector>

namespace {

using namespace pinocchio;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using RowMat3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
using Jac = Eigen::Matrix<double, 6, Eigen::Dynamic>;

// A spline's knots along one axis, with a guess of where x falls among them: the
// interior knots of a regular grid's spline are its nodes but the second and the
// second-last (t[i] = x[i - 2] for 4 <= i <= n - 5, evenly spaced), so the index
// (x - t[4]) / step + 4 is the answer or next to it, which a short walk then finds
// exactly (std::upper_bound's answer, for any knots: far off, it is used).
struct Knots {
  std::vector<double> t;
  double front = 0.0, inverse_step = 0.0, offset = 0.0;

  void assign(const double* values, int n) {
    t.assign(values, values + n);
    // (with fewer than 10 knots, the ends of the repeated end knots)
    const int first = n >= 10 ? 4 : 3, last = n >= 10 ? n - 5 : n - 4;
    front = t[first];
    offset = first;
    const double span = t[last] - t[first];
    inverse_step = span > 0.0 ? (last - first) / span : 0.0;
  }
  std::size_t size() const { return t.size(); }
  double operator[](std::size_t i) const { return t[i]; }

  // The last knot index i with t[i] <= x (-1 if none): upper_bound(x) - 1.
  int last_at_or_below(double x) const {
    const int n = static_cast<int>(t.size());
    const double guess = (x - front) * inverse_step + offset;
    if (guess >= 0.0 && guess < n) {  // false for NaN
      int i = static_cast<int>(guess);
      for (int walk = 0; walk < 8; ++walk) {
        if (t[i] > x) {
          if (i == 0) return -1;
          --i;
        } else if (i + 1 < n && t[i + 1] <= x) {
          ++i;
        } else {
          return i;
        }
      }
    }
    return static_cast<int>(std::upper_bound(t.begin(), t.end(), x) - t.begin()) - 1;
  }
};

// The terrain's tensor-product cubic B-spline (scipy's tck, as gripwalk.world.terrain's
// _bicubic evaluates it: same operations in the same order).
struct Surface {
  Knots tx, ty;
  const double* coef = nullptr;  // row-major (tx.size() - 4) x (ty.size() - 4), the caller's
  double x0 = 0, x1 = -1, y0 = 0, y1 = -1;  // extent; empty until set
  double K = 0, D = 0;  // the push's stiffness [N/m] and damping [N s/m]
  const double* hull = nullptr;  // Terrain.ceiling's table, hull_nx x hull_ny, the caller's
  int hull_nx = 0, hull_ny = 0;
  // the table's maxima over blocks of 2^k x 2^k entries, k = 1, 2, ... (level k - 1),
  // each level row-major with ceil(hull_ny / 2^k) columns (Terrain.hull_levels, the
  // caller's)
  std::vector<const double*> levels;
  std::vector<int> level_ny;
  double top = 0;  // its largest entry (Terrain.top)
  bool set = false;
};

// The first of the 4 coefficients acting at x and the 4 non-zero cubic B-spline
// basis values there, or their first derivatives (Cox-de Boor; terrain._cubic_basis).
int cubic_basis(const Knots& t, double x, int derivative, double out[4]) {
  const int n_coef = static_cast<int>(t.size()) - 4;
  int span = t.last_at_or_below(x);
  span = std::min(std::max(span, 3), n_coef - 1);
  double left[4], right[4];
  for (int j = 0; j < 4; ++j) {
    left[j] = x - t[span + 1 - j];
    right[j] = t[span + j] - x;
  }
  double basis[4] = {1.0, 0.0, 0.0, 0.0};
  for (int j = 1; j < 4; ++j) {
    if (j == 3 && derivative == 1) {
      double d[4] = {0.0, 0.0, 0.0, 0.0};
      for (int r = 0; r < 3; ++r) {
        const double temp = 3.0 * basis[r] / (right[r + 1] + left[3 - r]);
        d[r] -= temp;
        d[r + 1] += temp;
      }
      std::copy(d, d + 4, out);
      return span - 3;
    }
    double saved = 0.0;
    for (int r = 0; r < j; ++r) {
      const double temp = basis[r] / (right[r + 1] + left[j - r]);
      basis[r] = saved + right[r + 1] * temp;
      saved = left[j - r] * temp;
    }
    basis[j] = saved;
  }
  std::copy(basis, basis + 4, out);
  return span - 3;
}

double bicubic(const Surface& g, double x, double y, int dx, int dy) {
  double bx[4], by[4];
  const int ix = cubic_basis(g.tx, x, dx, bx);
  const int iy = cubic_basis(g.ty, y, dy, by);
  const std::size_t ny = g.ty.size() - 4;
  double out = 0.0;
  for (int a = 0; a < 4; ++a) {
    double inner = 0.0;
    for (int b = 0; b < 4; ++b) inner += by[b] * g.coef[(ix + a) * ny + (iy + b)];
    out += bx[a] * inner;
  }
  return out;
}

inline double dot3(const Vec3& a, const Vec3& b) {
  return a.x() * b.x() + a.y() * b.y() + a.z() * b.z();
}

// The rock's stick-slip Coulomb friction at a touching point (gripwalk.world.contact.
// coulomb_friction, same operations in the same order): the tangential force of the
// spring k and damper c from the anchor `keep` (the point itself where the contact
// begins: not `sticking`), clipped at mu * push; `keep` is set to the anchor after
// this state (it follows a slide).
inline Vec3 coulomb_friction(const Vec3& point, const Vec3& vel, const Vec3& normal,
                             double push, bool sticking, Vec3& keep, double k, double c,
                             double mu) {
  if (!sticking) keep = point;
  const double speed_n = dot3(vel, normal);
  Vec3 gap = point - keep;
  const double along = dot3(gap, normal);
  gap -= along * normal;
  const Vec3 slide = vel - speed_n * normal;
  Vec3 tangential = (-k) * gap - c * slide;
  const double size = std::sqrt(dot3(tangential, tangential));
  const double limit = mu * push;
  if (size > limit) {
    const double s = limit / (size > 0.0 ? size : 1.0);
    tangential = tangential * s;
    keep = k > 0.0 ? Vec3(point + tangential / k) : point;  // the anchor follows a slide
  }
  return tangential;
}

// The ground's push on a gripper (gripwalk.world.contact.ground_force) at p, whose ground
// height h is above it (h - p.z > 0: the depth along the normal is positive too):
// added to f. Returns the push's normal component (ContactModel._friction's `along`;
// 0 where it does not push) and sets n to the ground's normal there.
double add_ground_force(const Surface& g, const Vec3& p, const Vec3& vel, double h, Vec3& f,
                        Vec3& n) {
  const double hx = bicubic(g, p.x(), p.y(), 1, 0);
  const double hy = bicubic(g, p.x(), p.y(), 0, 1);
  const double scale = 1.0 / std::sqrt(hx * hx + hy * hy + 1.0);
  n = Vec3(-hx * scale, -hy * scale, scale);
  const double depth = (h - p.z()) * n.z();
  if (!(depth > 0.0)) return 0.0;
  const double speed = vel.x() * n.x() + vel.y() * n.y() + vel.z() * n.z();
  const double push = std::max(g.K * depth - g.D * speed, 0.0);
  const Vec3 force = push * n;
  f += force;
  return dot3(force, n);
}

inline bool inside(const Surface& g, double x, double y) {
  return x >= g.x0 && x <= g.x1 && y >= g.y0 && y <= g.y1;
}

// The knot span of x (the last knot <= x), clamped to the spans that carry the hull
// table's rows (as Terrain.ceiling clamps), 0-based in the table.
inline int hull_row(const Knots& t, double x, int n) {
  const int i = t.last_at_or_below(x);
  return std::min(std::max(i, 3), n + 2) - 3;
}

// Terrain.ceiling at (x, y): the largest coefficient of the knot span there (the
// nearest span off the extent).
inline double ceiling(const Surface& g, double x, double y) {
  return g.hull[static_cast<std::size_t>(hull_row(g.tx, x, g.hull_nx)) * g.hull_ny +
                hull_row(g.ty, y, g.hull_ny)];
}

// The fewest halvings L of the indices 0 <= a <= b after which (b >> L) - (a >> L) <= 1:
// with d = b - a >= 2 and 2^m <= d < 2^(m+1), it is m or m + 1 (fewer leave a gap of 2
// or more; after m + 1 the gap is at most 1).
inline int halvings(int a, int b) {
  const int d = b - a;
  if (d <= 1) return 0;
  const int m = 31 - __builtin_clz(static_cast<unsigned>(d));
  return ((b >> m) - (a >> m) > 1) ? m + 1 : m;
}

// An upper bound of Terrain.ceiling over the rectangle [x0, x1] x [y0, y1]: the
// largest entry of the blocks that hold its spans (the clamped spans are monotonic in
// x and y, so every point of the rectangle has its span among them), at the level of
// the pyramid whose blocks it spans at most 2 x 2 of (a handful of reads whatever the
// terrain's resolution).
double ceiling_over(const Surface& g, double x0, double x1, double y0, double y1) {
  int i0 = hull_row(g.tx, x0, g.hull_nx), i1 = hull_row(g.tx, x1, g.hull_nx);
  int j0 = hull_row(g.ty, y0, g.hull_ny), j1 = hull_row(g.ty, y1, g.hull_ny);
  // the level: the first L with i1 >> L - i0 >> L <= 1 on both axes (at most the top)
  const int level = std::min(std::max(halvings(i0, i1), halvings(j0, j1)),
                             static_cast<int>(g.levels.size()));
  const double* table = level == 0 ? g.hull : g.levels[level - 1];
  const int ny = level == 0 ? g.hull_ny : g.level_ny[level - 1];
  i0 >>= level, i1 >>= level, j0 >>= level, j1 >>= level;
  double top = -std::numeric_limits<double>::infinity();
  for (int i = i0; i <= i1; ++i)
    for (int j = j0; j <= j1; ++j) top = std::max(top, table[static_cast<std::size_t>(i) * ny + j]);
  return top;
}

// The contact spheres of the bodies (gripwalk.world.bodies.ContactSpheres) and their law
// (BodyContact), with the terrain's hull-top table (Terrain.ceiling).
// A group of a joint's spheres that lie close together: a bound of them all (a
// local centre and a reach: no sphere's surface is farther from it), and which of
// the joint's spheres it holds (bit i of the mask words: the joint's i-th sphere).
struct SphereGroup {
  double centre[3];
  double reach;
  std::vector<std::uint64_t> mask;
};

struct Bodies {
  std::vector<int> joints, body;      // per sphere: its joint, its body
  std::vector<double> centers, radii;  // per sphere: local centre (3), radius
  std::vector<int> used;               // the joints with spheres, ascending
  std::vector<double> reach;           // per used joint
  std::vector<std::vector<int>> rows;  // per used joint: its spheres, ascending
  std::vector<std::vector<SphereGroup>> groups;  // per used joint (group_spheres)
  std::vector<std::uint64_t> candidates;         // scratch: the spheres a step looks at
  int n_bodies = 0;
  double k = 0, c = 0, mu = 0;
  bool set = false;
  std::vector<unsigned char> touching;  // per sphere, this step
  // the step's touching spheres (find_touching), in the Python stepper's order: m of
  // them, their rows and joints, and the law's inputs and outputs, m rows each (in
  // the arrays below, or a body law of one's own's: Parts)
  int m = 0;
  std::vector<int> hit_row, hit_joint;
  std::vector<double> storage;  // the arrays' memory when the law is the built-in one
  double *points = nullptr, *velocities = nullptr, *depth = nullptr, *normals = nullptr;
  double *anchors = nullptr, *forces = nullptr, *new_anchors = nullptr;
  unsigned char* sticking = nullptr;
  std::vector<unsigned char> sticking_storage;
};


// The spheres of a joint in groups of at most GROUP_SIZE that lie close together
// (the indices `members` into the joint's rows, split in two at the median of their
// centres along the axis of their largest extent, until small enough), so that a
// step can pass over a group whose bound is clear of the rock without looking at
// its spheres. The bound's reach has a margin far above rounding: a group is passed
// over only where each of its spheres would be.
constexpr std::size_t GROUP_SIZE = 8;

void group_spheres(const Bodies& b, const std::vector<int>& rows, std::vector<int> members,
                   std::vector<SphereGroup>& out) {
  auto local = [&](int m, int axis) {
    return b.centers[3 * static_cast<std::size_t>(rows[m]) + axis];
  };
  if (members.size() > GROUP_SIZE) {
    int axis = 0;
    double widest = -1.0;
    for (int a = 0; a < 3; ++a) {
      double lo = local(members[0], a), hi = lo;
      for (const int m : members) lo = std::min(lo, local(m, a)), hi = std::max(hi, local(m, a));
      if (hi - lo > widest) widest = hi - lo, axis = a;
    }
    const auto middle = members.begin() + static_cast<std::ptrdiff_t>(members.size() / 2);
    std::nth_element(members.begin(), middle, members.end(),
                     [&](int p, int q) { return local(p, axis) < local(q, axis); });
    group_spheres(b, rows, std::vector<int>(members.begin(), middle), out);
    group_spheres(b, rows, std::vector<int>(middle, members.end()), out);
    return;
  }
  SphereGroup group{{0.0, 0.0, 0.0}, 0.0, std::vector<std::uint64_t>((rows.size() + 63) / 64, 0)};
  const double share = 1.0 / static_cast<double>(members.size());
  for (const int m : members)
    for (int a = 0; a < 3; ++a) group.centre[a] += local(m, a) * share;
  for (const int m : members) {
    double d = 0.0;
    for (int a = 0; a < 3; ++a) {
      const double gap = local(m, a) - group.centre[a];
      d += gap * gap;
    }
    group.reach = std::max(group.reach, std::sqrt(d) + b.radii[rows[m]]);
    group.mask[m / 64] |= std::uint64_t{1} << (m % 64);
  }
  group.reach += 1e-9 * (1.0 + group.reach);
  out.push_back(std::move(group));
}

using record::Grip;
using record::may_break;

// Parts of one's own (gw_set_parts): C functions the loop calls once per step, each
// with the step's number and time, its inputs and an output array, all pointers into
// arrays of the caller's that stay the same for the whole run (a compiled part, a
// numba cfunc, reads and writes them through the pointers; a Python part's function
// is pycall.cpp's, which calls the part's method on numpy arrays over the same
// memory). A function returns 0, or non-zero to stop the run (the caller then says
// why). Signatures:
//   grip:    (ctx, step, t, n_frames, positions (n, 3), velocities (n, 3),
//             anchors (n, 3), held (n), out forces (n, 3))
//   breaks:  (ctx, step, t, n_frames, forces (n, 3), normals (n, 3), held (n),
//             out broken (n, 0 or 1))
//   torques: (ctx, step, t, n_act, angles, rates, angles_desired, rates_desired
//             (n_act each), states (n_frames, int8), out torques (n_act))
typedef int (*GripFn)(void*, long long, double, int, const double*, const double*,
                      const double*, const double*, double*);
typedef int (*BreaksFn)(void*, long long, double, int, const double*, const double*,
                        const double*, unsigned char*);
typedef int (*TorquesFn)(void*, long long, double, int, const double*, const double*,
                         const double*, const double*, const signed char*, double*);
//   bodies:  (ctx, step, t, m touching spheres, points (m, 3), velocities (m, 3),
//             depth (m), normals (m, 3), anchors (m, 3), sticking (m, 0 or 1),
//             out forces (m, 3), out anchors (m, 3)): BodyContact.forces
typedef int (*BodiesFn)(void*, long long, double, int, const double*, const double*,
                        const double*, const double*, const double*, const unsigned char*,
                        double*, double*);

struct Parts {
  // 0: the built-in Eq. (2); 1: the part's grip force (Eq. (2)'s place: the kernel
  // masks it by `held` and adds the ground's push); 2: the part's whole forces
  int grip_kind = 0;
  GripFn grip = nullptr;
  BreaksFn breaks = nullptr;
  TorquesFn torques = nullptr;
  BodiesFn bodies = nullptr;
  void *grip_ctx = nullptr, *breaks_ctx = nullptr, *torques_ctx = nullptr;
  void* bodies_ctx = nullptr;
  // a body law's arrays (gw_set_body_law): points, velocities, depth, normals,
  // anchors, forces, new anchors; sticking
  int body_capacity = 0;
  double* body_arrays[7] = {nullptr, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr};
  unsigned char* body_sticking = nullptr;
  double *positions = nullptr, *velocities = nullptr, *forces = nullptr, *total = nullptr;
  const double* normals = nullptr;
  unsigned char* broken = nullptr;
  double *angles = nullptr, *rates = nullptr, *out_torques = nullptr;
  int n_act = 0;
  // the last failure: which function (1 grip, 2 breaks, 3 torques, 4 bodies), the code it
  // returned (or -1: a non-finite output, -2: `states` missing) and the output's index
  int failed = 0, code = 0, index = -1;
  bool set = false;
};

// Whether the n values are finite; else the index of the first that is not.
inline int first_non_finite(const double* x, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(x[i])) return i;
  return -1;
}

// Whether part function `which` failed: it returned `code` != 0, or one of its n
// outputs `out` is not finite; the failure is kept in `parts`.
inline bool failed(Parts& parts, int which, int code, const double* out, int n) {
  const int bad = code != 0 ? -1 : first_non_finite(out, n);
  if (code == 0 && bad < 0) return false;
  parts.failed = which;
  parts.code = code != 0 ? code : -1;
  parts.index = bad;
  return true;
}

struct Kernel {
  Grip grip;
  Parts parts;  // gw_set_parts
  record::Record record;  // gw_set_record
  Surface ground;
  Bodies bodies;
  Model model;
  Data data;
  articulated::Aba aba;  // ABA for this model's joints (aba.hpp)
  std::vector<FrameIndex> frames;
  std::vector<JointIndex> frame_joint;  // per gripper: its joint
  std::vector<Vec3> frame_point;        // per gripper: its point in its joint's frame
  std::vector<Jac> jacobians;  // one 6 x nv per gripper (gw_kinematics only)
  std::vector<Force> fext;  // per joint: the external forces (world, about the origin)
  Eigen::VectorXd gen, dq, q_next;  // the generalised forces, the step, the next q
  std::vector<double> use;  // per gripper: its grip use this step (with a record)
  std::vector<Vec3> p, vel;  // per gripper: its position and velocity this step
  bool damped;        // whether any joint has viscous damping (model.damping)
  // the rock's friction on the grippers it pushes (gw_set_feet): mu, and the stick anchors
  // (n_frames, 3) and sticking (n_frames) that stay the caller's (updated in place
  // after each step); this step's, staged until the step is kept
  double foot_mu = 0.0;
  double* foot_anchors = nullptr;
  unsigned char* foot_sticking = nullptr;
  std::vector<Vec3> foot_keep;
  std::vector<unsigned char> foot_touch;

  explicit Kernel(const Model& m, const std::vector<FrameIndex>& f)
      : model(m), data(m), aba(m), frames(f), fext(m.njoints, Force::Zero()),
        gen(Eigen::VectorXd::Zero(m.nv)),
        dq(Eigen::VectorXd::Zero(m.nv)), q_next(Eigen::VectorXd::Zero(m.nq)),
        damped((m.damping.array() != 0.0).any()), use(f.size(), 0.0),
        p(f.size(), Vec3::Zero()), vel(f.size(), Vec3::Zero()),
        foot_keep(f.size(), Vec3::Zero()), foot_touch(f.size(), 0) {
    for (std::size_t i = 0; i < frames.size(); ++i) {
      jacobians.emplace_back(Jac::Zero(6, m.nv));
      frame_joint.push_back(model.frames[frames[i]].parentJoint);
      frame_point.push_back(model.frames[frames[i]].placement.translation());
    }
  }
};

// A world force f applied at the world point x of joint j's body, added to fext[j]
// (a world force about the ABA's origin(), as it takes them): ABA then applies
// J^T f, the generalised force of the Python steppers.
inline void apply(Kernel& k, JointIndex j, const Vec3& x, const Vec3& f) {
  k.fext[j].linear() += f;
  k.fext[j].angular() += (x - k.aba.origin()).cross(f);
}

// The spheres in the rock at the state of ABA's last first pass (k.data's
// placements, k.aba's velocities), as gripwalk.world.bodies.BodyTouch.generalised finds
// them, in its order: their rows and joints, contact points, velocities (from the
// joint's spatial velocity), depths, normals, and the run's anchors (n, 3) and
// sticking (n) of them, into b's arrays (b.m rows). Commits nothing. A joint whose
// spheres' reach keeps them above the largest ceiling under it is skipped whole, and
// a sphere above that bound needs no exact ceiling.
void find_touching(Kernel& k, const double* anchors, const unsigned char* sticking) {
  Bodies& b = k.bodies;
  const Surface& g = k.ground;
  const Data& data = k.data;
  b.m = 0;
  for (std::size_t u = 0; u < b.used.size(); ++u) {
    const int joint = b.used[u];
    const SE3& placement = data.oMi[joint];
    const Vec3& o = placement.translation();
    const double reach = b.reach[u];
    if (!(o.z() - reach < g.top)) continue;
    const double local_top = ceiling_over(g, o.x() - reach, o.x() + reach, o.y() - reach,
                                          o.y() + reach);
    if (!(o.z() - reach < local_top)) continue;
    const Mat3& R = placement.rotation();
    // the groups whose bound reaches below the local ceiling: their spheres, in order
    const std::vector<int>& rows = b.rows[u];
    std::vector<std::uint64_t>& look = b.candidates;
    look.assign((rows.size() + 63) / 64, 0);
    bool any_group = false;
    for (const SphereGroup& group : b.groups[u]) {
      const double* c = group.centre;
      const double z = (R(2, 0) * c[0] + R(2, 1) * c[1] + R(2, 2) * c[2]) + o.z();
      if (!(z - group.reach < local_top)) continue;
      for (std::size_t w = 0; w < look.size(); ++w) look[w] |= group.mask[w];
      any_group = true;
    }
    if (!any_group) continue;
    for (std::size_t at = 0; at < 64 * look.size(); ++at) {
      const std::uint64_t bits = look[at / 64] >> (at % 64);
      if (bits == 0) {  // none left in this word
        at |= 63;
        continue;
      }
      at += static_cast<std::size_t>(__builtin_ctzll(bits));  // the next sphere to look at
      const int row = rows[at];
      const double* local = &b.centers[3 * static_cast<std::size_t>(row)];
      const double r = b.radii[row];
      // the centre's height first (most spheres stop there), then x and y: each
      // coordinate R(i, :) . local + o[i], as BodyTouch computes it
      const double z = (R(2, 0) * local[0] + R(2, 1) * local[1] + R(2, 2) * local[2]) + o.z();
      if (!(z - r < local_top)) continue;
      const Vec3 centre((R(0, 0) * local[0] + R(0, 1) * local[1] + R(0, 2) * local[2]) + o.x(),
                        (R(1, 0) * local[0] + R(1, 1) * local[1] + R(1, 2) * local[2]) + o.y(),
                        z);
      if (!(centre.z() - r < ceiling(g, centre.x(), centre.y()))) continue;
      // Terrain.surface: no ground off the extent
      if (!inside(g, centre.x(), centre.y())) continue;
      const double h = bicubic(g, centre.x(), centre.y(), 0, 0);
      const double hx = bicubic(g, centre.x(), centre.y(), 1, 0);
      const double hy = bicubic(g, centre.x(), centre.y(), 0, 1);
      const double scale = 1.0 / std::sqrt(hx * hx + hy * hy + 1.0);
      const Vec3 normal(-hx * scale, -hy * scale, scale);
      const double depth = r - (centre.z() - h) * normal.z();
      if (!(depth > 0.0)) continue;
      // the contact point and its velocity, from the joint's spatial velocity
      const Vec3 point = centre - r * normal;
      const Vec3 vel = k.aba.point_velocity(joint, point);
      const int i = b.m++;
      b.hit_row[i] = row;
      b.hit_joint[i] = joint;
      Eigen::Map<Vec3>(b.points + 3 * i) = point;
      Eigen::Map<Vec3>(b.velocities + 3 * i) = vel;
      b.depth[i] = depth;
      Eigen::Map<Vec3>(b.normals + 3 * i) = normal;
      std::copy(anchors + 3 * row, anchors + 3 * row + 3, b.anchors + 3 * i);
      b.sticking[i] = sticking[row];
    }
  }
}

// The built-in law on the touching spheres (gripwalk.world.bodies.BodyContact.forces, the
// same operations in the same order per sphere): each one's force and its anchor to
// keep, into b.forces and b.new_anchors.
void body_law(Bodies& b) {
  for (int i = 0; i < b.m; ++i) {
    const Vec3 point = Eigen::Map<const Vec3>(b.points + 3 * i);
    const Vec3 vel = Eigen::Map<const Vec3>(b.velocities + 3 * i);
    const Vec3 normal = Eigen::Map<const Vec3>(b.normals + 3 * i);
    const double speed_n = vel.x() * normal.x() + vel.y() * normal.y() + vel.z() * normal.z();
    const double push = std::max(b.k * b.depth[i] - b.c * speed_n, 0.0);
    const bool stuck = b.sticking[i] != 0;
    Vec3 keep = stuck ? Vec3(Eigen::Map<const Vec3>(b.anchors + 3 * i)) : point;
    Vec3 f = push * normal;
    if (b.mu != 0.0) f += coulomb_friction(point, vel, normal, push, stuck, keep, b.k, b.c, b.mu);
    Eigen::Map<Vec3>(b.forces + 3 * i) = f;
    Eigen::Map<Vec3>(b.new_anchors + 3 * i) = keep;
  }
}

// The step's body contact (find_touching and a law's forces): each force added to
// k.fext, the run's anchors (n, 3) and sticking (n) updated in place; the total force
// (3), the largest depth, the deepest sphere (or -1) and the touching bodies
// (n_bodies, 0 or 1) written to the step's rows.
void commit_touching(Kernel& k, double* anchors, unsigned char* sticking, double* total,
                     double* deepest, long long* deep, unsigned char* touch) {
  Bodies& b = k.bodies;
  std::fill(b.touching.begin(), b.touching.end(), 0);
  std::fill(touch, touch + b.n_bodies, 0);
  Vec3 sum = Vec3::Zero();
  double depth_max = 0.0;
  long long sphere_max = -1;
  for (int i = 0; i < b.m; ++i) {
    const int row = b.hit_row[i];
    const Vec3 f = Eigen::Map<const Vec3>(b.forces + 3 * i);
    std::copy(b.new_anchors + 3 * i, b.new_anchors + 3 * i + 3,
              anchors + 3 * static_cast<std::size_t>(row));
    b.touching[row] = 1;
    touch[b.body[row]] = 1;
    sum += f;
    if (b.depth[i] > depth_max) {
      depth_max = b.depth[i];
      sphere_max = row;
    }
    apply(k, b.hit_joint[i], Eigen::Map<const Vec3>(b.points + 3 * i), f);
  }
  std::copy(b.touching.begin(), b.touching.end(), sticking);
  total[0] = sum.x();
  total[1] = sum.y();
  total[2] = sum.z();
  *deepest = depth_max;
  *deep = sphere_max;
}

thread_local std::string last_error;

}  // namespace

// Only the C API is exported: the header-only Pinocchio, Eigen and Boost code stays
// private to this library (compiled with -fvisibility=hidden), so it never binds to,
// or is bound by, the libpinocchio that the Python bindings load.
#define GW_API extern "C" __attribute__((visibility("default")))

// The message of the last failed call in this thread (empty if none).
GW_API const char* gw_last_error() { return last_error.c_str(); }

GW_API int gw_abi_version() { return 17; }

// A model from its joints (in Pinocchio's order, the universe excluded) and its
// gripper frames. Joint types: 0 free flyer, 1 RX, 2 RY, 3 RZ, 4 revolute about
// `axes[3 j]` (unaligned). Placements: row-major rotations (9 per joint) and
// translations (3); inertias: mass, lever (3), row-major rotational inertia (9);
// armature and damping (nv each): the joints' rotor inertia and viscous damping.
// Returns NULL on error (see gw_last_error).
GW_API void* gw_create(int n_joints, const int* parents, const int* types, const double* axes,
                const double* rotations, const double* translations, const double* masses,
                const double* levers, const double* inertias, const double* armature,
                const double* damping, int n_frames, const int* frame_parents, const double* frame_rotations,
                const double* frame_translations, const double* gravity) {
  try {
    last_error.clear();
    Model model;
    for (int j = 0; j < n_joints; ++j) {
      const Mat3 R = Eigen::Map<const RowMat3>(rotations + 9 * j);
      const Vec3 p = Eigen::Map<const Vec3>(translations + 3 * j);
      const SE3 M(R, p);
      const std::string name = "joint_" + std::to_string(j + 1);
      const JointIndex parent = static_cast<JointIndex>(parents[j]);
      JointIndex id;
      switch (types[j]) {
        case 0: id = model.addJoint(parent, JointModelFreeFlyer(), M, name); break;
        case 1: id = model.addJoint(parent, JointModelRX(), M, name); break;
        case 2: id = model.addJoint(parent, JointModelRY(), M, name); break;
        case 3: id = model.addJoint(parent, JointModelRZ(), M, name); break;
        case 4: {
          const Vec3 axis = Eigen::Map<const Vec3>(axes + 3 * j);
          id = model.addJoint(parent, JointModelRevoluteUnaligned(axis), M, name);
          break;
        }
        case 5: id = model.addJoint(parent, JointModelPX(), M, name); break;
        case 6: id = model.addJoint(parent, JointModelPY(), M, name); break;
        case 7: id = model.addJoint(parent, JointModelPZ(), M, name); break;
        case 8: {
          const Vec3 axis = Eigen::Map<const Vec3>(axes + 3 * j);
          id = model.addJoint(parent, JointModelPrismaticUnaligned(axis), M, name);
          break;
        }
        default:
          last_error = "joint " + std::to_string(j + 1) + ": unknown type " +
                       std::to_string(types[j]);
          return nullptr;
      }
      const Mat3 I = Eigen::Map<const RowMat3>(inertias + 9 * j);
      model.inertias[id] = Inertia(masses[j], Eigen::Map<const Vec3>(levers + 3 * j), I);
    }
    for (int i = 0; i < model.nv; ++i) {
      model.armature[i] = armature[i];
      model.damping[i] = damping[i];
    }
    std::vector<FrameIndex> frames;
    for (int i = 0; i < n_frames; ++i) {
      const Mat3 R = Eigen::Map<const RowMat3>(frame_rotations + 9 * i);
      const Vec3 p = Eigen::Map<const Vec3>(frame_translations + 3 * i);
      const JointIndex parent = static_cast<JointIndex>(frame_parents[i]);
      frames.push_back(model.addFrame(
          Frame("gripper_" + std::to_string(i + 1), parent, SE3(R, p), OP_FRAME)));
    }
    model.gravity.linear() = Eigen::Map<const Vec3>(gravity);
    model.gravity.angular().setZero();
    return new Kernel(model, frames);
  } catch (const std::exception& e) {
    last_error = e.what();
    return nullptr;
  }
}

// The terrain: knots tx (n_tx), ty (n_ty), coefficients ((n_tx - 4) x (n_ty - 4),
// row-major), the extent (x0, x1, y0, y1), its hull-top table (Terrain.ceiling:
// (n_tx - 7) x (n_ty - 7), row-major) and its largest entry top (Terrain.top), and
// the ground's push: stiffness K [N/m], damping D [N s/m]; the n_levels levels of the
// hull table's pyramid of maxima (Terrain.hull_levels), each row-major, of shapes
// level_shape (n_levels x 2): each halves the one below, rounded up, down to 1 x 1.
// The coefficients, the hull table and the levels stay the caller's (not copied):
// they must outlive the kernel's use. Returns 0, or -1 on bad sizes (see
// gw_last_error).
GW_API int gw_set_ground(void* handle, int n_tx, const double* tx, int n_ty, const double* ty,
                         const double* coef, const double* extent, const double* hull,
                         double top, double K, double D, int n_levels, const int* level_shape,
                         const double* const* levels) {
  last_error.clear();
  if (n_tx < 8 || n_ty < 8) {
    last_error = "the terrain spline needs at least 8 knots per axis";
    return -1;
  }
  int nx = n_tx - 7, ny = n_ty - 7, k = 0;
  for (; nx > 1 || ny > 1; ++k) {
    nx = (nx + 1) / 2, ny = (ny + 1) / 2;
    if (k >= n_levels || level_shape[2 * k] != nx || level_shape[2 * k + 1] != ny) {
      last_error = "the hull table's pyramid does not match the terrain's spline";
      return -1;
    }
  }
  if (k != n_levels) {
    last_error = "the hull table's pyramid has levels past 1 x 1";
    return -1;
  }
  Surface& g = static_cast<Kernel*>(handle)->ground;
  g.levels.assign(levels, levels + n_levels);
  g.level_ny.resize(n_levels);
  for (int i = 0; i < n_levels; ++i) g.level_ny[i] = level_shape[2 * i + 1];
  g.tx.assign(tx, n_tx);
  g.ty.assign(ty, n_ty);
  g.coef = coef;
  g.hull_nx = n_tx - 7;
  g.hull_ny = n_ty - 7;
  g.hull = hull;
  g.top = top;
  g.K = K;
  g.D = D;
  g.x0 = extent[0];
  g.x1 = extent[1];
  g.y0 = extent[2];
  g.y1 = extent[3];
  g.set = true;
  return 0;
}

// The bodies' contact spheres (gripwalk.world.bodies.ContactSpheres): n spheres with their
// joints, local centres (n, 3), radii and bodies (of n_bodies); the n_used joints that
// have spheres (ascending) and their reach; the law's stiffness k, damping c and
// friction mu.
// gw_set_ground must have been called (its spline is the surface). Returns 0, or -1
// on bad input (see gw_last_error).
GW_API int gw_set_bodies(void* handle, int n, const int* joints, const double* centers,
                         const double* radii, const int* bodies, int n_bodies, int n_used,
                         const int* used, const double* reach, double k, double c,
                         double mu) {
  last_error.clear();
  Kernel& kernel = *static_cast<Kernel*>(handle);
  if (!kernel.ground.set) {
    last_error = "the bodies' contact needs the terrain (gw_set_ground) first";
    return -1;
  }
  Bodies b;
  b.joints.assign(joints, joints + n);
  b.centers.assign(centers, centers + 3 * static_cast<std::ptrdiff_t>(n));
  b.radii.assign(radii, radii + n);
  b.body.assign(bodies, bodies + n);
  b.used.assign(used, used + n_used);
  b.reach.assign(reach, reach + n_used);
  b.rows.resize(n_used);
  for (int i = 0; i < n; ++i) {
    if (joints[i] < 1 || joints[i] >= kernel.model.njoints || bodies[i] < 0 ||
        bodies[i] >= n_bodies) {
      last_error = "sphere " + std::to_string(i) + ": bad joint or body";
      return -1;
    }
    const auto at = std::find(b.used.begin(), b.used.end(), joints[i]);
    if (at == b.used.end()) {
      last_error = "sphere " + std::to_string(i) + ": its joint is not among the used ones";
      return -1;
    }
    b.rows[at - b.used.begin()].push_back(i);
  }
  b.groups.resize(n_used);
  for (int u = 0; u < n_used; ++u) {
    std::vector<int> members(b.rows[u].size());
    std::iota(members.begin(), members.end(), 0);
    if (!members.empty()) group_spheres(b, b.rows[u], std::move(members), b.groups[u]);
  }
  b.n_bodies = n_bodies;
  b.k = k;
  b.c = c;
  b.mu = mu;
  b.touching.assign(n, 0);
  b.hit_row.assign(n, 0);
  b.hit_joint.assign(n, 0);
  b.storage.assign(19 * static_cast<std::size_t>(n), 0.0);
  b.sticking_storage.assign(n, 0);
  b.set = true;
  kernel.bodies = std::move(b);
  return 0;
}

// A body law of one's own (after gw_set_parts, which clears it): the function
// (BodiesFn, or NULL for the built-in BodyContact.forces) and its context, and its
// arrays, `capacity` rows each (at least the number of spheres): the touching
// spheres' points, velocities, normals (capacity, 3), depth (capacity), anchors
// (capacity, 3) and sticking (capacity), its output forces and anchors (capacity, 3).
// They stay the caller's. Returns 0, or -1 (gw_last_error).
GW_API int gw_set_body_law(void* handle, void* law, void* context, int capacity, double* points,
                           double* velocities, double* depth, double* normals, double* anchors,
                           unsigned char* sticking, double* forces, double* new_anchors) {
  Kernel& k = *static_cast<Kernel*>(handle);
  if (law != nullptr && (capacity < 0 || !points || !velocities || !depth || !normals ||
                         !anchors || !sticking || !forces || !new_anchors)) {
    last_error = "gw_set_body_law: a law needs its eight arrays";
    return -1;
  }
  Parts& p = k.parts;
  p.bodies = reinterpret_cast<BodiesFn>(law);
  p.bodies_ctx = context;
  p.body_capacity = capacity;
  p.body_arrays[0] = points;
  p.body_arrays[1] = velocities;
  p.body_arrays[2] = depth;
  p.body_arrays[3] = normals;
  p.body_arrays[4] = anchors;
  p.body_arrays[5] = forces;
  p.body_arrays[6] = new_anchors;
  p.body_sticking = sticking;
  p.set = p.set || law != nullptr;
  return 0;
}

// The rock's friction on the grippers that hold nothing where the ground pushes them
// (gripwalk.world.contact.ContactModel.add_ground_push): its coefficient mu (0: none), and
// the stick anchors (n_frames, 3) and sticking (n_frames) of gripwalk.world.contact.
// FootContacts, which stay the caller's and are read and updated after each step.
GW_API int gw_set_feet(void* handle, double mu, double* anchors, unsigned char* sticking) {
  Kernel& k = *static_cast<Kernel*>(handle);
  if (!(mu >= 0.0) || (mu > 0.0 && (anchors == nullptr || sticking == nullptr))) {
    last_error = "gw_set_feet: mu must be >= 0, with the anchors and sticking for mu > 0";
    return -1;
  }
  k.foot_mu = mu;
  k.foot_anchors = anchors;
  k.foot_sticking = sticking;
  return 0;
}

// The grip rule (record::Grip) with the holding force [N] (the grip use's scale
// under rules 0 and 1); normals (n_frames, 3), the upward unit terrain normals at the
// anchors, stay the caller's and are read at every step.
GW_API int gw_set_grip(void* handle, int rule, double holding, double pull_off, double shear,
                       double compression, double friction, const double* normals) {
  Kernel& k = *static_cast<Kernel*>(handle);
  if (rule < 0 || rule > 2 || (rule > 0 && normals == nullptr) || !(holding > 0.0)) {
    last_error = "gw_set_grip: rule must be 0, 1 or 2, with normals for 1 and 2, and the "
                 "holding force > 0";
    return -1;
  }
  k.grip.rule = rule;
  k.grip.holding = holding;
  k.grip.pull_off = pull_off;
  k.grip.shear = shear;
  k.grip.compression = compression;
  k.grip.friction = rule == 2 ? friction : 0.0;
  k.grip.normals = normals;
  return 0;
}

// The run's record (record.hpp), which gw_run keeps from then on: the statistics
// grips (n_frames) and depth, and the log (every, capacity, its rows written so far
// *count; its arrays of `capacity` rows, the caller's: time, q (nq), v (nv), q_des
// and v_des (n_act), positions and forces (n_frames, 3), states (n_frames), torques
// (n_act), use (n_frames), body (3), com (3)). gw_run then takes each step's number
// and the grippers' states.
GW_API int gw_set_record(void* handle, long long every, long long capacity, long long* count,
                         double* time, double* q, double* v, double* q_des, double* v_des,
                         double* positions, double* forces, signed char* states,
                         double* torques, double* use, double* body, double* com,
                         void* grips, void* depth) {
  Kernel& k = *static_cast<Kernel*>(handle);
  if (every < 1 || capacity < 0 || count == nullptr || grips == nullptr || depth == nullptr) {
    last_error = "gw_set_record: every >= 1, capacity >= 0, count, grips and depth";
    return -1;
  }
  record::Record& r = k.record;
  r.grips = static_cast<record::GripStats*>(grips);
  r.depth = static_cast<record::DepthStats*>(depth);
  r.log = record::Log{every, capacity, count, time, q, v, q_des, v_des, positions, forces,
                      torques, use, body, com, states};
  r.set = true;
  return 0;
}

// Parts of one's own (Parts, above): grip_kind 0 (the built-in Eq. (2)), 1 (grip(...)
// gives Eq. (2)'s force) or 2 (grip(...) gives the whole force); breaks and torques
// NULL for the built-in rule and PD law. The arrays stay the caller's: the grip's
// inputs positions and velocities (n_frames, 3) and its output forces (n_frames, 3);
// the break rule's input total (n_frames, 3), normals (n_frames, 3) and output broken
// (n_frames); the controller's inputs angles and rates (n_act) and output torques
// (n_act). Each may be NULL where its function is.
// Returns 0, or -1 (gw_last_error).
GW_API int gw_set_parts(void* handle, int grip_kind, void* grip, void* grip_ctx, void* breaks,
                        void* breaks_ctx, void* torques, void* torques_ctx, int n_act,
                        double* positions, double* velocities, double* forces, double* total,
                        const double* normals, unsigned char* broken, double* angles,
                        double* rates, double* out_torques) {
  Kernel& k = *static_cast<Kernel*>(handle);
  const bool grip_ok = grip_kind == 0 ? grip == nullptr
                                      : (grip_kind <= 2 && grip != nullptr && positions &&
                                         velocities && forces);
  const bool breaks_ok = breaks == nullptr || (total && normals && broken);
  const bool torques_ok =
      torques == nullptr || (n_act >= 0 && angles && rates && out_torques);
  if (!grip_ok || !breaks_ok || !torques_ok) {
    last_error = "gw_set_parts: grip_kind 0 without a grip function, 1 or 2 with one and "
                 "its arrays; each function with its arrays";
    return -1;
  }
  Parts& p = k.parts;
  p = Parts{};
  p.grip_kind = grip_kind;
  p.grip = reinterpret_cast<GripFn>(grip);
  p.breaks = reinterpret_cast<BreaksFn>(breaks);
  p.torques = reinterpret_cast<TorquesFn>(torques);
  p.grip_ctx = grip_ctx;
  p.breaks_ctx = breaks_ctx;
  p.torques_ctx = torques_ctx;
  p.positions = positions;
  p.velocities = velocities;
  p.forces = forces;
  p.total = total;
  p.normals = normals;
  p.broken = broken;
  p.angles = angles;
  p.rates = rates;
  p.out_torques = out_torques;
  p.n_act = n_act;
  p.set = grip != nullptr || breaks != nullptr || torques != nullptr;
  return 0;
}

// The last failure of a part in gw_run (stop 4): which (1 grip, 2 breaks, 3 torques),
// the code it returned (-1: an output not finite, at index *index).
GW_API void gw_part_failure(void* handle, int* which, int* code, int* index) {
  const Parts& p = static_cast<Kernel*>(handle)->parts;
  *which = p.failed;
  *code = p.code;
  *index = p.index;
}

GW_API void gw_destroy(void* handle) { delete static_cast<Kernel*>(handle); }

GW_API int gw_nq(void* handle) { return static_cast<Kernel*>(handle)->model.nq; }
GW_API int gw_nv(void* handle) { return static_cast<Kernel*>(handle)->model.nv; }

// Gripper positions and linear velocities (world frame) at (q, v): (n_frames, 3) each.
// Returns 0, or -1 if Pinocchio threw (see gw_last_error).
GW_API int gw_kinematics(void* handle, const double* q_in, const double* v_in,
                         double* positions, double* velocities) {
  try {
    Kernel& k = *static_cast<Kernel*>(handle);
    const Model& model = k.model;
    Data& data = k.data;
    Eigen::Map<const Eigen::VectorXd> q(q_in, model.nq), v(v_in, model.nv);
    computeJointJacobians(model, data, q);
    for (std::size_t i = 0; i < k.frames.size(); ++i) {
      getFrameJacobian(model, data, k.frames[i], LOCAL_WORLD_ALIGNED, k.jacobians[i]);
      Eigen::Map<Vec3>(positions + 3 * i) =
          updateFramePlacement(model, data, k.frames[i]).translation();
      Eigen::Map<Vec3>(velocities + 3 * i).noalias() = k.jacobians[i].topRows<3>() * v;
    }
    return 0;
  } catch (const std::exception& e) {
    last_error = e.what();
    return -1;
  }
}

// The kernel's ABA (aba.hpp) alone: the acceleration ddq (nv) at (q, v) under the
// generalised forces tau (nv) and the external forces fext ((n_joints, 6): each
// joint's, the universe excluded, in its frame about its origin, linear then
// angular), as pinocchio.aba(model, data, q, v, tau, fext). For the tests.
// Returns 0, or -1 (see gw_last_error).
GW_API int gw_aba(void* handle, const double* q, const double* v, const double* tau,
                  const double* fext, double* ddq) {
  try {
    Kernel& k = *static_cast<Kernel*>(handle);
    const Model& model = k.model;
    k.aba.forward(model, k.data, q, v);
    for (int j = 1; j < model.njoints; ++j) {  // local, about the joint's origin -> world
      k.fext[j] = k.data.oMi[j].act(
          Force(Eigen::Map<const Eigen::Matrix<double, 6, 1>>(fext + 6 * (j - 1))));
      k.fext[j].angular() -= k.aba.origin().cross(k.fext[j].linear());
    }
    const Eigen::VectorXd& acc =
        k.aba.rest(model, k.data, k.fext, Eigen::Map<const Eigen::VectorXd>(tau, model.nv));
    Eigen::Map<Eigen::VectorXd>(ddq, model.nv) = acc;
    return 0;
  } catch (const std::exception& e) {
    last_error = e.what();
    return -1;
  }
}

// What one ABA costs [s] on this model at (q, v, tau, fext as gw_aba's): out[0] the
// kernel's own (aba.hpp: its first pass, the forces to the world, the rest, as
// gw_aba and the step run it), out[1] pinocchio::aba(model, data, q, v, tau, fext)
// on the same model (the kernel's reduced joint collection), each the least over
// `batches` of the mean of `calls` calls, the two in turn (issue 32's choice of
// ABA; make bench prints it). out[2] the largest difference of their accelerations.
// Returns 0, or -1 if Pinocchio threw (see gw_last_error).
GW_API int gw_time_aba(void* handle, const double* q, const double* v, const double* tau,
                       const double* fext, int calls, int batches, double* out) {
  try {
    Kernel& k = *static_cast<Kernel*>(handle);
    const Model& model = k.model;
    Data data(model);
    const Eigen::Map<const Eigen::VectorXd> qv(q, model.nq), vv(v, model.nv), tv(tau, model.nv);
    std::vector<Force> local(model.njoints, Force::Zero());
    for (int j = 1; j < model.njoints; ++j)
      local[j] = Force(Eigen::Map<const Eigen::Matrix<double, 6, 1>>(fext + 6 * (j - 1)));
    using Clock = std::chrono::steady_clock;
    double best[2] = {std::numeric_limits<double>::infinity(),
                      std::numeric_limits<double>::infinity()};
    double sink = 0.0;
    for (int b = 0; b < std::max(1, batches); ++b) {
      Clock::time_point start = Clock::now();
      for (int c = 0; c < calls; ++c) {
        k.aba.forward(model, k.data, q, v);
        for (int j = 1; j < model.njoints; ++j) {
          k.fext[j] = k.data.oMi[j].act(local[j]);
          k.fext[j].angular() -= k.aba.origin().cross(k.fext[j].linear());
        }
        sink += k.aba.rest(model, k.data, k.fext, tv)[0];
      }
      Clock::time_point middle = Clock::now();
      for (int c = 0; c < calls; ++c) sink += pinocchio::aba(model, data, qv, vv, tv, local)[0];
      Clock::time_point end = Clock::now();
      const double n = static_cast<double>(std::max(1, calls));
      best[0] = std::min(best[0], std::chrono::duration<double>(middle - start).count() / n);
      best[1] = std::min(best[1], std::chrono::duration<double>(end - middle).count() / n);
    }
    k.aba.forward(model, k.data, q, v);
    for (int j = 1; j < model.njoints; ++j) {
      k.fext[j] = k.data.oMi[j].act(local[j]);
      k.fext[j].angular() -= k.aba.origin().cross(k.fext[j].linear());
    }
    const Eigen::VectorXd own = k.aba.rest(model, k.data, k.fext, tv);
    const Eigen::VectorXd theirs = pinocchio::aba(model, data, qv, vv, tv, local);
    out[0] = best[0];
    out[1] = best[1];
    out[2] = (own - theirs).cwiseAbs().maxCoeff() + 0.0 * sink;
    return 0;
  } catch (const std::exception& e) {
    last_error = e.what();
    return -1;
  }
}

// Advance up to n steps of semi-implicit Euler from (q, v) (updated in place).
//
// Per step s (0-based), the state *before* the step goes to q_out[s], v_out[s];
// that step's gripper positions, forces and joint torques to positions_out[s],
// forces_out[s] ((n_frames, 3) each) and torques_out[s] (n_act); how far each
// gripper is below the ground to gaps_out[s] (n_frames: Terrain.depth_below, the
// height minus the gripper's z, -inf where the ceiling clears it or off the extent
// or with no terrain set); the centre of mass to com_out[s] (3). phi and rate hold
// the joint targets of each step (n, n_act); jq, jv the actuated joints' indices in
// q and v; anchor (n_frames, 3) the springs' rest points; held (n_frames) 1.0 or
// 0.0. limit <= 0 means no torque limit. ground 1: the grippers that hold nothing
// feel the ground's push, 2: every gripper does (gw_set_ground must have been
// called); the free ones its friction too, with gw_set_feet's mu > 0 (their stick
// anchors updated in place after each step). bodies 1: the bodies' contact (gw_set_bodies must have been called), its
// state sphere_anchors (n_spheres, 3) and sticking (n_spheres) updated in place
// after each step, each step's total force, largest depth, deepest sphere and
// touching bodies to body_out[s] (3), depth_out[s], deep_out[s], touch_out[s]
// (n_bodies); all four may be NULL with bodies 0. With a record (gw_set_record),
// step s is step step0 + s of the run, and the grippers' states (n_frames, the
// driver's: 0 holding, 1 swinging, 2 detached) are logged with it: its statistics
// and, on the log interval, its log row (record.hpp).
//
// The forces enter ABA as external forces on their bodies (fext, world forces about
// the ABA's origin()), which is J^T F of the Python steppers (tests/test_native.py holds the
// two equal to rounding); the gripper and contact point velocities come from the
// bodies' spatial velocities of ABA's first pass (at the state before the step).
//
// Returns the number of steps done; *stop is 0 (all n done), 1 (at the last step a
// held gripper's force norm squared exceeded holding_sq and the grip rule of
// gw_set_grip says it may break), 2 (the new v.v is not below
// divergence_sq; q, v hold the diverged state) or 3 (the base's new (x, y) is off
// the terrain's extent, with a terrain set) or 4 (a part of one's own failed at the
// step after the last one done: gw_part_failure says which; that step left no trace).
// The stops 1 to 3 include the step.
// Returns -1 if Pinocchio threw (see gw_last_error).
GW_API int gw_run(void* handle, int n, double* q_io, double* v_io, const double* phi,
                  const double* rate, int n_act, const int* jq, const int* jv,
                  const double* anchor, const double* held, int ground, double K, double D,
                  double kp, double kd, double limit, double dt, double holding_sq,
                  double divergence_sq, double* q_out, double* v_out, double* positions_out,
                  double* forces_out, double* torques_out, double* gaps_out, double* com_out,
                  int bodies, double* sphere_anchors, unsigned char* sticking,
                  double* body_out, double* depth_out, long long* deep_out,
                  unsigned char* touch_out, long long step0, const signed char* states,
                  int* stop) {
  try {
    Kernel& k = *static_cast<Kernel*>(handle);
    const Model& model = k.model;
    Data& data = k.data;
    const int nq = model.nq, nv = model.nv;
    const int nf = static_cast<int>(k.frames.size());
    const int nj = model.njoints;
    Eigen::Map<Eigen::VectorXd> q(q_io, nq), v(v_io, nv);
    Eigen::VectorXd& gen = k.gen;
    Eigen::VectorXd& dq = k.dq;
    Eigen::VectorXd& q_next = k.q_next;
    const Surface& g = k.ground;
    *stop = 0;
    const bool terrain = g.set;
    const bool push = ground != 0 && terrain;
    const bool every = ground == 2;
    const bool foot_friction = push && k.foot_mu > 0.0;
    const bool touching = bodies != 0 && k.bodies.set && terrain;
    const int n_bodies = k.bodies.n_bodies;
    const double below_none = -std::numeric_limits<double>::infinity();
    record::Record& rec = k.record;
    const bool recording = rec.set;
    if (recording && states == nullptr) {
      last_error = "gw_run: the grippers' states are needed with a record";
      return -1;
    }
    Parts& parts = k.parts;
    if (parts.torques != nullptr && (states == nullptr || parts.n_act != n_act)) {
      last_error = "gw_run: a controller of one's own needs the grippers' states and the "
                   "number of joints it was set for";
      return -1;
    }
    if (touching) {  // the touching spheres' rows: a law of one's own's arrays, or ours
      Bodies& b = k.bodies;
      const std::size_t n_spheres = b.radii.size();
      if (parts.bodies != nullptr && parts.body_capacity < static_cast<int>(n_spheres)) {
        last_error = "gw_run: the body law's arrays are shorter than the spheres";
        return -1;
      }
      double* own = b.storage.data();
      double* const* arrays = parts.bodies != nullptr ? parts.body_arrays : nullptr;
      const std::size_t widths[7] = {3, 3, 1, 3, 3, 3, 3};
      double** into[7] = {&b.points,  &b.velocities, &b.depth,      &b.normals,
                          &b.anchors, &b.forces,     &b.new_anchors};
      for (int a = 0; a < 7; ++a) {
        *into[a] = arrays != nullptr ? arrays[a] : own;
        own += widths[a] * n_spheres;
      }
      b.sticking = parts.bodies != nullptr ? parts.body_sticking : b.sticking_storage.data();
    }
    double* use = k.use.data();
    for (int s = 0; s < n; ++s) {
      Eigen::Map<Eigen::VectorXd>(q_out + static_cast<std::ptrdiff_t>(s) * nq, nq) = q;
      Eigen::Map<Eigen::VectorXd>(v_out + static_cast<std::ptrdiff_t>(s) * nv, nv) = v;
      double* pos = positions_out + static_cast<std::ptrdiff_t>(s) * 3 * nf;
      double* frc = forces_out + static_cast<std::ptrdiff_t>(s) * 3 * nf;
      double* gap = gaps_out + static_cast<std::ptrdiff_t>(s) * nf;
      double* trq = torques_out + static_cast<std::ptrdiff_t>(s) * n_act;
      const long long step = step0 + s;
      // ABA's first pass (aba.hpp): the joints' placements and the bodies' spatial
      // velocities, in the world
      k.aba.forward(model, data, q_io, v_io);
      for (int j = 0; j < nj; ++j) k.fext[j].setZero();
      // the centre of mass (pinocchio::centerOfMass at q), from ABA's first pass
      Eigen::Map<Vec3>(com_out + 3 * static_cast<std::ptrdiff_t>(s)) = k.aba.centre_of_mass();
      // the grippers' positions and velocities (for the parts of one's own: into
      // their input arrays)
      for (int i = 0; i < nf; ++i) {
        const JointIndex j = k.frame_joint[i];
        const SE3& M = data.oMi[j];
        k.p[i] = M.rotation() * k.frame_point[i] + M.translation();
        k.vel[i] = k.aba.point_velocity(j, k.p[i]);
        Eigen::Map<Vec3>(pos + 3 * i) = k.p[i];
      }
      const double time = static_cast<double>(step) * dt;
      if (parts.grip != nullptr) {
        for (int i = 0; i < nf; ++i) {
          Eigen::Map<Vec3>(parts.positions + 3 * i) = k.p[i];
          Eigen::Map<Vec3>(parts.velocities + 3 * i) = k.vel[i];
        }
        const int code = parts.grip(parts.grip_ctx, step, time, nf, parts.positions,
                                    parts.velocities, anchor, held, parts.forces);
        if (failed(parts, 1, code, parts.forces, 3 * nf)) {
          *stop = 4;
          return s;
        }
      }
      bool over = false;
      for (int i = 0; i < nf; ++i) {
        const Vec3& p = k.p[i];
        const Vec3& vel = k.vel[i];
        Vec3 f;
        if (parts.grip_kind == 0) {
          // Eq. (2), in the Python loop's order of operations
          f = (p - Eigen::Map<const Vec3>(anchor + 3 * i)) * (-K);
          f -= vel * D;
          f *= held[i];
        } else {  // the part's: its grip force masked by held, or its whole force
          f = Eigen::Map<const Vec3>(parts.forces + 3 * i);
          if (parts.grip_kind == 1) f *= held[i];
        }
        // how far below the ground (Terrain.depth_below), the ground's push there and
        // the rock's friction on a gripper that it pushes
        double below = below_none;
        k.foot_touch[i] = 0;
        if (terrain && inside(g, p.x(), p.y()) && p.z() < ceiling(g, p.x(), p.y())) {
          const double h = bicubic(g, p.x(), p.y(), 0, 0);
          below = h - p.z();
          if (push && parts.grip_kind != 2 && (every || held[i] == 0.0) && below > 0.0) {
            Vec3 n;
            const double along = add_ground_force(g, p, vel, h, f, n);
            if (foot_friction && along > 0.0) {  // free, or held and pressed in (`every`)
              const double* a = k.foot_anchors + 3 * i;
              Vec3& keep = k.foot_keep[i];
              keep = Vec3(a[0], a[1], a[2]);
              f += coulomb_friction(p, vel, n, along, k.foot_sticking[i] != 0, keep, g.K, g.D,
                                    k.foot_mu);
              k.foot_touch[i] = 1;
            }
          }
        }
        gap[i] = below;
        Eigen::Map<Vec3>(frc + 3 * i) = f;
        // only a held grip can break; above the safe radius the grip rule decides
        if (parts.breaks == nullptr && held[i] != 0.0 && !over && f.squaredNorm() > holding_sq)
          over = may_break(k.grip, f, k.grip.normals + 3 * i);
      }
      if (parts.breaks != nullptr) {  // the part's rule, at every step
        std::copy(frc, frc + 3 * nf, parts.total);
        const int code = parts.breaks(parts.breaks_ctx, step, time, nf, parts.total,
                                      parts.normals, held, parts.broken);
        if (failed(parts, 2, code, nullptr, 0)) {
          *stop = 4;
          return s;
        }
        for (int i = 0; i < nf; ++i) over = over || parts.broken[i] != 0;
      }
      // Eq. (5), or the part's torques
      const double* phi_s = phi + static_cast<std::ptrdiff_t>(s) * n_act;
      const double* rate_s = rate + static_cast<std::ptrdiff_t>(s) * n_act;
      gen.setZero();
      if (parts.torques != nullptr) {
        for (int j = 0; j < n_act; ++j) {
          parts.angles[j] = q[jq[j]];
          parts.rates[j] = v[jv[j]];
        }
        const int code = parts.torques(parts.torques_ctx, step, time, n_act, parts.angles,
                                       parts.rates, phi_s, rate_s, states, parts.out_torques);
        if (failed(parts, 3, code, parts.out_torques, n_act)) {
          *stop = 4;
          return s;
        }
        for (int j = 0; j < n_act; ++j) {
          trq[j] = parts.out_torques[j];
          gen[jv[j]] = trq[j];
        }
      } else {
        for (int j = 0; j < n_act; ++j) {
          double t = kp * (phi_s[j] - q[jq[j]]) + kd * (rate_s[j] - v[jv[j]]);
          if (limit > 0.0) t = t < -limit ? -limit : (t > limit ? limit : t);
          trq[j] = t;
          gen[jv[j]] = t;
        }
      }
      // the bodies in the rock and the law's forces on them (the built-in one, or the
      // part's: committed below with the rest)
      if (touching) {
        Bodies& b = k.bodies;
        find_touching(k, sphere_anchors, sticking);
        if (b.m > 0 && parts.bodies != nullptr) {
          const int code = parts.bodies(parts.bodies_ctx, step, time, b.m, b.points,
                                        b.velocities, b.depth, b.normals, b.anchors, b.sticking,
                                        b.forces, b.new_anchors);
          // the outputs' finiteness: the forces, then the anchors (indices 3 m on)
          if (failed(parts, 4, code, b.forces, 3 * b.m) ||
              failed(parts, 4, 0, b.new_anchors, 3 * b.m)) {
            if (code == 0 && parts.index >= 0 && first_non_finite(b.forces, 3 * b.m) < 0)
              parts.index += 3 * b.m;
            *stop = 4;
            return s;
          }
        } else if (b.m > 0) {
          body_law(b);
        }
      }
      // the step's statistics, the grippers' stick anchors and the forces on their
      // bodies (after the parts: a step that a part stops leaves no trace)
      if (foot_friction) {
        for (int i = 0; i < nf; ++i) {
          k.foot_sticking[i] = k.foot_touch[i];
          if (k.foot_touch[i]) Eigen::Map<Vec3>(k.foot_anchors + 3 * i) = k.foot_keep[i];
        }
      }
      for (int i = 0; i < nf; ++i) {
        const Vec3 f = Eigen::Map<const Vec3>(frc + 3 * i);
        if (recording)
          use[i] = rec.gripper(k.grip, i, step, f, held[i],
                               k.grip.normals == nullptr ? nullptr : k.grip.normals + 3 * i,
                               gap[i]);
        apply(k, k.frame_joint[i], k.p[i], f);
      }
      // the bodies' contact (after the grippers, as the Python stepper's stage)
      const std::ptrdiff_t row = s;
      if (touching) {
        commit_touching(k, sphere_anchors, sticking, body_out + 3 * row, depth_out + row,
                        deep_out + row, touch_out + row * n_bodies);
        if (recording && deep_out[row] >= 0) rec.deeper(depth_out[row], step, nf + deep_out[row]);
      }
      if (recording && rec.logs(step)) {
        record::Log& log = rec.log;
        const std::ptrdiff_t at = *log.count;
        log.time[at] = static_cast<double>(step) * dt;
        std::copy(q_io, q_io + nq, log.q + at * nq);
        std::copy(v_io, v_io + nv, log.v + at * nv);
        std::copy(phi_s, phi_s + n_act, log.q_des + at * n_act);
        std::copy(rate_s, rate_s + n_act, log.v_des + at * n_act);
        std::copy(pos, pos + 3 * nf, log.positions + at * 3 * nf);
        std::copy(frc, frc + 3 * nf, log.forces + at * 3 * nf);
        std::copy(states, states + nf, log.states + at * nf);
        std::copy(trq, trq + n_act, log.torques + at * n_act);
        std::copy(use, use + nf, log.use + at * nf);
        const double* com_s = com_out + 3 * row;
        std::copy(com_s, com_s + 3, log.com + at * 3);
        for (int j = 0; j < 3; ++j) log.body[at * 3 + j] = touching ? body_out[3 * row + j] : 0.0;
        *log.count = at + 1;
      }
      // the joints' viscous damping (passive, after the torque limit)
      if (k.damped) gen.noalias() -= model.damping.cwiseProduct(v);
      // Eq. (1): the rest of ABA (its passes 2 and 3, with the external forces),
      // then semi-implicit Euler
      const Eigen::VectorXd& acc = k.aba.rest(model, data, k.fext, gen);
      v += acc * dt;
      dq = v * dt;
      k.aba.integrate(q, dq, q_next);
      q = q_next;
      const double vv = v.dot(v);
      if (!(vv < divergence_sq)) {
        *stop = 2;
        return s + 1;
      }
      if (over) {
        *stop = 1;
        return s + 1;
      }
      if (terrain && !inside(g, q[0], q[1])) {
        *stop = 3;
        return s + 1;
      }
    }
    return n;
  } catch (const std::exception& e) {
    last_error = e.what();
    return -1;
  }
}
