// Eigen types shared by the compiled core.
//
// Conventions of the whole core (the Python docstrings in tasks/ and osc/ say the same):
// twists, accelerations and Jacobians are [linear; angular], in world axes, at the frame origin
// (pinocchio LOCAL_WORLD_ALIGNED); a contact wrench λ is the wrench the environment applies to
// the robot, world axes, about the contact frame origin, [force; torque].
#pragma once

#include <Eigen/Dense>

namespace qposc {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;
using Vector6d = Eigen::Matrix<double, 6, 1>;
// a vector of at most 6 entries (a task's or a contact's rows of a twist): on the stack, never on the heap
using VectorUpTo6d = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 6, 1>;
using Matrix6Xd = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using Matrix3Xd = Eigen::Matrix<double, 3, Eigen::Dynamic>;
// ProxSuite's dense API takes row-major matrices: the QP is assembled in that layout (no copy per tick)
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

}  // namespace qposc
