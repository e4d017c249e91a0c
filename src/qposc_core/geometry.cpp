#include "geometry.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace qposc {

Matrix3d skew(const Vector3d& v) {
  Matrix3d S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

Matrix3d tangent_basis(const Vector3d& normal) {
  const double norm = normal.norm();
  if (!(std::isfinite(norm) && norm > 1e-12))
    throw std::invalid_argument("contact normal must be a non-zero finite 3-vector");
  const Vector3d n = normal / norm;
  const Vector3d helper = std::abs(n.x()) < 0.9 ? Vector3d::UnitX() : Vector3d::UnitY();
  const Vector3d t1 = helper.cross(n).normalized();
  const Vector3d t2 = n.cross(t1);
  Matrix3d R;
  R << t1, t2, n;
  return R;
}

MatrixXd friction_pyramid(const Vector3d& normal, double mu, int facets) {
  if (!(std::isfinite(mu) && mu >= 0.0))
    throw std::invalid_argument("friction coefficient mu must be finite and >= 0, got " + std::to_string(mu));
  if (facets < 3) throw std::invalid_argument("a friction pyramid needs at least 3 facets, got " + std::to_string(facets));
  const Matrix3d R = tangent_basis(normal);
  const double mu_in = mu * std::cos(M_PI / facets);
  MatrixXd G(facets, 3);
  for (int k = 0; k < facets; ++k) {
    const double th = 2.0 * M_PI * k / facets;
    G.row(k) = (std::cos(th) * R.col(0) + std::sin(th) * R.col(1) - mu_in * R.col(2)).transpose();
  }
  return G;
}

}  // namespace qposc
