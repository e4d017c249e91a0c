// Shared by the binding units of osc._core.
#pragma once

#include "../controller.hpp"
#include "arrays.hpp"

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

namespace qposc::py {

// The RobotData a task reads (osc.RobotData): the tick's pinocchio pass and inputs. It holds the
// Python objects the caller passed (q and v as given to step, the sensors) and the robot.
struct RobotData {
  std::shared_ptr<Kinematics> kin;
  std::shared_ptr<TickData> data;
  nb::object q, v, sensors, robot;
  nb::object pin_data;   // a Python pinocchio Data at (q, v), made on request (pinocchio_data())
  int pin_data_tick = -1;
  int tick = 0;          // incremented by every pass
};

// the TickData of a RobotData Python object
TickData& tick_data(nb::handle rd);

// a vector-valued member as a property: a copy on read, assignment on write
template <class Class, class T, class Member>
void rw_copy(Class& cls, const char* name, Member T::*m, const char* doc = "") {
  cls.def_prop_rw(
      name, [m](T& self) { return Member(self.*m); }, [m](T& self, const Member& x) { self.*m = x; }, doc);
}
template <class Class, class T, class Member>
void ro_copy(Class& cls, const char* name, Member T::*m, const char* doc = "") {
  cls.def_prop_ro(name, [m](T& self) { return Member(self.*m); }, doc);
}

void bind_tasks(nb::module_& m);
void bind_controller(nb::module_& m);

}  // namespace qposc::py
