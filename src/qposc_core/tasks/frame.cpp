#include "frame.hpp"

#include "../model.hpp"

namespace qposc {

FrameTask::FrameTask(int r0_, int dim_) : r0(r0_) {
  dim = dim_;
  kp.setZero(dim);
  kd.setZero(dim);
}

void FrameTask::bind(const ModelSizes& m) { size_rows(m.nv); }

void FrameTask::update(TickData& d) {
  Kinematics& k = *d.kin;
  Matrix3d R;
  Vector3d p;
  k.placement(fid, R, p);
  k.jacobian(fid, J6_);
  Vector6d e;
  if (r0 < 3) e.head<3>() = p_ref - p;
  if (r0 + dim > 3) e.tail<3>() = Kinematics::log3(R_ref * R.transpose());
  error = e.segment(r0, dim);
  A = J6_.middleRows(r0, dim);
  const Vector6d drift = k.drift(fid);
  const VectorUpTo6d Jv = A * d.v;
  // b = a_r + K_P e + K_D (v_r − J v) − J̇ v
  b = a_ref.segment(r0, dim) + kp.cwiseProduct(error) + kd.cwiseProduct(v_ref.segment(r0, dim) - Jv) -
      drift.segment(r0, dim);
}

}  // namespace qposc
