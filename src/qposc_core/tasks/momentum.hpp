// Centroidal momentum task (tasks/momentum.py): A_G q̈ = ḣ_r + K_D (h_r − h_G) − Ȧ_G v on the rows
// r0 … r0 + dim of [linear; angular] of h_G = A_G v = [m ċ; k_G].
#pragma once

#include "../task.hpp"

namespace qposc {

class MomentumTask : public Task {
 public:
  MomentumTask(int r0, int dim);
  int r0 = 3;
  VectorXd kd, h_ref, dh_ref;  // dim
  void bind(const ModelSizes& m) override;
  void update(TickData& d) override;
  unsigned needs() const override { return NEEDS_COM; }
};

}  // namespace qposc
