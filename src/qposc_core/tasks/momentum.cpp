#include "momentum.hpp"

#include "../model.hpp"

namespace qposc {

MomentumTask::MomentumTask(int r0_, int dim_) : r0(r0_) {
  dim = dim_;
  kd.setZero(dim);
  h_ref.setZero(dim);
  dh_ref.setZero(dim);
}

void MomentumTask::bind(const ModelSizes& m) { size_rows(m.nv); }

void MomentumTask::update(TickData& d) {
  Kinematics& k = *d.kin;
  error = h_ref - k.centroidal_momentum().segment(r0, dim);
  A = k.centroidal_matrix().middleRows(r0, dim);
  b = dh_ref + kd.cwiseProduct(error) - k.centroidal_drift().segment(r0, dim);
}

}  // namespace qposc
