// The joint targets of a walk plan in compiled code (issue 20): the native
// backend's counterpart of gripwalk.plan.crawl.WalkPlan.joint_targets.
//
// Plain C++17 and <cmath> (no Pinocchio, no Eigen: it compiles in a second); linked
// into the kernel's shared library beside step.cpp, with a C API of its own
// (gw_plan_*). Each formula mirrors the Python reference, operation by operation and
// in the same order where the text below does not say otherwise, so that the two
// agree to rounding (tests/test_native_targets.py):
//
//   - paths: gripwalk.plan.trajectory.Path.evaluate and _evaluate_polynomial (the
//     segment whose t0 is the last <= t, its ends held before and after the path;
//     degree 3 as Eq. (3) is written, any other degree by Horner's rule);
//   - gripper targets: WalkPlan.gripper_targets (a standing leg at its foothold
//     after the swings it has ended, a swinging one on its swing's path for
//     t_start <= t < t_end), relative to WalkPlan.base_targets (level base);
//   - the paper's leg: AnalyticLegIK.inverse (its operations), then .jacobian and
//     .joint_velocities fused: the Jacobian's sines and cosines from the inverse's
//     triangle instead of sin and cos of the angles, its block structure solved
//     directly instead of numpy's LU (the same rates to rounding, a third of the
//     transcendental calls);
//   - any other leg: NumericLegIK's sequential solve (_inverse_in_order,
//     _solve_warm, _solve with the damping, step limit and stop rule of
//     _solve_batch), its kinematics ChainGeometry.kinematics_t, the rates by
//     chain.solve3 (Cramer's rule) on the Jacobian at the answer. Each block's first
//     target starts from the seed, as WalkPlan.joint_targets (which passes no
//     ``initial``) does; the second from the first's answer, the others from the
//     last two answers extrapolated while they are close (_inverse_in_order).
//
// A target out of reach (or a solve that does not converge) makes gw_plan_targets
// return 1 with the leg and the row: the Python side then computes that block with
// the reference, which raises gripwalk's UnreachableTargetError.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <new>
#include <string>
#include <vector>

#define GW_TARGETS_API extern "C" __attribute__((visibility("default")))

