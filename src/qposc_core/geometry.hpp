// Small geometric helpers shared by the contact rows and the Python side (tasks/contact.py).
#pragma once

#include "types.hpp"

namespace qposc {

// [v]× with [v]× w = v × w
Matrix3d skew(const Vector3d& v);

// 3 × 3 rotation whose columns are (t1, t2, n) for the unit normal n (throws for a zero or non-finite n)
Matrix3d tangent_basis(const Vector3d& normal);

// Rows G (facets × 3) with G f ≤ 0 ⇔ f inside the inner linearised friction pyramid of the cone
// |f_t| ≤ μ f_n: facet k has the tangent direction d_k = cos θ_k t1 + sin θ_k t2 (θ_k = 2πk/m) and the
// row d_k − μ cos(π/m) n, so the polygon of the m half-planes is inscribed in the circle of radius
// μ f_n and every admitted force is inside the true cone.
MatrixXd friction_pyramid(const Vector3d& normal, double mu, int facets);

}  // namespace qposc
