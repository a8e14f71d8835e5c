// The articulated-body algorithm (ABA, Featherstone) for the kernel's models only:
// a free-flying root and 1-dof revolute and prismatic joints (about or along X, Y,
// Z, or any unit axis), each joint's parent before it. It is Pinocchio's aba(model, data, q, v,
// tau, fext) in the world convention (every spatial quantity in the world's axes,
// so that an articulated inertia is added to its parent's as it is, with no change
// of frame) with the joint types known at compile time: no variant dispatch, each
// joint's passes inlined, a revolute joint's motion subspace its world axis (and
// the lever of it about origin()), a prismatic joint's its world axis alone. The
// spatial quantities are taken about the root joint's position at the state
// (origin()), not the world's origin: a fixed point for the instant, as good as
// any for ABA, and near the bodies, so that no lever arm grows with the distance
// walked (about the world's origin the accelerations lost three digits at 1 m).
// The external forces are world forces about origin(). It writes the joints'
// placements to data.oMi for the rest of the kernel and keeps the bodies'
// spatial velocities (point_velocity).
// tests/test_native.py holds it to pinocchio.aba to rounding.
#pragma once

#include <pinocchio/multibody.hpp>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace articulated {

using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// The joint kinds: the free flyer, a revolute joint about X, Y or Z of its frame
// (its rotation as Pinocchio's JointModelRX/RY/RZ writes it), about another axis, a
// prismatic joint (along any axis: JointModelPX/PY/PZ/PrismaticUnaligned).
enum Kind { FREE = -1, AXIS_X = 0, AXIS_Y = 1, AXIS_Z = 2, UNALIGNED = 3, PRISMATIC = 4 };

struct Joint {
  int parent = 0;  // 0: the universe
  int iq = 0, iv = 0;
  int kind = FREE;
  Vec3 axis = Vec3::Zero();  // in the joint's frame
  Mat3 R0 = Mat3::Identity();  // the joint's placement in its parent's frame
  Vec3 p0 = Vec3::Zero();
  bool R0_identity = true;
  Vec3 axis_parent = Vec3::Zero();  // R0 axis: the axis in the parent's frame
  double mass = 0.0;
  Vec3 lever = Vec3::Zero();
  Mat3 rotational = Mat3::Zero();  // about the centre of mass
  double armature = 0.0;           // the 1-dof joints
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

// v x* f, the spatial cross product of a motion and a force (linear first).
inline void cross_force(const Vec6& v, const Vec6& f, Vec6& out) {
  const Vec3 w = v.tail<3>();
  out.head<3>() = w.cross(f.head<3>());
  out.tail<3>() = w.cross(f.tail<3>()) + v.head<3>().cross(f.head<3>());
}

// x with A x = b, A 6 x 6 symmetric positive definite: Cholesky (A = L L^T) and the
// two triangular solves, unrolled (Eigen's LLT is written for any size).
inline Vec6 spd_solve(const Mat6& A, const Vec6& b) {
  double L[6][6];
  for (int j = 0; j < 6; ++j) {
    double d = A(j, j);
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
    const double ljj = std::sqrt(d), inv = 1.0 / ljj;
    L[j][j] = ljj;
    for (int i = j + 1; i < 6; ++i) {
      double x = A(i, j);
      for (int k = 0; k < j; ++k) x -= L[i][k] * L[j][k];
      L[i][j] = x * inv;
    }
  }
  double y[6];
  for (int i = 0; i < 6; ++i) {
    double x = b[i];
    for (int k = 0; k < i; ++k) x -= L[i][k] * y[k];
    y[i] = x / L[i][i];
  }
  Vec6 out;
  for (int i = 5; i >= 0; --i) {
    double x = y[i];
    for (int k = i + 1; k < 6; ++k) x -= L[k][i] * out[k];
    out[i] = x / L[i][i];
  }
  return out;
}

// a . b of a motion and a force
inline double dot(const Vec6& a, const Vec6& b) { return a.dot(b); }

class Aba {
 public:
  // Raises std::invalid_argument for a model it does not cover.
  explicit Aba(const pinocchio::Model& model)
      : joints_(model.njoints), S_(model.njoints), ov_(model.njoints), c_(model.njoints),
        pA_(model.njoints), U_(model.njoints), a_(model.njoints), r_(model.njoints),
        Ia_(model.njoints),
        Dinv_(model.njoints, 0.0), u_(Eigen::VectorXd::Zero(model.nv)),
        ddq_(Eigen::VectorXd::Zero(model.nv)) {
    using namespace pinocchio;
    for (int j = 1; j < model.njoints; ++j) {
      Joint& J = joints_[j];
      const std::string name = model.joints[j].shortname();
      J.parent = static_cast<int>(model.parents[j]);
      J.iq = model.joints[j].idx_q();
      J.iv = model.joints[j].idx_v();
      if (name == "JointModelFreeFlyer") {
        if (J.parent != 0)
          throw std::invalid_argument("a free flyer is supported as the root joint only");
        if (model.armature.segment<6>(J.iv).any())
          throw std::invalid_argument("the free flyer has no armature");
        J.kind = FREE;
      } else if (name == "JointModelRX" || name == "JointModelRY" || name == "JointModelRZ") {
        J.kind = name == "JointModelRX" ? AXIS_X : (name == "JointModelRY" ? AXIS_Y : AXIS_Z);
        J.axis = Vec3::Unit(J.kind);
        J.armature = model.armature[J.iv];
      } else if (name == "JointModelRevoluteUnaligned") {
        J.kind = UNALIGNED;
        J.axis = boost::get<JointModelRevoluteUnaligned>(model.joints[j].toVariant()).axis;
        J.armature = model.armature[J.iv];
      } else if (name == "JointModelPX" || name == "JointModelPY" || name == "JointModelPZ") {
        J.kind = PRISMATIC;
        J.axis = Vec3::Unit(name == "JointModelPX" ? 0 : (name == "JointModelPY" ? 1 : 2));
        J.armature = model.armature[J.iv];
      } else if (name == "JointModelPrismaticUnaligned") {
        J.kind = PRISMATIC;
        J.axis = boost::get<JointModelPrismaticUnaligned>(model.joints[j].toVariant()).axis;
        J.armature = model.armature[J.iv];
      } else {
        throw std::invalid_argument("joint " + std::to_string(j) + " (" + name +
                                    ") is not a free flyer, a revolute or a prismatic joint");
      }
      J.R0 = model.jointPlacements[j].rotation();
      J.p0 = model.jointPlacements[j].translation();
      J.R0_identity = J.R0 == Mat3::Identity();
      J.axis_parent = J.R0 * J.axis;
      const Inertia& body = model.inertias[j];
      J.mass = body.mass();
      J.lever = body.lever();
      J.rotational = body.inertia().matrix();
      mass_ += J.mass;
    }
  }