namespace {

thread_local std::string targets_error;  // read by gw_plan_last_error

// --- paths (gripwalk.plan.trajectory.Path) -------------------------------------------------
struct PathData {
  std::vector<double> t0s;   // (n) segments' start times [s]
  std::vector<double> coef;  // (n, rows, 3): row k multiplies (t - t0)^k
  int rows = 4;              // the polynomials' degree + 1, 4 at least
  double start[3], end[3];   // held before t0 and after tf
  double t0, tf;
};

// Path.evaluate for one time: position and velocity (3 each).
void evaluate(const PathData& path, double t, double* pos, double* vel) {
  if (t < path.t0 || t > path.tf) {
    const double* held = t < path.t0 ? path.start : path.end;
    for (int i = 0; i < 3; ++i) {
      pos[i] = held[i];
      vel[i] = 0.0;
    }
    return;
  }
  // searchsorted(t0s, t, side="right") - 1, clipped to the segments
  const int n = static_cast<int>(path.t0s.size());
  int index = static_cast<int>(std::upper_bound(path.t0s.begin(), path.t0s.end(), t) -
                               path.t0s.begin()) -
              1;
  index = std::min(std::max(index, 0), n - 1);
  const double h = t - path.t0s[index];
  const int rows = path.rows;
  const double* a = &path.coef[3 * rows * index];
  if (rows == 4) {
    for (int i = 0; i < 3; ++i) {
      const double a0 = a[i], a1 = a[3 + i], a2 = a[6 + i], a3 = a[9 + i];
      pos[i] = a0 + h * (a1 + h * (a2 + h * a3));
      vel[i] = a1 + h * (2.0 * a2 + 3.0 * h * a3);
    }
    return;
  }
  const int degree = rows - 1;
  for (int i = 0; i < 3; ++i) {
    double p = a[3 * degree + i];
    for (int k = degree - 1; k >= 0; --k) p = a[3 * k + i] + h * p;
    double v = static_cast<double>(degree) * a[3 * degree + i];
    for (int k = degree - 1; k >= 1; --k) v = static_cast<double>(k) * a[3 * k + i] + h * v;
    pos[i] = p;
    vel[i] = v;
  }
}

// --- the legs' inverse kinematics ---------------------------------------------------
constexpr double kPi = 3.141592653589793;
constexpr double kTwoPi = 2.0 * kPi;

// numpy's float remainder (Python's %: the sign of the divisor), for b > 0.
double py_mod(double a, double b) {
  double mod = std::fmod(a, b);
  if (mod != 0.0) {
    if ((b < 0.0) != (mod < 0.0)) mod += b;
  } else {
    mod = std::copysign(0.0, b);
  }
  return mod;
}

// kinematics._wrap
double wrap(double angle) { return py_mod(angle + kPi, kTwoPi) - kPi; }

struct Analytic {  // AnalyticLegIK
  double hip[3], yaw, l1, l2, l3;
};

struct Chain {  // NumericLegIK with its ChainGeometry: two or three joints (n)
  int n = 3;
  double maps[3][27];         // per joint: rows of [R; R [a]x; R a a^T] (revolute) or R
  double axes_parent[3][3];   // R_k a_k
  double translations[3][3];  // p_k
  bool revolute[3];
  double tip[3];  // the gripper in the last joint's frame
  double lower[3], upper[3], seed[3];
  double tolerance;
  int max_iterations;
  // the solver's constants, numeric_ik's (gw_plan_set_numeric): _DAMPING_FLOOR [m^2],
  // _MAX_STEP [rad], _LIMIT_SLACK [rad], _EXTRAPOLATE_BELOW [rad]
  double damping_floor, max_step, limit_slack, extrapolate_below;
};

struct Leg {
  int kind = 0;  // 0 not set, 1 analytic, 2 numeric
  Analytic analytic{};
  Chain chain{};
  std::vector<int> swings;           // the leg's swings in plan order (non-overlapping)
  std::vector<double> swing_starts;  // their t_start, ascending
  std::vector<double> ends;          // their t_end, ascending
};

struct Plan {
  int n_legs = 0;
  PathData base;
  std::vector<PathData> swing_paths;
  std::vector<double> swing_start, swing_end;
  std::vector<double> footholds;  // (rows, n_legs, 3)
  int foothold_rows = 0;
  std::vector<Leg> legs;
};

// AnalyticLegIK.inverse for one target (the angles, in its operations), false when
// it is out of reach; and the rates for the target's velocity, AnalyticLegIK's
// Jacobian solved for it: the Jacobian's sines and cosines come from the inverse's
// own triangle (the hip's yaw plus joint 1 is the target's bearing; joint 2 is the
// angle to the target less the knee triangle's), not from sin and cos of the
// angles, and its structure (joint 1 alone moves the gripper across the leg's
// plane) leaves a 2 x 2 solve. tests/test_native_targets.py holds both to numpy.
bool analytic_inverse(const Analytic& ik, const double* target, const double* velocity,
                      double* angles, double* rates) {
  const double rel[3] = {target[0] - ik.hip[0], target[1] - ik.hip[1], target[2] - ik.hip[2]};
  const double l1 = ik.l1, l2 = ik.l2, l3 = ik.l3;
  const double horizontal = std::hypot(rel[0], rel[1]);
  const double radial = horizontal - l1;
  const double up = rel[2];
  const double dist_sq = radial * radial + up * up;
  const double cos3 = (dist_sq - l2 * l2 - l3 * l3) / (2.0 * l2 * l3);
  if (std::fabs(cos3) > 1.0 + 1e-12 || horizontal < 1e-9 || !std::isfinite(cos3)) return false;
  const double t3 = -std::acos(std::min(std::max(cos3, -1.0), 1.0));
  const double s3 = std::sin(t3), c3 = std::cos(t3);
  const double knee_x = l2 + l3 * c3, knee_y = l3 * s3;
  const double t2 = std::atan2(up, radial) - std::atan2(knee_y, knee_x);
  const double t1 = wrap(std::atan2(rel[1], rel[0]) - ik.yaw);
  angles[0] = t1;
  angles[1] = t2;
  angles[2] = t3;
  // cos and sin of t2 = atan2(up, radial) - atan2(knee_y, knee_x): the knee's
  // vector is as long as the target's, |(knee_x, knee_y)|^2 = dist_sq
  const double c2 = (radial * knee_x + up * knee_y) / dist_sq;
  const double s2 = (up * knee_x - radial * knee_y) / dist_sq;
  const double c23 = c2 * c3 - s2 * s3, s23 = s2 * c3 + c2 * s3;
  const double c = rel[0] / horizontal, s = rel[1] / horizontal;  // of yaw + t1
  const double reach = l1 + l2 * c2 + l3 * c23;
  const double d_radial_2 = -l2 * s2 - l3 * s23, d_radial_3 = -l3 * s23;
  const double d_up_2 = l2 * c2 + l3 * c23, d_up_3 = l3 * c23;
  // the velocity across the leg's plane and along it
  const double across = c * velocity[1] - s * velocity[0];
  const double along = c * velocity[0] + s * velocity[1];
  const double det = d_radial_2 * d_up_3 - d_radial_3 * d_up_2;
  rates[0] = across / reach;
  rates[1] = (along * d_up_3 - d_radial_3 * velocity[2]) / det;
  rates[2] = (d_radial_2 * velocity[2] - d_up_2 * along) / det;
  return true;
}

// chain._cross: a x b
inline void cross(const double* a, const double* b, double* out) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

// chain.solve3: Cramer's rule, m row-major 3 x 3
void cramer_solve3(const double* m, const double* rhs, double* x) {
  const double a0[3] = {m[0], m[3], m[6]}, a1[3] = {m[1], m[4], m[7]}, a2[3] = {m[2], m[5], m[8]};
  double c0[3], c1[3], c2[3];
  cross(a1, a2, c0);
  cross(a2, a0, c1);
  cross(a0, a1, c2);
  const double det = a0[0] * c0[0] + a0[1] * c0[1] + a0[2] * c0[2];
  x[0] = (c0[0] * rhs[0] + c0[1] * rhs[1] + c0[2] * rhs[2]) / det;
  x[1] = (c1[0] * rhs[0] + c1[1] * rhs[1] + c1[2] * rhs[2]) / det;
  x[2] = (c2[0] * rhs[0] + c2[1] * rhs[1] + c2[2] * rhs[2]) / det;
}

// ChainGeometry._column: joint k's Jacobian column in its parent's frame
void column(const Chain& g, int k, const double* tip, double* out) {
  const double* axis = g.axes_parent[k];
  if (!g.revolute[k]) {
    for (int i = 0; i < 3; ++i) out[i] = axis[i];
    return;
  }
  const double* p = g.translations[k];
  const double r[3] = {tip[0] - p[0], tip[1] - p[1], tip[2] - p[2]};
  out[0] = axis[1] * r[2] - axis[2] * r[1];
  out[1] = axis[2] * r[0] - axis[0] * r[2];
  out[2] = axis[0] * r[1] - axis[1] * r[0];
}

// ChainGeometry._move: m vectors x (m, 3) of joint k's frame in its parent's; slot 0
// (the tip) is a point, the others directions.
void move(const Chain& g, int k, const double (*x)[3], int m, double c, double s, double q,
          double (*out)[3]) {
  const double* mp = g.maps[k];
  for (int j = 0; j < m; ++j) {
    const double* v = x[j];
    double f[9];
    const int rows = g.revolute[k] ? 9 : 3;
    for (int r = 0; r < rows; ++r)
      f[r] = mp[3 * r] * v[0] + mp[3 * r + 1] * v[1] + mp[3 * r + 2] * v[2];
    for (int i = 0; i < 3; ++i) {
      if (g.revolute[k]) {
        out[j][i] = f[i] * c + f[3 + i] * s + f[6 + i] * (1.0 - c);
      } else {
        out[j][i] = f[i];
        if (j == 0) out[j][i] += g.axes_parent[k][i] * q;
      }
      if (j == 0) out[j][i] += g.translations[k][i];
    }
  }
}

// ChainGeometry.kinematics_t for one sample: the tip [m] and the Jacobian (3 x n,
// row-major)
void chain_kinematics(const Chain& g, const double* q, double* tip, double* jac) {
  double c[3], s[3];
  for (int k = 0; k < g.n; ++k) {
    c[k] = std::cos(q[k]);
    s[k] = std::sin(q[k]);
  }
  if (g.n == 2) {  // the loop of kinematics_t for two joints
    double x2[1][3], x1[2][3], joined[2][3], col0[3];
    const double tip2[1][3] = {{g.tip[0], g.tip[1], g.tip[2]}};
    move(g, 1, tip2, 1, c[1], s[1], q[1], x2);
    std::memcpy(joined[0], x2[0], sizeof x2[0]);
    column(g, 1, x2[0], joined[1]);
    move(g, 0, joined, 2, c[0], s[0], q[0], x1);
    column(g, 0, x1[0], col0);
    for (int i = 0; i < 3; ++i) {
      tip[i] = x1[0][i];
      jac[2 * i + 0] = col0[i];
      jac[2 * i + 1] = x1[1][i];
    }
    return;
  }
  double x3[1][3], x2[2][3], x1[3][3];
  const double tip3[1][3] = {{g.tip[0], g.tip[1], g.tip[2]}};
  move(g, 2, tip3, 1, c[2], s[2], q[2], x3);
  double joined2[2][3];
  std::memcpy(joined2[0], x3[0], sizeof x3[0]);
  column(g, 2, x3[0], joined2[1]);
  move(g, 1, joined2, 2, c[1], s[1], q[1], x2);
  double joined1[3][3];
  std::memcpy(joined1[0], x2[0], sizeof x2[0]);
  column(g, 1, x2[0], joined1[1]);
  std::memcpy(joined1[2], x2[1], sizeof x2[1]);
  move(g, 0, joined1, 3, c[0], s[0], q[0], x1);
  double col0[3];
  column(g, 0, x1[0], col0);
  for (int i = 0; i < 3; ++i) {
    tip[i] = x1[0][i];
    jac[3 * i + 0] = col0[i];
    jac[3 * i + 1] = x1[1][i];
    jac[3 * i + 2] = x1[2][i];
  }
}

// chain.solve2: Cramer's rule, m row-major 2 x 2
void solve2(const double* m, const double* rhs, double* x) {
  const double det = m[0] * m[3] - m[1] * m[2];
  x[0] = (m[3] * rhs[0] - m[1] * rhs[1]) / det;
  x[1] = (m[0] * rhs[1] - m[2] * rhs[0]) / det;
}

// Two joints' least squares, (J^T J + d I)^-1 J^T x (J 3 x 2 row-major): numeric_ik's
// solve2 of _normal and _project; the IK's step (x the error, d its damping) and the
// rates (x the velocity, d = 0: joint_velocities)
void two_joint_solve(const double* jac, const double* x, double damping, double* out) {
  double m[4], r[2];
  for (int a = 0; a < 2; ++a) {
    for (int b = 0; b < 2; ++b)
      m[2 * a + b] = jac[a] * jac[b] + jac[2 + a] * jac[2 + b] + jac[4 + a] * jac[4 + b];
    r[a] = jac[a] * x[0] + jac[2 + a] * x[1] + jac[4 + a] * x[2];
  }
  m[0] += damping;
  m[3] += damping;
  solve2(m, r, out);
}

// The damped least-squares step of three joints, J^T (J J^T + d I)^-1 e
void three_joint_step(const double* jac, const double* e, double damping, double* step) {
  double system[9];
  for (int i = 0; i < 3; ++i)  // J J^T
    for (int j = 0; j < 3; ++j) {
      const double* a = jac + 3 * i;
      const double* b = jac + 3 * j;
      system[3 * i + j] = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    }
  for (int i = 0; i < 3; ++i) system[4 * i] += damping;
  double y[3];
  cramer_solve3(system, e, y);
  for (int k = 0; k < 3; ++k) step[k] = jac[k] * y[0] + jac[3 + k] * y[1] + jac[6 + k] * y[2];
}

// NumericLegIK._solve (the iteration of _solve_batch): from ``guess`` (at least one
// step with step_first); the answer, the Jacobian at it and whether it converged.
bool chain_solve(const Chain& g, const double* target, const double* guess, double* angles,
                 double* jac, bool step_first = false) {
  const int n = g.n;
  double q[3] = {guess[0], guess[1], n > 2 ? guess[2] : 0.0};
  const double tol_sq = g.tolerance * g.tolerance;
  for (int it = 0; it < g.max_iterations; ++it) {
    double pos[3];
    chain_kinematics(g, q, pos, jac);
    const double e[3] = {target[0] - pos[0], target[1] - pos[1], target[2] - pos[2]};
    const double residual_sq = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
    if (residual_sq < tol_sq && (it > 0 || !step_first)) {
      // a revolute joint's angle is defined modulo 2 pi: the turn nearest the guess
      for (int i = 0; i < n; ++i) {
        const double turns =
            std::nearbyint((q[i] - guess[i]) / kTwoPi) * (g.revolute[i] ? 1.0 : 0.0);
        angles[i] = q[i] - kTwoPi * turns;
      }
      return true;
    }
    const double damping = residual_sq + g.damping_floor;
    double step[3] = {0.0, 0.0, 0.0};
    if (n == 2) {
      two_joint_solve(jac, e, damping, step);
    } else {
      three_joint_step(jac, e, damping, step);
    }
    double norm = 0.0;
    for (int k = 0; k < n; ++k) norm = std::max(norm, std::fabs(step[k]));
    if (norm > g.max_step) {
      const double scale = g.max_step / norm;
      for (int k = 0; k < n; ++k) step[k] *= scale;
    }
    for (int k = 0; k < n; ++k) q[k] = q[k] + step[k];
  }
  for (int k = 0; k < n; ++k) angles[k] = q[k];
  return false;
}

// NumericLegIK._violation
double violation(const Chain& g, const double* a) {
  double worst = 0.0;
  for (int i = 0; i < g.n; ++i)
    worst = std::max(worst, std::max(g.lower[i] - a[i], a[i] - g.upper[i]));
  return worst;
}

// NumericLegIK._solve_warm: from ``guess``, again from the seed when that fails or
// leaves the limits (unless the guess is the seed).
bool chain_solve_warm(const Chain& g, const double* target, const double* guess, bool from_seed,
                      double* angles, double* jac, bool step_first = false) {
  bool ok = chain_solve(g, target, guess, angles, jac, step_first);
  if ((!ok || violation(g, angles) > g.limit_slack) && !from_seed) {
    double retry[3], retry_jac[9];
    if (chain_solve(g, target, g.seed, retry, retry_jac) &&
        (!ok || violation(g, retry) < violation(g, angles))) {
      std::memcpy(angles, retry, sizeof(double) * g.n);
      std::memcpy(jac, retry_jac, sizeof retry_jac);
      ok = true;
    }
  }
  return ok;
}

bool read_path(PathData& path, int n, int rows, const double* t0s, const double* coef,
               const double* start, const double* end, double t0, double tf) {
  if (n < 1 || rows < 4 || rows > 16) return false;
  path.rows = rows;
  path.t0s.assign(t0s, t0s + n);
  path.coef.assign(coef, coef + 3 * rows * n);
  for (int i = 0; i < 3; ++i) {
    path.start[i] = start[i];
    path.end[i] = end[i];
  }
  path.t0 = t0;
  path.tf = tf;
  return true;
}

}  // namespace

