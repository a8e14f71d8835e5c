// The stability margins of a run's logged samples in compiled code: the native
// backend's counterpart of gripwalk.analysis.stability.margin_series.
//
// Plain C++17 and <cmath> (no Pinocchio, no Eigen); linked into the kernel's shared
// library beside step.cpp and targets.cpp, with a C API of its own (gw_margins*).
// Each formula mirrors the Python reference, operation by operation and in the same
// order, so that the two agree bit for bit on x86-64 (tests/test_native_margins.py):
//
//   - margin_series: the gravito-inertial acceleration g - a per sample; fewer than
//     two grasping grippers give -inf, -inf and the edge (0, 0). The reference
//     groups the samples by grasp pattern to vectorise them; every operation of
//     _margins is per sample, so here each sample is computed on its own, its
//     grasping grippers gathered in leg order; its support polygon is the grippers
//     in leg order where they make a convex polygon (_convex_in_order), else their
//     convex hull (support_hull), the others inside it;
//   - _margins: the edges' unit axes, the CoM's offsets from their lines, the inner
//     sides (the segment case for two grippers, the centroid's side for three or
//     more), the moments, the tumble margins, the faces of the stability polyhedron
//     and their margins; the smallest tumble margin (numpy's minimum.reduce) and
//     the weakest face (argmin);
//   - _grip (three or four grippers: the one or two other grippers of each edge)
//     and _grip_all (any other number: every gripper's term, the edge's ends
//     masked by a factor 0);
//   - _unit, _perpendicular, _norm and _cross.
//
// numpy's einsum "...i,...i->..." (the dot products of _perpendicular, _norm and
// _margins) does not add the three products in order: its inner loop (SSE2 on
// x86-64, two lanes, no fused multiply-add) sums (x0 y0 + x2 y2) + x1 y1, each lane
// from +0. dot() below sums in that order. numpy built for another platform (a
// fused multiply-add, other lanes) can differ from it in the last bits.

#include <algorithm>
#include <cmath>
#include <limits>
#include <new>
#include <vector>

#define GW_MARGINS_API extern "C" __attribute__((visibility("default")))

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kOnEdge = 1e-12;  // _margins' on_edge: the CoM on the edge's line [m]

// einsum("...i,...i->...", x, y) for one vector: the two lanes of its SSE2 loop
// (lane 0 gets x0 y0 then x2 y2, lane 1 x1 y1), each from +0, then their sum.
inline double dot(const double* x, const double* y) {
  const double lane0 = (x[0] * y[0] + 0.0) + x[2] * y[2];
  const double lane1 = x[1] * y[1] + 0.0;
  return lane0 + lane1;
}

// stability._norm
inline double norm(const double* x) { return std::sqrt(dot(x, x)); }

// stability._unit: x / |x|, x itself where |x| is 0 (or not a number)
inline void unit(const double* x, double* out) {
  const double size = norm(x);
  const double divisor = size > 0.0 ? size : 1.0;
  for (int i = 0; i < 3; ++i) out[i] = x[i] / divisor;
}

// stability._perpendicular: x - (x . u) u
inline void perpendicular(const double* x, const double* u, double* out) {
  const double along = dot(x, u);
  for (int i = 0; i < 3; ++i) out[i] = x[i] - along * u[i];
}

// stability._cross: a x b
inline void cross(const double* a, const double* b, double* out) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