  // q_next = q (+) dq, pinocchio::integrate for these joints (the free flyer's SE(3)
  // exponential, a 1-dof joint's sum) without its per-joint dispatch.
  template <typename Q, typename D, typename Out>
  void integrate(const Q& q, const D& dq, Out& q_next) const {
    for (std::size_t j = 1; j < joints_.size(); ++j) {
      const Joint& J = joints_[j];
      if (J.kind == FREE)
        pinocchio::SpecialEuclideanOperationTpl<3, double>().integrate(
            q.template segment<7>(J.iq), dq.template segment<6>(J.iv),
            q_next.template segment<7>(J.iq));
      else
        q_next[J.iq] = q[J.iq] + dq[J.iv];
    }
  }

  // The point about which the spatial quantities of the last forward() are taken
  // (the root joint's position then; world frame).
  const Vec3& origin() const { return origin_; }

  // The robot's centre of mass at the state of the last forward() (world frame;
  // pinocchio::centerOfMass), from the bodies' centres of mass that it placed.
  Vec3 centre_of_mass() const { return origin_ + moment_ / mass_; }

  // The velocity of the world point x moving with joint j's body (last forward()).
  Vec3 point_velocity(int j, const Vec3& x) const {
    const Vec6& v = ov_[j];
    return v.head<3>() + v.tail<3>().cross(x - origin_);
  }