GW_TARGETS_API int gw_targets_version() { return 5; }

GW_TARGETS_API const char* gw_plan_last_error() { return targets_error.c_str(); }

// A plan: its base path; its swings (leg 0-based, t_start, t_end, each path's number
// of segments, then all segments' t0 and (rows, 3) coefficients in swing order, each
// path's start, end (3 each), t0 and tf); the footholds (rows, n_legs, 3); each
// path's rows (its degree + 1, 4 to 16: the base's, then the swings'). Paths are 3-D. The legs' IK is set afterwards (gw_plan_set_analytic / gw_plan_set_numeric).
GW_TARGETS_API void* gw_plan_create(int n_legs, int base_n, const double* base_t0s,
                                    const double* base_coef, const double* base_ends,
                                    int n_swings, const int* swing_leg,
                                    const double* swing_times, const int* swing_n,
                                    const double* swing_t0s, const double* swing_coef,
                                    const double* swing_ends, int foothold_rows,
                                    const double* footholds, const int* path_rows) {
  try {
    if (n_legs < 1 || foothold_rows < 1) {
      targets_error = "a plan needs legs and footholds";
      return nullptr;
    }
    auto plan = new Plan();
    plan->n_legs = n_legs;
    plan->legs.resize(n_legs);
    // base_ends: start (3), end (3), t0, tf
    if (!read_path(plan->base, base_n, path_rows[0], base_t0s, base_coef, base_ends,
                   base_ends + 3, base_ends[6], base_ends[7])) {
      delete plan;
      targets_error = "the base path has no segment";
      return nullptr;
    }
    plan->swing_paths.resize(n_swings);
    int offset = 0, coef_offset = 0;
    for (int s = 0; s < n_swings; ++s) {
      const int leg = swing_leg[s];
      const double* ends = swing_ends + 8 * s;
      if (leg < 0 || leg >= n_legs ||
          !read_path(plan->swing_paths[s], swing_n[s], path_rows[1 + s], swing_t0s + offset,
                     swing_coef + coef_offset, ends, ends + 3, ends[6], ends[7])) {
        delete plan;
        targets_error = "swing " + std::to_string(s) + " has a bad leg or no segment";
        return nullptr;
      }
      offset += swing_n[s];
      coef_offset += 3 * path_rows[1 + s] * swing_n[s];
      plan->swing_start.push_back(swing_times[2 * s]);
      plan->swing_end.push_back(swing_times[2 * s + 1]);
      Leg& l = plan->legs[leg];
      if (!l.swings.empty() && (swing_times[2 * s] < l.swing_starts.back() ||
                                swing_times[2 * s] < l.ends.back())) {
        delete plan;
        targets_error = "the swings of leg " + std::to_string(leg + 1) + " overlap";
        return nullptr;
      }
      l.swings.push_back(s);
      l.swing_starts.push_back(swing_times[2 * s]);
      l.ends.push_back(swing_times[2 * s + 1]);
      if (static_cast<int>(l.ends.size()) >= foothold_rows) {
        delete plan;
        targets_error = "more swings than footholds for leg " + std::to_string(leg + 1);
        return nullptr;
      }
    }
    plan->foothold_rows = foothold_rows;
    plan->footholds.assign(footholds, footholds + foothold_rows * n_legs * 3);
    return plan;
  } catch (const std::bad_alloc&) {
    targets_error = "out of memory";
    return nullptr;
  }
}

