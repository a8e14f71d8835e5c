// The grip rule and the run's record in the kernel (issue 20): what
// gripwalk.engine.driver keeps of every step for the Python stepper, computed here per
// step for the native one, so that a run's steps between two events stay in
// compiled code:
//   - grip_use: ContactModel.grip_use of a force at its anchor's normal (its
//     operations, in numpy's order: F . F and F . n summed left to right);
//   - GripStats: the driver's _Stats (the sum and the largest of each gripper's |F|,
//     results.force_norms) and _grip_use (each held grip's largest use, with the
//     force and normal there, from which the driver names its direction);
//   - DepthStats: the driver's _depths (the deepest any gripper or body went below
//     the rock);
//   - Log: the driver's _Log rows of the steps on the log interval.
// Every running maximum takes the first step (then the first gripper) that reaches
// it, as numpy's argmax over a block does; tests/test_native.py holds the record
// equal to the Python stepper's to rounding.
#pragma once

#include <Eigen/Core>

#include <cmath>

namespace record {

using Vec3 = Eigen::Vector3d;

// The grip rule that decides when a held grip may break (gw_set_grip): 0 |F| above
// the holding force (the paper's), 1 that and F . n < 0 (pulling), 2 the holding
// envelope's use above 1 (contact.ContactModel.grip_use). Rules 1 and 2 stop a hair
// early (MAY_MARGIN) so that rounding never hides a break from the driver, which decides.
struct Grip {
  int rule = 0;
  double holding = 1.0;                                   // the holding force [N]
  double pull_off = 0.0, shear = 0.0, compression = 0.0;  // compression <= 0: none
  double friction = 0.0;  // mu: the shear a push holds by the rock's friction (rule 2)
  const double* normals = nullptr;                        // (n_frames, 3), the caller's
};

// The envelope's shear of a tangential part of squared norm tangential_sq under a push
// (>= 0): what the rock's friction mu * push does not hold (contact._envelope_parts).
inline double gripped_shear(const Grip& g, double tangential_sq, double push) {
  const double shear = std::sqrt(tangential_sq);
  if (!(g.friction > 0.0)) return shear;
  const double rest = shear - g.friction * push;
  return rest > 0.0 ? rest : 0.0;
}
constexpr double MAY_MARGIN = 1e-9;

inline double dot(const Vec3& a, const double* b) {
  return a.x() * b[0] + a.y() * b[1] + a.z() * b[2];
}

// Whether a held grip under force f (its |f|^2 above the safe radius's square) may
// break under the grip rule, at its anchor's normal n.
inline bool may_break(const Grip& g, const Vec3& f, const double* n) {
  if (g.rule == 0) return true;
  const Vec3 normal(n[0], n[1], n[2]);
  const double along = f.dot(normal);
  if (g.rule == 1) return along < MAY_MARGIN * f.norm();
  const double pull = along < 0.0 ? -along : 0.0;
  const double push = along > 0.0 ? along : 0.0;
  const double shear = gripped_shear(g, (f - along * normal).squaredNorm(), push);
  double use_sq = (shear * shear) / (g.shear * g.shear) + (pull * pull) / (g.pull_off * g.pull_off);
  if (g.compression > 0.0) use_sq += (push * push) / (g.compression * g.compression);
  return use_sq > (1.0 - MAY_MARGIN) * (1.0 - MAY_MARGIN);
}

// ContactModel.grip_use of force f (|F| = norm) at the upward unit normal n (NULL
// under rule 0, which does not look at it).
inline double grip_use(const Grip& g, const Vec3& f, double norm, const double* n) {
  if (g.rule == 0) return norm / g.holding;
  const double along = dot(f, n);
  if (g.rule == 1) return along < 0.0 ? norm / g.holding : 0.0;
  const Vec3 t(f.x() - along * n[0], f.y() - along * n[1], f.z() - along * n[2]);
  const double pull = -along > 0.0 ? -along : 0.0, push = along > 0.0 ? along : 0.0;
  const double shear = gripped_shear(g, t.x() * t.x() + t.y() * t.y() + t.z() * t.z(), push);
  const double a = shear / g.shear, b = pull / g.pull_off;
  double squared = a * a + b * b;
  if (g.compression > 0.0) {
    const double c = push / g.compression;
    squared = squared + c * c;
  }
  return std::sqrt(squared);
}

// One gripper's statistics (gripwalk.engine.native.GRIP_STATS, a numpy structured dtype
// with this layout); the largest values start at 0 and their steps at -1.
struct GripStats {
  double force_sum;      // the sum of |F| [N] over the steps
  double force_max;      // the largest |F| [N]
  long long force_step;  // the step of it
  double use_max;        // the largest use of the grip while it holds
  long long use_step;    // the step of it
  double use_force[3];   // the force [N] there
  double use_normal[3];  // the anchor's normal there (0 under rule 0)
};

// The deepest any part went below the rock (gripwalk.engine.native.DEPTH_STATS): its depth
// [m] (from 0), its step (-1: none) and the part: gripper i, or n_frames + s for
// sphere s of the bodies.
struct DepthStats {
  double depth;
  long long step;
  long long part;
};

// The logged samples (the driver's _Log: its arrays, the caller's), a row per step
// on the log interval (every `every` steps from step 0), at most `capacity` rows;
// *count, the rows written so far, is the caller's too.
struct Log {
  long long every = 1, capacity = 0;
  long long* count = nullptr;
  double *time = nullptr, *q = nullptr, *v = nullptr, *q_des = nullptr, *v_des = nullptr;
  double *positions = nullptr, *forces = nullptr, *torques = nullptr, *use = nullptr;
  double *body = nullptr, *com = nullptr;
  signed char* states = nullptr;
};

struct Record {
  bool set = false;
  GripStats* grips = nullptr;  // (n_frames)
  DepthStats* depth = nullptr;
  Log log;

  // A gripper's force f at step `step` (held 1.0 or 0.0, the grip's normal n or NULL)
  // and its depth below the rock (-inf above it): returns its grip use.
  double gripper(const Grip& g, int i, long long step, const Vec3& f, double held,
                 const double* n, double below) {
    GripStats& s = grips[i];
    const double norm = std::sqrt(f.x() * f.x() + f.y() * f.y() + f.z() * f.z());
    s.force_sum += norm;
    if (norm > s.force_max) {
      s.force_max = norm;
      s.force_step = step;
    }
    const double use = grip_use(g, f, norm, n) * held;
    if (use > s.use_max) {
      s.use_max = use;
      s.use_step = step;
      for (int j = 0; j < 3; ++j) {
        s.use_force[j] = f[j];
        s.use_normal[j] = n == nullptr ? 0.0 : n[j];
      }
    }
    deeper(below, step, i);
    return use;
  }

  void deeper(double below, long long step, long long part) {
    if (below > depth->depth) {
      depth->depth = below;
      depth->step = step;
      depth->part = part;
    }
  }

  // Whether step `step` is logged (and there is room for it).
  bool logs(long long step) const { return step % log.every == 0 && *log.count < log.capacity; }
};

}  // namespace record