  // ABA's first pass at (q, v): data.oMi (the joints' placements in the world), the
  // bodies' spatial velocities, and the bias accelerations and forces for rest().
  void forward(const pinocchio::Model& model, pinocchio::Data& data, const double* q,
               const double* v) {
    const int nj = model.njoints;
    moment_.setZero();
    for (int j = 1; j < nj; ++j) {
      const Joint& J = joints_[j];
      pinocchio::SE3& M = data.oMi[j];
      Mat3& oR = M.rotation();
      Vec3& op = r_[j];  // the joint's position less origin()
      Vec6& ov = ov_[j];
      Vec6& c = c_[j];
      if (J.kind == FREE) {
        const Eigen::Map<const Eigen::Quaterniond> quat(q + J.iq + 3);
        const Mat3 R = quat.toRotationMatrix();
        const Vec3 t = Eigen::Map<const Vec3>(q + J.iq);
        oR.noalias() = J.R0 * R;
        origin_ = J.p0 + J.R0 * t;
        op.setZero();
        // the body's velocity (local, Pinocchio's free-flyer v) in the world's axes
        const Eigen::Map<const Vec3> lin(v + J.iv), ang(v + J.iv + 3);
        ov.tail<3>().noalias() = oR * ang;
        ov.head<3>().noalias() = oR * lin;
        c.setZero();  // v x v
      } else if (J.kind == PRISMATIC) {
        // the joint's frame slides along its axis: rotation R0, translation
        // p0 + R0 axis q in its parent's frame; S = (world axis, 0)
        Vec6& S = S_[j];
        const double qd = v[J.iv];
        const Vec3 slide = J.p0 + J.axis_parent * q[J.iq];
        if (J.parent > 0) {
          const pinocchio::SE3& P = data.oMi[J.parent];
          oR.noalias() = J.R0_identity ? P.rotation() : Mat3(P.rotation() * J.R0);
          op.noalias() = P.rotation() * slide;
          op += r_[J.parent];
          S.head<3>().noalias() = P.rotation() * J.axis_parent;
          ov = ov_[J.parent];
        } else {
          oR = J.R0;
          op = slide - origin_;
          S.head<3>() = J.axis_parent;
          ov.setZero();
        }
        S.tail<3>().setZero();
        const Vec6 vJ = S * qd;
        ov += vJ;
        // the bias acceleration v x vJ (vJ has no angular part)
        c.head<3>() = ov.tail<3>().cross(vJ.head<3>());
        c.tail<3>().setZero();
      } else {
        double s, co;
        pinocchio::SINCOS(q[J.iq], &s, &co);
        Mat3 R;
        switch (J.kind) {
          case AXIS_X: R << 1.0, 0.0, 0.0, 0.0, co, -s, 0.0, s, co; break;
          case AXIS_Y: R << co, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, co; break;
          case AXIS_Z: R << co, -s, 0.0, s, co, 0.0, 0.0, 0.0, 1.0; break;
          default: pinocchio::toRotationMatrix(J.axis, co, s, R);
        }
        Vec6& S = S_[j];
        const double qd = v[J.iv];
        if (J.parent > 0) {
          const pinocchio::SE3& P = data.oMi[J.parent];
          const Mat3 PR0 = J.R0_identity ? P.rotation() : Mat3(P.rotation() * J.R0);
          oR.noalias() = PR0 * R;
          op.noalias() = P.rotation() * J.p0;
          op += r_[J.parent];
          S.tail<3>().noalias() = P.rotation() * J.axis_parent;
          ov = ov_[J.parent];
        } else {
          oR.noalias() = J.R0 * R;
          op = J.p0 - origin_;
          S.tail<3>() = J.axis_parent;
          ov.setZero();
        }
        S.head<3>() = op.cross(S.tail<3>());
        const Vec6 vJ = S * qd;
        ov += vJ;
        // the bias acceleration v x vJ (motion cross product)
        c.head<3>() = ov.tail<3>().cross(vJ.head<3>()) + ov.head<3>().cross(vJ.tail<3>());
        c.tail<3>() = ov.tail<3>().cross(vJ.tail<3>());
      }
      M.translation() = op + origin_;
      // the body's inertia in the world, as a 6 x 6 matrix (Inertia::matrix) for the
      // backward pass, and its bias force v x* (I v)
      const Vec3 cw = oR * J.lever + op;
      const Mat3 Iw = oR * J.rotational * oR.transpose();
      const double m = J.mass;
      moment_ += m * cw;
      Mat6& Y = Ia_[j];
      const Vec3 mc = m * cw;
      Mat3 mcx;  // m [c]x
      mcx << 0.0, -mc.z(), mc.y(), mc.z(), 0.0, -mc.x(), -mc.y(), mc.x(), 0.0;
      Y.topLeftCorner<3, 3>() = m * Mat3::Identity();
      Y.topRightCorner<3, 3>() = -mcx;
      Y.bottomLeftCorner<3, 3>() = mcx;
      // I - m [c]x [c]x = I + m (|c|^2 1 - c c^T)
      Y.bottomRightCorner<3, 3>().noalias() = Iw - mc * cw.transpose();
      Y.bottomRightCorner<3, 3>().diagonal().array() += mc.dot(cw);
      const Vec3 lin = ov.head<3>(), ang = ov.tail<3>();
      Vec6 h;
      h.head<3>() = m * (lin - cw.cross(ang));
      h.tail<3>() = Iw * ang + cw.cross(h.head<3>());
      cross_force(ov, h, pA_[j]);
    }
  }