GW_TARGETS_API void gw_plan_destroy(void* handle) { delete static_cast<Plan*>(handle); }

// The paper's leg: hip (3) [m], yaw [rad], lengths l1, l2, l3 [m].
GW_TARGETS_API int gw_plan_set_analytic(void* handle, int leg, const double* hip, double yaw,
                                        const double* lengths) {
  auto plan = static_cast<Plan*>(handle);
  if (leg < 0 || leg >= plan->n_legs) return -1;
  Leg& l = plan->legs[leg];
  l.kind = 1;
  for (int i = 0; i < 3; ++i) l.analytic.hip[i] = hip[i];
  l.analytic.yaw = yaw;
  l.analytic.l1 = lengths[0];
  l.analytic.l2 = lengths[1];
  l.analytic.l3 = lengths[2];
  return 0;
}

// Any other leg of n (2 or 3) joints: per joint its map (27 doubles: the (9, 3) rows
// for a revolute joint, else the (3, 3) rotation and zeros), its axis in its parent's
// frame (3), its translation (3), revolute (1 or 0); the tip (3); lower, upper, seed
// (n each); the tolerance [m] and the iterations per target; the solver's constants
// (4: numeric_ik's _DAMPING_FLOOR, _MAX_STEP, _LIMIT_SLACK, _EXTRAPOLATE_BELOW).
GW_TARGETS_API int gw_plan_set_numeric(void* handle, int leg, int n, const double* maps,
                                       const double* axes_parent, const double* translations,
                                       const int* revolute, const double* tip, const double* lower,
                                       const double* upper, const double* seed, double tolerance,
                                       int max_iterations, const double* constants) {
  auto plan = static_cast<Plan*>(handle);
  if (leg < 0 || leg >= plan->n_legs) return -1;
  if (n < 2 || n > 3) return -1;
  Leg& l = plan->legs[leg];
  Chain& g = l.chain;
  g.n = n;
  for (int k = 0; k < 3; ++k) g.tip[k] = tip[k];
  for (int k = 0; k < n; ++k) {
    std::memcpy(g.maps[k], maps + 27 * k, sizeof g.maps[k]);
    for (int i = 0; i < 3; ++i) {
      g.axes_parent[k][i] = axes_parent[3 * k + i];
      g.translations[k][i] = translations[3 * k + i];
    }
    g.revolute[k] = revolute[k] != 0;
    g.lower[k] = lower[k];
    g.upper[k] = upper[k];
    g.seed[k] = seed[k];
  }
  g.tolerance = tolerance;
  g.max_iterations = max_iterations;
  g.damping_floor = constants[0];
  g.max_step = constants[1];
  g.limit_slack = constants[2];
  g.extrapolate_below = constants[3];
  l.kind = 2;
  return 0;
}

