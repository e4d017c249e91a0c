#include "collision.hpp"

#include "../model.hpp"

#include <coal/BVH/BVH_model.h>
#include <coal/distance.h>
#include <coal/mesh_loader/loader.h>
#include <coal/shape/geometric_shapes.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace qposc {

CollisionShape::CollisionShape(Kind k, const Vector3d& s) : kind(k), size(s) {
  switch (k) {
    case SPHERE:
      geometry = std::make_shared<coal::Sphere>(s[0]);
      bounding_radius = s[0];
      break;
    case CAPSULE:  // along its z axis, centred
      geometry = std::make_shared<coal::Capsule>(s[0], s[1]);
      bounding_radius = s[0] + 0.5 * s[1];
      break;
    case BOX:
      geometry = std::make_shared<coal::Box>(s[0], s[1], s[2]);
      bounding_radius = 0.5 * s.norm();
      break;
    default:
      throw std::invalid_argument("unknown collision shape kind");
  }
}

CollisionShape::CollisionShape(const std::string& mesh_file, const Vector3d& scale) : kind(MESH), size(scale) {
  coal::MeshLoader loader;
  auto mesh = loader.load(mesh_file, scale);
  if (!mesh || mesh->num_tris == 0) throw std::invalid_argument("mesh file '" + mesh_file + "' has no triangles");
  mesh->computeLocalAABB();
  bounding_radius = mesh->aabb_radius + mesh->aabb_center.norm();  // (about the mesh's own origin)
  // its convex hull (qhull): GJK on it takes ~1.5 µs a pair, the mesh's own BVH ~65 µs (Panda links); MuJoCo
  // measures a mesh's hull too
  mesh->buildConvexHull(true, "Qt");
  geometry = mesh->convex;
}

void CollisionAvoidance::bind(const ModelSizes& m) {
  if (ia.size() != ib.size()) throw std::invalid_argument(name + ": pair index lists differ in length");
  for (size_t k = 0; k < ia.size(); ++k)
    if (ia[k] < 0 || ib[k] < 0 || ia[k] >= static_cast<int>(shapes.size()) || ib[k] >= static_cast<int>(shapes.size()))
      throw std::invalid_argument(name + ": a pair names a shape that is not in the list");
  dim = static_cast<int>(ia.size());
  A.setZero(dim, m.nv);
  lower = VectorXd::Constant(dim, -std::numeric_limits<double>::infinity());
  upper = VectorXd::Constant(dim, std::numeric_limits<double>::infinity());
  error = VectorXd::Constant(dim, std::numeric_limits<double>::infinity());
  witness = MatrixXd::Constant(dim, 6, std::numeric_limits<double>::quiet_NaN());
  Rw_.resize(shapes.size());
  pw_.resize(shapes.size());
}

void CollisionAvoidance::update(TickData& d) {
  Kinematics& k = *d.kin;
  const double inf = std::numeric_limits<double>::infinity();
  for (size_t j = 0; j < shapes.size(); ++j) {  // every shape's world pose
    const CollisionShape& s = *shapes[j];
    if (s.fid < 0) {
      Rw_[j] = s.R;
      pw_[j] = s.p;
    } else {
      Matrix3d Rf;
      Vector3d pf;
      k.placement(s.fid, Rf, pf);
      Rw_[j].noalias() = Rf * s.R;
      pw_[j].noalias() = Rf * s.p;
      pw_[j] += pf;
    }
  }
  A.setZero();
  lower.setConstant(-inf);
  error.setConstant(inf);
  const double band = fade * (activation - margin);
  coal::DistanceRequest req;
  for (int r = 0; r < dim; ++r) {
    const CollisionShape& sa = *shapes[ia[r]];
    const CollisionShape& sb = *shapes[ib[r]];
    // broad phase: bounding spheres
    if ((pw_[ib[r]] - pw_[ia[r]]).norm() - sa.bounding_radius - sb.bounding_radius > activation) continue;
    coal::DistanceResult res;
    const coal::Transform3s ta(Rw_[ia[r]], pw_[ia[r]]), tb(Rw_[ib[r]], pw_[ib[r]]);
    const double dist = coal::distance(sa.geometry.get(), ta, sb.geometry.get(), tb, req, res);
    error(r) = dist;
    if (dist > activation) continue;
    const Vector3d pa = res.nearest_points[0], pb = res.nearest_points[1];
    witness.row(r).head<3>() = pa;
    witness.row(r).tail<3>() = pb;
    Vector3d n = pb - pa;
    const double nn = n.norm();
    n = nn > 1e-9 ? Vector3d(n / nn) : Vector3d(res.normal);  // touching or penetrating: coal's normal (a → b)
    double d_dot = 0.0, drift = 0.0;
    auto add_point = [&](const CollisionShape& s, const Vector3d& p, double sign) {
      if (s.fid < 0) {  // a world shape: its own motion
        d_dot += sign * n.dot(s.vel);
        drift += sign * n.dot(s.acc);
        return;
      }
      Matrix3d R;
      Vector3d o;
      k.placement(s.fid, R, o);
      k.jacobian(s.fid, J_);
      const Vector6d a = k.drift(s.fid), v = k.velocity(s.fid);
      const Vector3d rr = p - o, w = v.tail<3>();
      // nᵀ J_p = nᵀ J_lin − nᵀ [r]× J_ang = nᵀ J_lin + (r × n)ᵀ J_ang
      A.row(r).noalias() += sign * (n.transpose() * J_.topRows<3>() + rr.cross(n).transpose() * J_.bottomRows<3>());
      d_dot += sign * n.dot(v.head<3>() + w.cross(rr));
      drift += sign * n.dot(a.head<3>() + a.tail<3>().cross(rr) + w.cross(w.cross(rr)));
    };
    add_point(sb, pb, 1.0);
    add_point(sa, pa, -1.0);
    const double bound = -kd * d_dot - kp * (dist - margin) - drift;
    const double s = std::min(1.0, std::max(0.0, (activation - dist) / band));
    const double sigma = s * s * (3.0 - 2.0 * s);
    lower(r) = sigma * bound - (1.0 - sigma) * kFadeFloor;
  }
}

}  // namespace qposc