// The distance of point p from the line through a along the unit vector u (the
// distances of _grip and _grip_all).
inline double distance(const double* p, const double* a, const double* u) {
  const double offset[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  double across[3];
  perpendicular(offset, u, across);
  return norm(across);
}

// Scratch space for one sample's k grasping grippers: their positions and holding
// forces, and per edge the unit axis, the CoM's offset and the inner side.
struct Stance {
  std::vector<double> points, holding, u, r, w;
  std::vector<double> tumble, faces;
  // every grasping gripper in leg order (its centroid is the inner side), and those
  // inside the support polygon with their holding forces
  std::vector<double> every, inner, inner_holding;
  int n_every = 0, n_inner = 0;
  std::vector<int> order, hull;  // support_hull's scratch
  explicit Stance(int n)
      : points(3 * n), holding(n), u(3 * n), r(3 * n), w(3 * n), tumble(n), faces(n),
        every(3 * n), inner(3 * n), inner_holding(n), order(n), hull(2 * n + 2) {}
};

// stability._turns: the z of (b - a) x (c - a) seen from above
inline double turns(const double* a, const double* b, const double* c) {
  return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
}

// stability._convex_in_order for one stance of k grasping grippers (st.every)
bool convex_in_order(const Stance& st, int k) {
  if (k <= 3) return true;
  if (k > 4) return false;
  bool positive = true, negative = true, lost = false;
  const double* p = st.every.data();
  for (int e = 0; e < k; ++e) {
    const double t = turns(p + 3 * e, p + 3 * ((e + 1) % k), p + 3 * ((e + 2) % k));
    positive = positive && t > 0.0;
    negative = negative && t < 0.0;
    lost = lost || !std::isfinite(t);  // not finite or overflowing: leg order
  }
  return positive || negative || lost;
}

// stability.support_hull of the k grasping grippers st.every: the corners' indices
// into st.hull (returns their count), Andrew's monotone chain on (x, y, index).
int support_hull(Stance& st, int k) {
  const double* p = st.every.data();
  std::vector<int>& order = st.order;
  for (int i = 0; i < k; ++i) order[i] = i;
  std::sort(order.begin(), order.begin() + k, [p](int i, int j) {
    if (p[3 * i] != p[3 * j]) return p[3 * i] < p[3 * j];
    if (p[3 * i + 1] != p[3 * j + 1]) return p[3 * i + 1] < p[3 * j + 1];
    return i < j;
  });
  std::vector<int>& hull = st.hull;
  int size = 0;
  bool lost = false;
  auto chain = [&](int from, int step, int count) {
    const int start = size;
    for (int c = 0; c < count; ++c) {
      const int i = order[from + step * c];
      while (size - start >= 2) {
        const double turn = turns(p + 3 * hull[size - 2], p + 3 * hull[size - 1], p + 3 * i);
        lost = lost || !std::isfinite(turn);
        if (!(turn <= 0.0)) break;
        --size;
      }
      hull[size++] = i;
    }
    --size;  // the chain's last point starts the other chain
  };
  chain(0, 1, k);
  chain(k - 1, -1, k);
  bool finite = true;
  for (int i = 0; i < k; ++i)
    finite = finite && std::isfinite(p[3 * i]) && std::isfinite(p[3 * i + 1]);
  if (lost || !finite) {  // leg order, none inside
    for (int i = 0; i < k; ++i) hull[i] = i;
    return k;
  }
  if (size < 3) {  // on one line: its ends
    hull[0] = order[0];
    hull[1] = order[k - 1];
    size = 2;
  }
  return size;
}

// _margins' grip of the grippers inside the support polygon, added to an edge's
inline double inner_grip(const Stance& st, double total, const double* a, const double* u) {
  for (int j = 0; j < st.n_inner; ++j)
    total = total + distance(&st.inner[3 * j], a, u) * st.inner_holding[j];
  return total;
}

// _grip: edge e's resistance to tumbling, for three or four grippers the one or two
// other grippers (e + 2, e + 3), for any other number _grip_all's masked sum over
// every gripper in leg order (its ends' terms times 0).
double grip(const Stance& st, int k, int e) {
  const double* a = &st.points[3 * e];
  const double* u = &st.u[3 * e];
  if (k == 3 || k == 4) {
    double total = 0.0;  // _grip's grip = 0.0, then grip + distance * holding
    for (int shift = 2; shift < k; ++shift) {
      const int j = e + shift < k ? e + shift : e + shift - k;  // (e + shift) % k
      total = total + distance(&st.points[3 * j], a, u) * st.holding[j];
    }
    return inner_grip(st, total, a, u);
  }
  // einsum("seg,g,eg->se", distance, holding, others): from 0, (d h) m in leg order
  const int next = e + 1 < k ? e + 1 : 0;
  double total = 0.0;
  for (int j = 0; j < k; ++j) {
    const double others = (j == e || j == next) ? 0.0 : 1.0;
    total += distance(&st.points[3 * j], a, u) * st.holding[j] * others;
  }
  return inner_grip(st, total + 0.0, a, u);
}

// _margins for one stance of k >= 2 grasping grippers (st.points, st.holding):
// the tumble margin, the acceleration margin and the weakest edge's index.
void stance_margins(Stance& st, int k, const double* com, const double* gia, double mass,
                    double* tumble, double* margin, int* weakest) {
  const double* p = st.points.data();
  for (int e = 0; e < k; ++e) {  // edge e: gripper e to gripper e + 1
    const double* a = p + 3 * e;
    const double* b = p + 3 * (e + 1 < k ? e + 1 : 0);
    const double along[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    unit(along, &st.u[3 * e]);
    const double offset[3] = {com[0] - a[0], com[1] - a[1], com[2] - a[2]};
    perpendicular(offset, &st.u[3 * e], &st.r[3 * e]);
  }
  if (k == 2) {
    // a segment: the line both ways, with opposite inner sides
    double side[3], unit_side[3];
    cross(&st.u[0], gia, side);
    unit(side, unit_side);
    for (int e = 0; e < 2; ++e) {
      const double sign = e == 0 ? 1.0 : -1.0;
      const double signed_side[3] = {unit_side[0] * sign, unit_side[1] * sign,
                                     unit_side[2] * sign};
      double across[3];
      perpendicular(signed_side, &st.u[3 * e], across);
      unit(across, &st.w[3 * e]);
    }
  } else {
    // towards the centroid: every.mean(axis=1), the sum in leg order, then / g
    const double* all = st.every.data();
    const int g = st.n_every;
    double centre[3] = {all[0], all[1], all[2]};
    for (int j = 1; j < g; ++j)
      for (int i = 0; i < 3; ++i) centre[i] = centre[i] + all[3 * j + i];
    for (int i = 0; i < 3; ++i) centre[i] = centre[i] / static_cast<double>(g);
    for (int e = 0; e < k; ++e) {
      const double* a = p + 3 * e;
      const double inward[3] = {centre[0] - a[0], centre[1] - a[1], centre[2] - a[2]};
      double across[3];
      perpendicular(inward, &st.u[3 * e], across);
      unit(across, &st.w[3 * e]);
    }
  }
  const double force[3] = {mass * gia[0], mass * gia[1], mass * gia[2]};
  const double weight = mass * norm(gia);
  for (int e = 0; e < k; ++e) {
    const double* u = &st.u[3 * e];
    const double* r = &st.r[3 * e];
    const double* w = &st.w[3 * e];
    double normal[3];
    cross(u, w, normal);
    const double flip = dot(normal, r) < 0.0 ? -1.0 : 1.0;
    for (int i = 0; i < 3; ++i) normal[i] = normal[i] * flip;
    const double moment = dot(force, w) * dot(r, normal) - (dot(force, normal) * dot(r, w));
    const double held = grip(st, k, e);
    const double resisted = moment + held;
    st.tumble[e] = weight > 0.0 ? resisted / weight : (held > 0.0 ? kInf : 0.0);
    const double lever = norm(r);
    // the face's normal: perpendicular to the edge and to r, away from the polygon
    double across[3], face[3];
    cross(u, r, across);
    unit(across, face);
    const double away = dot(face, w) > 0.0 ? -1.0 : 1.0;
    for (int i = 0; i < 3; ++i) face[i] = face[i] * away;
    const bool on_edge = lever <= kOnEdge;
    if (on_edge)
      for (int i = 0; i < 3; ++i) face[i] = -w[i];
    const double limit = on_edge ? (held > 0.0 ? kInf : 0.0) : held / (mass * lever);
    st.faces[e] = limit - dot(gia, face);
  }
  // tumble.min(axis=1): numpy's minimum, a NaN kept, a tie the later value
  double smallest = st.tumble[0];
  for (int e = 1; e < k; ++e)
    smallest = (smallest < st.tumble[e] || std::isnan(smallest)) ? smallest : st.tumble[e];
  // faces.argmin(axis=1): the first smallest, or the first NaN
  int best = 0;
  double least = st.faces[0];
  for (int e = 1; e < k && !std::isnan(least); ++e) {
    if (!(st.faces[e] >= least)) {
      least = st.faces[e];
      best = e;
    }
  }
  *tumble = smallest;
  *margin = least;
  *weakest = best;
}

}  // namespace

GW_MARGINS_API int gw_margins_version() { return 2; }

// margin_series for ``samples`` stances on ``n`` grippers: com (samples, 3) [m],
// grippers (samples, n, 3) [m], grasping (samples, n) 0 or 1, mass [kg] > 0, gravity
// (3) [m/s^2], holding (n) [N] >= 0, acceleration (samples, 3) [m/s^2] (the CoM's);
// all row-major. Writes tumble (samples) [m], margin (samples) [m/s^2] and edges
// (samples, 2) (1-based gripper numbers, 0 0 with fewer than two grasping grippers).
// Returns 0, or -1 for a negative size or when it runs out of memory (the caller has
// checked the values, as margin_series does).
GW_MARGINS_API int gw_margins(long long samples, int n, const double* com,
                              const double* grippers, const unsigned char* grasping, double mass,
                              const double* gravity, const double* holding,
                              const double* acceleration, double* tumble, double* margin,
                              long long* edges) {
  if (samples < 0 || n < 0) return -1;
  try {
    Stance st(n);
    std::vector<int> legs(n), corner(n);
    for (long long s = 0; s < samples; ++s) {
      const unsigned char* held = grasping + s * n;
      int k = 0;
      for (int j = 0; j < n; ++j)
        if (held[j]) legs[k++] = j;
      if (k < 2) {
        tumble[s] = -kInf;
        margin[s] = -kInf;
        edges[2 * s] = edges[2 * s + 1] = 0;
        continue;
      }
      const double* points = grippers + s * n * 3;
      for (int e = 0; e < k; ++e)
        for (int i = 0; i < 3; ++i) st.every[3 * e + i] = points[3 * legs[e] + i];
      st.n_every = k;
      // the support polygon: leg order where it is convex, else the convex hull
      int corners = k;
      st.n_inner = 0;
      if (convex_in_order(st, k)) {
        for (int e = 0; e < k; ++e) corner[e] = e;
      } else {
        corners = support_hull(st, k);
        std::vector<bool> on(k, false);
        for (int e = 0; e < corners; ++e) {
          corner[e] = st.hull[e];
          on[st.hull[e]] = true;
        }
        for (int j = 0; j < k; ++j) {
          if (on[j]) continue;
          for (int i = 0; i < 3; ++i) st.inner[3 * st.n_inner + i] = st.every[3 * j + i];
          st.inner_holding[st.n_inner++] = holding[legs[j]];
        }
      }
      for (int e = 0; e < corners; ++e) {
        for (int i = 0; i < 3; ++i) st.points[3 * e + i] = st.every[3 * corner[e] + i];
        st.holding[e] = holding[legs[corner[e]]];
      }
      // gia = gravity[None] - acceleration
      const double* a = acceleration + 3 * s;
      const double gia[3] = {gravity[0] - a[0], gravity[1] - a[1], gravity[2] - a[2]};
      int weakest = 0;
      stance_margins(st, corners, com + 3 * s, gia, mass, &tumble[s], &margin[s], &weakest);
      edges[2 * s] = legs[corner[weakest]] + 1;
      edges[2 * s + 1] = legs[corner[(weakest + 1) % corners]] + 1;
    }
    return 0;
  } catch (const std::bad_alloc&) {
    return -1;
  }
}