// WalkPlan.gripper_targets of leg k at time t: position [m] and velocity [m/s] (3
// each): at its foothold after the swings it has ended, on its swing's path for
// t_start <= t < t_end.
static void gripper_target(const Plan& plan, int k, double t, double* pos, double* vel) {
  const Leg& l = plan.legs[k];
  // the swings ended by t: searchsorted(ends, t, side="right")
  const int done =
      static_cast<int>(std::upper_bound(l.ends.begin(), l.ends.end(), t) - l.ends.begin());
  const double* foothold = &plan.footholds[(done * plan.n_legs + k) * 3];
  for (int j = 0; j < 3; ++j) {
    pos[j] = foothold[j];
    vel[j] = 0.0;
  }
  // the swing that started last by t, if t is before its end
  const int started = static_cast<int>(
      std::upper_bound(l.swing_starts.begin(), l.swing_starts.end(), t) - l.swing_starts.begin());
  if (started > 0) {
    const int s = l.swings[started - 1];
    if (t >= plan.swing_start[s] && t < plan.swing_end[s])
      evaluate(plan.swing_paths[s], t, pos, vel);
  }
}

// The planned base and gripper positions [m] at n times [s] (any order):
// WalkPlan.base_targets (base (n, 3)) and .gripper_targets (grippers (n, n_legs, 3)).
GW_TARGETS_API void gw_plan_positions(void* handle, long long n, const double* times,
                                      double* base, double* grippers) {
  const Plan& plan = *static_cast<Plan*>(handle);
  double vel[3];
  for (long long i = 0; i < n; ++i) {
    const double t = times[i];
    evaluate(plan.base, t, base + 3 * i, vel);
    for (int k = 0; k < plan.n_legs; ++k)
      gripper_target(plan, k, t, grippers + 3 * (i * plan.n_legs + k), vel);
  }
}

