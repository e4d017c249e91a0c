// Collision avoidance rows (tasks/collision.py): for each pair of convex shapes within the activation distance,
// one inequality on q̈ keeping a second-order damper on their distance (coal gives the distance and witness
// points):
//
//     d̈ = nᵀ (p̈_b − p̈_a) ≥ −k_d ḋ − k_p (d − d_m),   faded in over the first `fade` of the band [d_m, d_a].
//
// p̈ = J_p q̈ + J̇_p v for a material point p of a robot frame (J_p = J_lin − [p − o]× J_ang), the obstacle's
// acceleration for a world shape; n = (p_b − p_a) / d. Far pairs (bounding spheres) write a zero row, no bound.
#pragma once

#include "../task.hpp"

#include <memory>

namespace coal {
class CollisionGeometry;
}

namespace qposc {

// a convex shape on a robot frame (fid ≥ 0: R, p its placement in the frame) or in the world (fid = −1: R, p its
// pose; vel, acc the velocity and acceleration of its points)
struct CollisionShape {
  enum Kind { SPHERE = 0, CAPSULE = 1, BOX = 2, MESH = 3 };
  CollisionShape(Kind kind, const Vector3d& size);  // sphere: radius; capsule: radius, length; box: full sides
  // a triangle mesh read by coal's loader (STL, OBJ, DAE…: assimp), scaled per axis; distances are to its convex
  // hull
  CollisionShape(const std::string& mesh_file, const Vector3d& scale);
  std::shared_ptr<coal::CollisionGeometry> geometry;
  Kind kind;
  Vector3d size;
  int fid = -1;
  Matrix3d R = Matrix3d::Identity();
  Vector3d p = Vector3d::Zero(), vel = Vector3d::Zero(), acc = Vector3d::Zero();
  double bounding_radius = 0.0;
};

class CollisionAvoidance : public Constraint {
 public:
  CollisionAvoidance() { relaxable = false; }  // (the margin wins over a hard task in the relaxed QP)
  std::vector<std::shared_ptr<CollisionShape>> shapes;
  std::vector<int> ia, ib;  // each pair's two shapes
  double margin = 0.02, activation = 0.1, kp = 100.0, kd = 20.0, fade = 0.25;
  static constexpr double kFadeFloor = 1e3;  // [m/s²] the loosest bound, at the edge of the band
  MatrixXd witness;                          // pairs × 6: the last witness points p_a, p_b (NaN: not queried)
  void bind(const ModelSizes& m) override;
  void update(TickData& d) override;

 private:
  std::vector<Matrix3d> Rw_;
  std::vector<Vector3d> pw_;
  Matrix6Xd J_;
};

}  // namespace qposc
