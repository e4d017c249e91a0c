#include "posture.hpp"

namespace qposc {

void PostureTask::bind(const ModelSizes& m) {
  select_joints(m);
  b.setZero(dim);
  error.setZero(dim);
  nq = m.nq;
  nv = m.nv;
  q_new.setZero(dim);
  v_new.setZero(dim);
  a_new.setZero(dim);
  auto fit = [&](VectorXd& x) {
    if (x.size() != dim) x.setZero(dim);
  };
  fit(kp), fit(kd), fit(q_ref), fit(v_ref), fit(a_ref);
}

void PostureTask::update(TickData& d) {
  error = q_ref - d.qj();
  b = a_ref + kp.cwiseProduct(error) + kd.cwiseProduct(v_ref - d.vj());
}

}  // namespace qposc
