// Contacts (tasks/contact.py): λ columns, friction cone rows, rigid motion rows, activation ramps.
#include "contact.hpp"

#include "geometry.hpp"
#include "model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace qposc {

void Contact::update_jacobian(Kinematics& kin) {
  kin.jacobian(fid, J6);
  if (dim == 6) {
    J = J6;
  } else if (radius == 0.0) {
    J = J6.topRows<3>();
  } else {  // sphere foot: the material point at the contact point, J_lin + r [n]× J_ang
    J = J6.topRows<3>() + rNx() * J6.bottomRows<3>();
  }
}

double Contact::activation(double t) const {
  // before and at the ramp's start the activation it started from (a ramp scheduled ahead changes nothing
  // yet, and a zero-duration ramp has no ±inf · 0 at its start time)
  if (!(t > t0)) return a0;
  return std::min(1.0, std::max(0.0, a0 + slope * (t - t0)));
}

Matrix3d Contact::rNx() const { return radius * skew(normal()); }

VectorUpTo6d Contact::point_drift(Kinematics& kin) const {
  const Vector6d d6 = kin.drift(fid);
  if (dim == 6) return d6;
  if (radius == 0.0) return d6.head<3>();
  return d6.head<3>() + rNx() * d6.tail<3>();
}

Vector3d Contact::point(Kinematics& kin) const {
  Matrix3d R;
  Vector3d p;
  kin.placement(fid, R, p);
  return p - radius * normal();
}

MatrixXd Contact::cone_rows() const {
  const Vector3d n = normal();
  const MatrixXd pyramid = friction_pyramid(n, mu, facets);
  const int r = facets + 2;
  MatrixXd G = MatrixXd::Zero(dim == 6 ? r + 6 : r, dim);
  G.topLeftCorner(facets, 3) = pyramid;
  G.block(facets, 0, 1, 3) = -n.transpose();     // −f_n ≤ −f_min α
  G.block(facets + 1, 0, 1, 3) = n.transpose();  //  f_n ≤ f_max α
  if (dim == 6) {
    // ±τ·y_s ≤ half_length f_n (CoP along x_s); ±τ·x_s ≤ half_width f_n; ±τ·n ≤ μ min(l) f_n (yaw)
    const Vector3d xs = basis.col(0), ys = basis.col(1);
    const double yaw = mu * std::min(half_length, half_width);
    const Vector3d axes[3] = {ys, xs, n};
    const double arms[3] = {half_length, half_width, yaw};
    for (int k = 0; k < 3; ++k) {
      G.block(r + 2 * k, 3, 1, 3) = axes[k].transpose();
      G.block(r + 2 * k + 1, 3, 1, 3) = -axes[k].transpose();
      G.block(r + 2 * k, 0, 1, 3) = -arms[k] * n.transpose();
      G.block(r + 2 * k + 1, 0, 1, 3) = -arms[k] * n.transpose();
    }
  }
  return G;
}

void Contact::activate(double t, double duration, double force) {
  const double a = activation(t);
  ramp_force = std::min(f_max, std::max(0.0, force));
  if (a == 0.0) has_ref = false;  // the motion rows hold the placement at the next first contact
  t0 = t;
  a0 = a;
  slope = duration == 0.0 ? std::numeric_limits<double>::infinity() : 1.0 / duration;
}

void Contact::deactivate(double t, double duration) {
  // ramp the bound down from the force of the last solved tick, so the force has no jump
  const double a = activation(t);
  ramp_force = std::min(f_max, std::max(normal_force(last_lambda), 0.0)) / std::max(a, 1e-12);
  t0 = t;
  a0 = a;
  slope = duration == 0.0 ? -std::numeric_limits<double>::infinity() : -1.0 / duration;
}

// ------------------------------------------------------------------------------------------ cone
ContactCone::ContactCone(std::shared_ptr<Contact> c) : contact(std::move(c)) {
  name = contact->name + ":cone";
  relaxable = false;  // physics: a contact never pulls, not even in the relaxed QP
}

void ContactCone::bind(const ModelSizes&) {
  const MatrixXd G = contact->cone_rows();
  mu_ = contact->mu;
  basis_ = contact->basis;
  dim = static_cast<int>(G.rows());
  lam = {LambdaBlock{contact, G}};
  lower.setConstant(dim, -std::numeric_limits<double>::infinity());
  upper.setZero(dim);
  error.resize(0);
}

void ContactCone::update(TickData& d) {
  const Contact& c = *contact;
  const double alpha = c.activation(d.t);
  const bool off = alpha <= 0.0;
  if (off != off_) {
    // Switched off, the cone (every row's bound scaled by α = 0) holds λ = 0 with twice as many rows at their
    // bound as λ has components — a degenerate active set that no warm start or active-set guess can reuse, on
    // every tick of a swing. Hold λ = 0 instead by one row per component (l = u = 0), the rest free.
    if (off) {
      lam[0].B.setZero();
      lam[0].B.topRows(c.dim).setIdentity();
      lower.setConstant(-std::numeric_limits<double>::infinity());
      upper.setConstant(std::numeric_limits<double>::infinity());
      lower.head(c.dim).setZero();
      upper.head(c.dim).setZero();
    } else {
      lower.setConstant(-std::numeric_limits<double>::infinity());
      upper.setZero();
      mu_ = -1.0;  // (the cone rows are rebuilt below)
    }
    off_ = off;
  }
  if (off) return;
  if (c.mu != mu_ || c.basis != basis_) {  // μ or the axes changed since the rows were made
    lam[0].B = c.cone_rows();
    mu_ = c.mu;
    basis_ = c.basis;
  }
  const int i = c.normal_row();
  upper(i) = -c.f_min * alpha;
  upper(i + 1) = (alpha >= 1.0 ? c.f_max : c.ramp_force) * alpha;
}

// ------------------------------------------------------------------------------------------ motion
ContactMotion::ContactMotion(std::shared_ptr<Contact> c) : contact(std::move(c)) {
  name = contact->name + ":motion";
  hard = true;
}

void ContactMotion::bind(const ModelSizes& m) {
  dim = contact->dim;
  size_rows(m.nv);
}

void ContactMotion::update(TickData& d) {
  Contact& c = *contact;
  Kinematics& k = *d.kin;
  Matrix3d R;
  Vector3d p;
  k.placement(c.fid, R, p);
  if (!c.has_ref) {  // hold the placement of the first tick the contact is used
    c.R_ref = R;
    c.p_ref = p;
    c.has_ref = true;
  }
  if (dim == 3) {
    Vector3d e = c.p_ref - p;
    if (c.radius != 0.0) e = c.normal().dot(e) * c.normal();  // rolling: only the normal position is held
    error = e;
  } else {
    error.head<3>() = c.p_ref - p;
    error.tail<3>() = Kinematics::log3(c.R_ref * R.transpose());
  }
  if (c.activation(d.t) > 0.0) {
    A = c.J;
    const VectorUpTo6d Jv = c.J * d.v;
    b = kp.cwiseProduct(error) - kd.cwiseProduct(Jv) - c.point_drift(k);
  } else {  // released: the rows become 0 = 0 (the QP keeps its size)
    A.setZero();
    b.setZero();
  }
}

}  // namespace qposc
