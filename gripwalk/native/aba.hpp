// The articulated-body algorithm (ABA, Featherstone) for the kernel's models only:
// a free-flying root and 1-dof revolute joints (RX, RY, RZ, or about any unit
// axis), each joint's parent before it. It is Pinocchio's local-convention
// aba(model, data, q, v, tau, fext) with the joint types known at compile time:
// no variant dispatch, the bodies' inertia matrices built once, each joint's
// passes inlined, and a revolute joint's motion subspace used as the axis it is.
// It reads and writes the pinocchio::Data it is given (liMi, oMi, v, a_gf as the
// bias then the total acceleration without gravity's, Yaba, f, u, ddq), so the
// rest of the kernel reads the joints' placements and velocities where it did.
// tests/test_native.py holds it to pinocchio.aba with external forces to rounding.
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
// (its rotation as Pinocchio's JointModelRX/RY/RZ writes it), about another axis.
enum Kind { FREE = -1, AXIS_X = 0, AXIS_Y = 1, AXIS_Z = 2, UNALIGNED = 3 };

struct Joint {
  int parent = 0;  // 0: the universe
  int iq = 0, iv = 0;
  int kind = FREE;
  Vec3 axis = Vec3::Zero();
  Mat3 R0 = Mat3::Identity();  // the joint's placement in its parent's frame
  Vec3 p0 = Vec3::Zero();
  bool R0_identity = true;
  Mat6 inertia = Mat6::Zero();  // the body's spatial inertia (Inertia::matrix())
  double mass = 0.0;
  Vec3 lever = Vec3::Zero();
  Mat3 rotational = Mat3::Zero();  // about the centre of mass
  double armature = 0.0;           // revolute joints
  Vec6 armature6 = Vec6::Zero();   // the free flyer
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

// The motion m (in the parent's frame) in the frame of the placement (R, p):
// SE3::actInv on a Motion (linear first, angular second).
inline void act_inv(const Mat3& R, const Vec3& p, const Vec6& m, Vec6& out) {
  const Vec3 w = m.tail<3>();
  const Vec3 lin = m.head<3>() - p.cross(w);
  out.head<3>().noalias() = R.transpose() * lin;
  out.tail<3>().noalias() = R.transpose() * w;
}

// The force f (in the child's frame (R, p)) in the parent's frame, added to out.
inline void act_add(const Mat3& R, const Vec3& p, const Vec6& f, Vec6& out) {
  const Vec3 lin = R * f.head<3>();
  const Vec3 ang = R * f.tail<3>();
  out.head<3>() += lin;
  out.tail<3>() += ang + p.cross(lin);
}

// out += the inertia I (in the child's frame (R, p)) in the parent's frame
// (pinocchio's internal::SE3actOn, the same operations).
inline void inertia_act_add(const Mat3& R, const Vec3& t, const Mat6& I, Mat6& out) {
  Mat3 Ao, Bo, Co, Do, tmp;
  tmp.noalias() = R * I.topLeftCorner<3, 3>();
  Ao.noalias() = tmp * R.transpose();
  tmp.noalias() = R * I.topRightCorner<3, 3>();
  Bo.noalias() = tmp * R.transpose();
  tmp.noalias() = R * I.bottomRightCorner<3, 3>();
  Do.noalias() = tmp * R.transpose();
  Do.row(0) += t.cross(Bo.col(0)).transpose();
  Do.row(1) += t.cross(Bo.col(1)).transpose();
  Do.row(2) += t.cross(Bo.col(2)).transpose();
  Co.col(0) = t.cross(Ao.col(0));
  Co.col(1) = t.cross(Ao.col(1));
  Co.col(2) = t.cross(Ao.col(2));
  Co += Bo.transpose();
  Bo = Co.transpose();
  Do.col(0) += t.cross(Bo.col(0));
  Do.col(1) += t.cross(Bo.col(1));
  Do.col(2) += t.cross(Bo.col(2));
  out.topLeftCorner<3, 3>() += Ao;
  out.topRightCorner<3, 3>() += Bo;
  out.bottomLeftCorner<3, 3>() += Co;
  out.bottomRightCorner<3, 3>() += Do;
}

class Aba {
 public:
  // Raises std::invalid_argument for a model it does not cover.
  explicit Aba(const pinocchio::Model& model) : joints_(model.njoints), U_(model.njoints),
      Dinv_(model.njoints, 0.0), c_(model.njoints) {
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
        J.kind = FREE;
        J.armature6 = model.armature.segment<6>(J.iv);
      } else if (name == "JointModelRX" || name == "JointModelRY" || name == "JointModelRZ") {
        J.kind = name == "JointModelRX" ? AXIS_X : (name == "JointModelRY" ? AXIS_Y : AXIS_Z);
        J.axis = Vec3::Unit(J.kind);
        J.armature = model.armature[J.iv];
      } else if (name == "JointModelRevoluteUnaligned") {
        J.kind = UNALIGNED;
        J.axis = boost::get<JointModelRevoluteUnaligned>(model.joints[j].toVariant()).axis;
        J.armature = model.armature[J.iv];
      } else {
        throw std::invalid_argument("joint " + std::to_string(j) + " (" + name +
                                    ") is not a free flyer or a revolute joint");
      }
      J.R0 = model.jointPlacements[j].rotation();
      J.p0 = model.jointPlacements[j].translation();
      J.R0_identity = J.R0 == Mat3::Identity();
      const Inertia& body = model.inertias[j];
      J.inertia = body.matrix();
      J.mass = body.mass();
      J.lever = body.lever();
      J.rotational = body.inertia().matrix();
    }
  }

  // ABA's first pass at (q, v): data.liMi, data.oMi (the joints' placements in
  // their parents' frames and in the world), data.v (their spatial velocities, in
  // their frames); the bias accelerations and forces for the rest.
  void forward(const pinocchio::Model& model, pinocchio::Data& data, const double* q,
               const double* v) {
    const int nj = model.njoints;
    for (int j = 1; j < nj; ++j) {
      const Joint& J = joints_[j];
      pinocchio::SE3& M = data.liMi[j];
      Vec6& vj = data.v[j].toVector();
      Vec6& c = c_[j];
      if (J.kind == FREE) {
        const Eigen::Map<const Eigen::Quaterniond> quat(q + J.iq + 3);
        const Mat3 R = quat.toRotationMatrix();
        const Vec3 t = Eigen::Map<const Vec3>(q + J.iq);
        M.rotation().noalias() = J.R0 * R;
        M.translation() = J.p0 + J.R0 * t;
        vj = Eigen::Map<const Vec6>(v + J.iv);
        c.setZero();  // v x v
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
        if (J.R0_identity)
          M.rotation() = R;
        else
          M.rotation().noalias() = J.R0 * R;
        M.translation() = J.p0;
        const double qd = v[J.iv];
        if (J.parent > 0)
          act_inv(M.rotation(), M.translation(), data.v[J.parent].toVector(), vj);
        else
          vj.setZero();
        const Vec3 w = J.axis * qd;
        vj.tail<3>() += w;
        // the bias acceleration v_j x (S qd)
        c.head<3>() = vj.head<3>().cross(w);
        c.tail<3>() = vj.tail<3>().cross(w);
      }
      if (J.parent > 0) {
        const pinocchio::SE3& P = data.oMi[J.parent];
        data.oMi[j].rotation().noalias() = P.rotation() * M.rotation();
        data.oMi[j].translation().noalias() = P.rotation() * M.translation();
        data.oMi[j].translation() += P.translation();
      } else {
        data.oMi[j] = M;
      }
      data.Yaba[j] = J.inertia;
      // the bias force v x* (I v) (pinocchio: Inertia * v, then Motion::cross)
      const Vec3 lin = vj.head<3>(), ang = vj.tail<3>();
      const Vec3 hl = J.mass * (lin - J.lever.cross(ang));
      const Vec3 ha = J.rotational * ang + J.lever.cross(hl);
      Vec6& f = data.f[j].toVector();
      f.head<3>() = ang.cross(hl);
      f.tail<3>() = ang.cross(ha) + lin.cross(hl);
    }
  }

  // The rest of ABA after forward(): the external forces fext (per joint, in its
  // frame, about its origin) taken off the bias forces, the backward pass with the
  // generalised forces tau, the second forward pass. Returns data.ddq.
  template <typename Forces>
  const Eigen::VectorXd& rest(const pinocchio::Model& model, pinocchio::Data& data,
                              const Forces& fext, const Eigen::VectorXd& tau) {
    const int nj = model.njoints;
    for (int j = 1; j < nj; ++j) data.f[j].toVector() -= fext[j].toVector();
    data.u = tau;
    for (int j = nj - 1; j > 0; --j) {
      const Joint& J = joints_[j];
      Mat6& Ia = data.Yaba[j];
      Vec6& f = data.f[j].toVector();
      if (J.kind == FREE) {
        data.u.segment<6>(J.iv) -= f;
        Mat6 D = Ia;
        D.diagonal() += J.armature6;
        root_llt_.compute(D);
        continue;  // the root (its parent is the universe)
      }
      const double u = data.u[J.iv] - J.axis.dot(f.tail<3>());
      data.u[J.iv] = u;
      Vec6& U = U_[j];
      U.noalias() = Ia.rightCols<3>() * J.axis;
      const double dinv = 1.0 / (J.axis.dot(U.tail<3>()) + J.armature);
      Dinv_[j] = dinv;
      if (J.parent > 0) {
        const Vec6 UDinv = U * dinv;
        Ia.noalias() -= UDinv * U.transpose();
        Vec6 pa = f;
        pa.noalias() += Ia * c_[j];
        pa += UDinv * u;
        const pinocchio::SE3& M = data.liMi[j];
        inertia_act_add(M.rotation(), M.translation(), Ia, data.Yaba[J.parent]);
        act_add(M.rotation(), M.translation(), pa, data.f[J.parent].toVector());
      }
    }
    Vec6 a0 = -model.gravity.toVector();
    for (int j = 1; j < nj; ++j) {
      const Joint& J = joints_[j];
      const pinocchio::SE3& M = data.liMi[j];
      Vec6& a = data.a_gf[j].toVector();
      act_inv(M.rotation(), M.translation(), J.parent > 0 ? data.a_gf[J.parent].toVector() : a0,
              a);
      a += c_[j];
      if (J.kind == FREE) {
        const Vec6 rhs = data.u.segment<6>(J.iv) - data.Yaba[j] * a;
        data.ddq.segment<6>(J.iv) = root_llt_.solve(rhs);
        a += data.ddq.segment<6>(J.iv);
      } else {
        const double ddq = Dinv_[j] * (data.u[J.iv] - U_[j].dot(a));
        data.ddq[J.iv] = ddq;
        a.tail<3>() += J.axis * ddq;
      }
    }
    return data.ddq;
  }

 private:
  std::vector<Joint, Eigen::aligned_allocator<Joint>> joints_;
  std::vector<Vec6, Eigen::aligned_allocator<Vec6>> U_;
  std::vector<double> Dinv_;
  std::vector<Vec6, Eigen::aligned_allocator<Vec6>> c_;
  Eigen::LLT<Mat6> root_llt_;
};

}  // namespace articulated
