#include "com.hpp"

#include "../model.hpp"

#include <stdexcept>

namespace qposc {

CoMTask::CoMTask(std::vector<int> axes_) : axes(std::move(axes_)) {
  for (int a : axes)
    if (a < 0 || a > 2) throw std::invalid_argument("CoM task axes must be 0, 1 or 2");
  dim = static_cast<int>(axes.size());
  kp.setZero(dim);
  kd.setZero(dim);
}

void CoMTask::bind(const ModelSizes& m) { size_rows(m.nv); }

void CoMTask::update(TickData& d) {
  Kinematics& k = *d.kin;
  const Vector3d e = c_ref - (k.com() + d.com_offset);
  const Vector3d de = v_ref - k.com_velocity();
  const Vector3d acc = a_ref - k.com_drift();
  const Matrix3Xd& Jc = k.com_jacobian();
  for (int r = 0; r < dim; ++r) {
    const int ax = axes[r];
    error(r) = e(ax);
    A.row(r) = Jc.row(ax);
    b(r) = acc(ax) + kp(r) * e(ax) + kd(r) * de(ax);
  }
}

}  // namespace qposc
