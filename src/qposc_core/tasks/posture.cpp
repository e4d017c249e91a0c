#include "posture.hpp"

namespace qposc {

void PostureTask::bind(const ModelSizes& m) {
  dim = m.na;
  nq = m.nq;
  nv = m.nv;
  q_new.setZero(dim);
  v_new.setZero(dim);
  a_new.setZero(dim);
  size_rows(m.nv);
  for (int j = 0; j < m.na; ++j) A(j, m.nu + j) = 1.0;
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