  // The rest of ABA after forward(): the external forces fext (per joint, world
  // forces about origin()) taken off the bias forces, the backward pass with the
  // generalised forces tau, the second forward pass. Returns the acceleration (nv).
  template <typename Forces>
  const Eigen::VectorXd& rest(const pinocchio::Model& model, const pinocchio::Data& data,
                              const Forces& fext, const Eigen::VectorXd& tau) {
    const int nj = model.njoints;
    u_ = tau;
    for (int j = nj - 1; j > 0; --j) {
      const Joint& J = joints_[j];
      Vec6& pA = pA_[j];
      pA -= fext[j].toVector();
      if (J.kind == FREE) continue;  // the root, solved in the second forward pass
      Mat6& Ia = Ia_[j];
      const Vec6& S = S_[j];
      const double u = u_[J.iv] - dot(S, pA);
      u_[J.iv] = u;
      Vec6& U = U_[j];
      U.noalias() = Ia * S;
      const double dinv = 1.0 / (dot(S, U) + J.armature);
      Dinv_[j] = dinv;
      if (J.parent > 0) {
        const Vec6 UDinv = U * dinv;
        Ia.noalias() -= UDinv * U.transpose();
        Ia_[J.parent] += Ia;
        Vec6& pa = pA_[J.parent];
        pa += pA;
        pa.noalias() += Ia * c_[j];
        pa += UDinv * u;
      }
    }
    const Vec6 a0 = -model.gravity.toVector();
    for (int j = 1; j < nj; ++j) {
      const Joint& J = joints_[j];
      Vec6& a = a_[j];
      if (J.kind == FREE) {
        // Ia a = f_tau - pA with f_tau the root's generalised force (a local force)
        // in the world; its acceleration a - a0 back in its frame is its ddq
        const pinocchio::SE3& M = data.oMi[j];
        const Mat3& R = M.rotation();
        Vec6 rhs;
        rhs.head<3>().noalias() = R * u_.segment<3>(J.iv);
        rhs.tail<3>().noalias() = R * u_.segment<3>(J.iv + 3);
        rhs.tail<3>() += r_[j].cross(rhs.head<3>());
        rhs -= pA_[j];
        a = spd_solve(Ia_[j], rhs);
        const Vec6 rel = a - a0;
        const Vec3 w = rel.tail<3>();
        const Vec3 lin = rel.head<3>() - r_[j].cross(w);
        ddq_.segment<3>(J.iv).noalias() = R.transpose() * lin;
        ddq_.segment<3>(J.iv + 3).noalias() = R.transpose() * w;
      } else {
        a = (J.parent > 0 ? a_[J.parent] : a0) + c_[j];
        const double ddq = Dinv_[j] * (u_[J.iv] - U_[j].dot(a));
        ddq_[J.iv] = ddq;
        a += S_[j] * ddq;
      }
    }
    return ddq_;
  }

 private:
  template <typename T>
  using Aligned = std::vector<T, Eigen::aligned_allocator<T>>;
  Aligned<Joint> joints_;
  Aligned<Vec6> S_, ov_, c_, pA_, U_, a_;
  Aligned<Vec3> r_;  // the joints' positions less origin_
  Vec3 moment_ = Vec3::Zero();  // the bodies' masses times their CoMs less origin_
  double mass_ = 0.0;
  Vec3 origin_ = Vec3::Zero();
  Aligned<Mat6> Ia_;
  std::vector<double> Dinv_;
  Eigen::VectorXd u_, ddq_;
};

}  // namespace articulated
