// A user's Python task inside the compiled tick (the trampoline of tasks.Task / tasks.Constraint).
//
// Its update calls the Python object's compute(rd) and copies the rows the Python object holds —
// A_qdd (dim × nv), A_tau (dim × na), lam_blocks [(contact, B)], A_lam (dim × nλ), b or lower/upper
// (dim), error — into the C++ rows; the rest of the stack stays compiled. The blocks a task sets in bind
// are the ones it uses (a block that is None at bind stays None). A row block of the wrong shape or a
// compute that raises is an error naming the task; rows that are not finite give the safe hold.
#pragma once

#include "common.hpp"

namespace qposc::py {

class PyTask : public Task {
 public:
  PyTask(nb::handle owner, bool constraint);
  bool is_constraint() const override { return constraint_; }
  void bind(const ModelSizes& m) override;
  void update(TickData& d) override;
  unsigned needs() const override { return uses_wrench_ ? NEEDS_WRENCH : NEEDS_NOTHING; }
  nb::object rd;  // the RobotData handed to compute (set by the controller it belongs to)
  nb::object owner() const;  // the Python task (it is held by weak reference: no cycle)

 private:
  void read_rows(nb::handle obj, bool first);
  [[noreturn]] void shape_error(const char* what, nb::handle value, long rows, long cols) const;
  nb::object ref_;
  bool constraint_;
  bool uses_wrench_ = false;
  bool has_A_ = false, has_A_tau_ = false, has_lam_blocks_ = false, has_A_lam_ = false;
  ModelSizes sizes_;
  std::string label_;
};

}  // namespace qposc::py