// The joint targets of steps k0 .. k0 + n - 1 (times (k0 + i) dt [s]; or, where
// `times` is not NULL, at its n times [s], in order): angles [rad] and rates [rad/s],
// (n, the legs' joints) row-major, leg by leg. Returns 0, 1 when a target is out of
// reach or a solve does not converge (``failed``: its leg 0-based and row), -1 when a
// leg's IK is not set.
GW_TARGETS_API int gw_plan_targets(void* handle, long long k0, int n, double dt, double* angles,
                                   double* rates, int* failed, const double* times) {
  const Plan& plan = *static_cast<Plan*>(handle);
  const int n_legs = plan.n_legs;
  std::vector<int> offset(n_legs + 1, 0);  // each leg's first column
  for (int k = 0; k < n_legs; ++k) {
    const Leg& l = plan.legs[k];
    if (l.kind == 0) {
      targets_error = "a leg's IK is not set";
      return -1;
    }
    offset[k + 1] = offset[k] + (l.kind == 1 ? 3 : l.chain.n);
  }
  const int width = offset[n_legs];
  // each numeric leg's last answer and the one before it
  std::vector<double> guess(width), before(width);
  for (int i = 0; i < n; ++i) {
    const double t = times != nullptr ? times[i] : static_cast<double>(k0 + i) * dt;
    double base_pos[3], base_vel[3];
    evaluate(plan.base, t, base_pos, base_vel);
    for (int k = 0; k < n_legs; ++k) {
      const Leg& l = plan.legs[k];
      double grip_pos[3], grip_vel[3];
      gripper_target(plan, k, t, grip_pos, grip_vel);
      const double rel_pos[3] = {grip_pos[0] - base_pos[0], grip_pos[1] - base_pos[1],
                                 grip_pos[2] - base_pos[2]};
      const double rel_vel[3] = {grip_vel[0] - base_vel[0], grip_vel[1] - base_vel[1],
                                 grip_vel[2] - base_vel[2]};
      const int o = offset[k];
      double* phi = angles + static_cast<long long>(i) * width + o;
      double* rate = rates + static_cast<long long>(i) * width + o;
      double jac[9];
      bool ok;
      if (l.kind == 1) {
        ok = analytic_inverse(l.analytic, rel_pos, rel_vel, phi, rate);
      } else {
        const Chain& g = l.chain;
        const bool from_seed = i == 0;
        // NumericLegIK._inverse_in_order's start: the seed, the last answer, then the
        // last two extrapolated while they differ by less than extrapolate_below
        bool smooth = i >= 2;
        for (int j = 0; j < g.n && smooth; ++j)
          smooth = std::fabs(guess[o + j] - before[o + j]) < g.extrapolate_below;
        double start[3] = {0.0, 0.0, 0.0};
        for (int j = 0; j < g.n; ++j)
          start[j] = from_seed ? g.seed[j]
                     : smooth  ? 2.0 * guess[o + j] - before[o + j]
                               : guess[o + j];
        ok = chain_solve_warm(g, rel_pos, start, from_seed, phi, jac, smooth);
        if (ok) {
          for (int j = 0; j < g.n; ++j) {
            before[o + j] = guess[o + j];
            guess[o + j] = phi[j];
          }
          if (g.n == 2)
            two_joint_solve(jac, rel_vel, 0.0, rate);
          else
            cramer_solve3(jac, rel_vel, rate);
        }
      }
      if (!ok) {
        failed[0] = k;
        failed[1] = i;
        return 1;
      }
    }
  }
  return 0;
}
