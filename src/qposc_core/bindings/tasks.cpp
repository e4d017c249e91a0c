// Bindings of the task interface, the contacts and the built-in task families (tasks/*.py declare them).
#include "../geometry.hpp"
#include "../tasks/collision.hpp"
#include "../tasks/com.hpp"
#include "../tasks/force.hpp"
#include "../tasks/frame.hpp"
#include "../tasks/hybrid.hpp"
#include "../tasks/impedance.hpp"
#include "../tasks/limits.hpp"
#include "../tasks/momentum.hpp"
#include "../tasks/posture.hpp"
#include "common.hpp"
#include "py_task.hpp"

#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <cmath>

namespace qposc::py {

// three 3-vectors of a per-tick reference setter (velocity and acceleration may be None: zero), finite
static bool read3(nb::handle a, nb::handle b, nb::handle c, Vector3d& A, Vector3d& B, Vector3d& C) {
  if (!read_vector(a.ptr(), 3, A)) return false;
  if (b.is_none())
    B.setZero();
  else if (!read_vector(b.ptr(), 3, B))
    return false;
  if (c.is_none())
    C.setZero();
  else if (!read_vector(c.ptr(), 3, C))
    return false;
  return std::isfinite(A.squaredNorm() + B.squaredNorm() + C.squaredNorm());
}

void bind_tasks(nb::module_& m) {
  nb::class_<ModelSizes>(m, "ModelSizes")
      .def(nb::init<>())
      .def_rw("nq", &ModelSizes::nq)
      .def_rw("nv", &ModelSizes::nv)
      .def_rw("na", &ModelSizes::na)
      .def_rw("nu", &ModelSizes::nu)
      .def_rw("nq_base", &ModelSizes::nq_base)
      .def_rw("nlam", &ModelSizes::nlam);

  // ------------------------------------------------------------------ the task interface
  auto task = nb::class_<Task>(m, "Task", "The compiled rows of one task (see tasks/base.py).");
  task.def_rw("name", &Task::name)
      .def_rw("weight", &Task::weight)
      .def_rw("hard", &Task::hard)
      .def_rw("level", &Task::level)
      .def_rw("relaxable", &Task::relaxable)
      .def_ro("dim", &Task::dim)
      .def_ro("constant", &Task::constant)
      .def_ro("tau_identity", &Task::tau_identity)
      .def_prop_ro("uses_wrench", [](Task& t) { return (t.needs() & NEEDS_WRENCH) != 0; })
      .def("bind", &Task::bind, "Size the rows for a robot.")
      .def(
          "update", [](Task& t, nb::handle rd) { t.update(tick_data(rd)); },
          "The rows at the state of ``rd`` (a RobotData after its pass).")
      .def("status", &Task::status)
      .def_prop_ro("A", [](Task& t) -> nb::object { return t.A.size() ? copy_mat(t.A) : nb::none(); })
      .def_prop_ro("A_tau", [](Task& t) -> nb::object { return t.A_tau.size() ? copy_mat(t.A_tau) : nb::none(); })
      .def_prop_ro("A_lam", [](Task& t) -> nb::object { return t.A_lam.size() ? copy_mat(t.A_lam) : nb::none(); })
      .def_prop_ro("lam_blocks",
                   [](Task& t) {
                     nb::list out;
                     for (const LambdaBlock& L : t.lam) out.append(nb::make_tuple(L.contact, copy_mat(L.B)));
                     return out;
                   })
      .def_prop_ro("b", [](Task& t) { return copy_vec(t.b); })
      .def_prop_ro("lower", [](Task& t) { return copy_vec(t.lower); })
      .def_prop_ro("upper", [](Task& t) { return copy_vec(t.upper); })
      .def_prop_ro("error", [](Task& t) { return copy_vec(t.error); });
  nb::class_<Constraint, Task>(m, "Constraint");

  nb::class_<PyTask, Task>(m, "PyTask", "The trampoline of a Python task: its compute(rd) writes the rows.")
      .def(nb::init<nb::handle, bool>(), nb::arg("owner"), nb::arg("constraint"));

  // ------------------------------------------------------------------ contacts
  m.def("tangent_basis", &tangent_basis, nb::arg("normal"));
  m.def("friction_pyramid", &friction_pyramid, nb::arg("normal"), nb::arg("mu"), nb::arg("facets") = 4);

  auto contact = nb::class_<Contact>(m, "Contact");
  contact.def(nb::init<>())
      .def_rw("name", &Contact::name)
      .def_rw("fid", &Contact::fid)
      .def_rw("dim", &Contact::dim)
      .def_rw("radius", &Contact::radius)
      .def_rw("mu", &Contact::mu)
      .def_rw("facets", &Contact::facets)
      .def_rw("f_min", &Contact::f_min)
      .def_rw("f_max", &Contact::f_max)
      .def_rw("half_length", &Contact::half_length)
      .def_rw("half_width", &Contact::half_width)
      .def_rw("pinned", &Contact::pinned)
      .def_rw("t0", &Contact::t0)
      .def_rw("a0", &Contact::a0)
      .def_rw("slope", &Contact::slope)
      .def_rw("ramp_force", &Contact::ramp_force)
      .def_rw("has_ref", &Contact::has_ref)
      .def_ro("lam0", &Contact::lam0)
      .def("activation", &Contact::activation, nb::arg("t"))
      .def("cone_rows", &Contact::cone_rows)
      .def("normal_force", &Contact::normal_force, nb::arg("lam"))
      .def("activate", &Contact::activate, nb::arg("t"), nb::arg("duration"), nb::arg("force"))
      .def("deactivate", &Contact::deactivate, nb::arg("t"), nb::arg("duration"))
      .def(
          "jacobian",
          [](Contact& c, nb::handle rd) {
            c.update_jacobian(*tick_data(rd).kin);
            return copy_mat(c.J);
          },
          nb::arg("rd"), "dim × nv Jacobian of the contact point at the state of rd (world axes).")
      .def(
          "point_drift", [](Contact& c, nb::handle rd) { return copy_vec(c.point_drift(*tick_data(rd).kin)); },
          nb::arg("rd"), "J̇ v of the contact point's rows at the state of rd.")
      .def(
          "point", [](Contact& c, nb::handle rd) { return copy_vec(c.point(*tick_data(rd).kin)); }, nb::arg("rd"),
          "World position of the contact point at the state of rd.");
  rw_copy(contact, "basis", &Contact::basis);
  rw_copy(contact, "R_ref", &Contact::R_ref);
  rw_copy(contact, "p_ref", &Contact::p_ref);
  rw_copy(contact, "last_lambda", &Contact::last_lambda);

  nb::class_<ContactCone, Constraint>(m, "ContactCone").def(nb::init<std::shared_ptr<Contact>>());
  auto motion = nb::class_<ContactMotion, Task>(m, "ContactMotion");
  motion.def(nb::init<std::shared_ptr<Contact>>());
  rw_copy(motion, "kp", &ContactMotion::kp);
  rw_copy(motion, "kd", &ContactMotion::kd);

  // ------------------------------------------------------------------ frame
  auto frame = nb::class_<FrameTask, Task>(m, "FrameTask");
  frame.def(nb::init<int, int>(), nb::arg("r0"), nb::arg("dim"))
      .def_rw("fid", &FrameTask::fid)
      .def_ro("r0", &FrameTask::r0)
      .def(
          "set_position_reference",
          [](FrameTask& t, nb::handle p, nb::handle v, nb::handle a) {
            Vector3d P, V, A;
            if (!read3(p, v, a, P, V, A)) return false;
            t.p_ref = P;
            t.v_ref.head<3>() = V;
            t.a_ref.head<3>() = A;
            return true;
          },
          nb::arg("p"), nb::arg("v").none(), nb::arg("a").none(),
          "Per-tick fast path: False (nothing changed) unless every value is a finite float64 (3,) array.");
  rw_copy(frame, "kp", &FrameTask::kp);
  rw_copy(frame, "kd", &FrameTask::kd);
  rw_copy(frame, "p_ref", &FrameTask::p_ref);
  rw_copy(frame, "R_ref", &FrameTask::R_ref);
  rw_copy(frame, "v_ref", &FrameTask::v_ref);
  rw_copy(frame, "a_ref", &FrameTask::a_ref);

  // ------------------------------------------------------------------ posture
  auto posture = nb::class_<PostureTask, Task>(m, "PostureTask");
  posture.def(nb::init<>())
      .def(
          "set_reference",
          [](PostureTask& t, nb::handle q, nb::handle v, nb::handle a) {
            const int na = t.dim;
            if (na == 0 || t.q_lo.size() != na) return false;  // not bound yet
            VectorXd &Q = t.q_new, &V = t.v_new, &A = t.a_new;
            if (!read_tail(q.ptr(), na, t.nq, Q)) return false;
            if (v.is_none())
              V.setZero();
            else if (!read_tail(v.ptr(), na, t.nv, V))
              return false;
            if (a.is_none())
              A.setZero();
            else if (!read_tail(a.ptr(), na, t.nv, A))
              return false;
            if (!std::isfinite(Q.squaredNorm() + V.squaredNorm() + A.squaredNorm())) return false;
            if ((Q.array() < t.q_lo.array()).any() || (Q.array() > t.q_hi.array()).any()) return false;
            t.q_ref.swap(Q);
            t.v_ref.swap(V);
            t.a_ref.swap(A);
            return true;
          },
          nb::arg("q"), nb::arg("v").none(), nb::arg("a").none(),
          "Per-tick fast path (a whole q / v of size nq / nv or the joints'): False unless finite float64 "
          "arrays with q inside the joint limits.");
  rw_copy(posture, "kp", &PostureTask::kp);
  rw_copy(posture, "kd", &PostureTask::kd);
  rw_copy(posture, "q_ref", &PostureTask::q_ref);
  rw_copy(posture, "v_ref", &PostureTask::v_ref);
  rw_copy(posture, "a_ref", &PostureTask::a_ref);
  rw_copy(posture, "q_lo", &PostureTask::q_lo);
  rw_copy(posture, "q_hi", &PostureTask::q_hi);

  // ------------------------------------------------------------------ centre of mass, momentum
  auto com = nb::class_<CoMTask, Task>(m, "CoMTask");
  com.def(nb::init<std::vector<int>>(), nb::arg("axes"))
      .def_ro("axes", &CoMTask::axes)
      .def(
          "set_reference",
          [](CoMTask& t, nb::handle c, nb::handle v, nb::handle a) {
            Vector3d C, V, A;
            if (!read3(c, v, a, C, V, A)) return false;
            t.c_ref = C;
            t.v_ref = V;
            t.a_ref = A;
            return true;
          },
          nb::arg("x"), nb::arg("v").none(), nb::arg("a").none(),
          "Per-tick fast path: False unless every value is a finite float64 (3,) array.");
  rw_copy(com, "kp", &CoMTask::kp);
  rw_copy(com, "kd", &CoMTask::kd);
  rw_copy(com, "c_ref", &CoMTask::c_ref);
  rw_copy(com, "v_ref", &CoMTask::v_ref);
  rw_copy(com, "a_ref", &CoMTask::a_ref);

  auto momentum = nb::class_<MomentumTask, Task>(m, "MomentumTask");
  momentum.def(nb::init<int, int>(), nb::arg("r0"), nb::arg("dim")).def_ro("r0", &MomentumTask::r0);
  rw_copy(momentum, "kd", &MomentumTask::kd);
  rw_copy(momentum, "h_ref", &MomentumTask::h_ref);
  rw_copy(momentum, "dh_ref", &MomentumTask::dh_ref);

  // ------------------------------------------------------------------ force
  auto force = nb::class_<ForceTask, Task>(m, "ForceTask");
  force.def(nb::init<std::shared_ptr<Contact>>(), nb::arg("contact"))
      .def_ro("contact", &ForceTask::contact)
      .def_rw("fid", &ForceTask::fid)
      .def_rw("law", &ForceTask::law)
      .def_rw("f_d", &ForceTask::f_d)
      .def_rw("fdot_d", &ForceTask::fdot_d)
      .def_rw("fddot_d", &ForceTask::fddot_d)
      .def_rw("kp", &ForceTask::kp)
      .def_rw("ki", &ForceTask::ki)
      .def_rw("damping", &ForceTask::damping)
      .def_rw("integral_limit", &ForceTask::integral_limit)
      .def_rw("speed_limit", &ForceTask::speed_limit)
      .def_rw("k_speed", &ForceTask::k_speed)
      .def_rw("search_distance", &ForceTask::search_distance)
      .def_rw("contact_threshold", &ForceTask::contact_threshold)
      .def_rw("k_e", &ForceTask::k_e)
      .def_rw("kpf", &ForceTask::kpf)
      .def_rw("kvf", &ForceTask::kvf)
      .def_rw("derivative_velocity", &ForceTask::derivative_velocity)
      .def_rw("compensate_tangential", &ForceTask::compensate_tangential)
      .def_rw("tangential_filter", &ForceTask::tangential_filter)
      .def_rw("ramp_time", &ForceTask::ramp_time)
      .def_rw("tare_filter", &ForceTask::tare_filter)
      .def_rw("integral_band", &ForceTask::integral_band)
      .def_ro("f_ref", &ForceTask::f_ref)
      .def_prop_ro("bias", [](ForceTask& t) { return VectorXd(t.bias); })
      .def_rw("integral", &ForceTask::integral)
      .def_rw("state", &ForceTask::state)
      .def_rw("limited", &ForceTask::limited)
      .def_rw("command", &ForceTask::command)
      .def_rw("force", &ForceTask::force)
      .def("reset", &ForceTask::reset, "Clear the integrator and the contact-search state.");
  rw_copy(force, "direction", &ForceTask::direction);

  auto contact_force = nb::class_<ContactForceTask, Task>(m, "ContactForceTask");
  contact_force.def(nb::init<std::shared_ptr<Contact>, const VectorXd&>(), nb::arg("contact"), nb::arg("scale"))
      .def_ro("contact", &ContactForceTask::contact)
      .def_prop_ro("scale", [](ContactForceTask& t) { return VectorXd(t.scale()); })
      .def(
          "set_reference",
          [](ContactForceTask& t, nb::handle w) {
            Vector6d W;  // a contact wrench has at most 6 entries
            auto head = W.head(t.dim);
            if (!read_vector(w.ptr(), t.dim, head) || !std::isfinite(head.squaredNorm())) return false;
            t.reference = head;
            return true;
          },
          nb::arg("w").none(), "Per-tick fast path: False unless a finite float64 (dim,) array.");
  rw_copy(contact_force, "reference", &ContactForceTask::reference);

  // ------------------------------------------------------------------ hybrid
  auto hybrid = nb::class_<HybridTask, Task>(m, "HybridTask");
  hybrid
      .def(nb::init<std::shared_ptr<ForceTask>, const Matrix3d&, int, bool>(), nb::arg("force"), nb::arg("R"),
           nb::arg("force_axis"), nb::arg("hold_orientation"))
      .def_ro("force", &HybridTask::force)
      .def_rw("fid", &HybridTask::fid)
      .def_ro("force_axis", &HybridTask::force_axis)
      .def_ro("hold_orientation", &HybridTask::hold_orientation)
      .def_ro("n_motion", &HybridTask::n_motion)
      .def_prop_ro("free_axes", [](HybridTask& t) { return MatrixXd(t.free_axes()); })
      .def(
          "set_position_reference",
          [](HybridTask& t, nb::handle x, nb::handle v, nb::handle a) {
            Vector3d X, V, A;
            if (!read3(x, v, a, X, V, A)) return false;
            t.p_ref = X;
            t.v_ref = V;
            t.a_ref = A;
            return true;
          },
          nb::arg("x"), nb::arg("v").none(), nb::arg("a").none(),
          "Per-tick fast path: False unless every value is a finite float64 (3,) array.");
  ro_copy(hybrid, "R", &HybridTask::R);
  rw_copy(hybrid, "kp", &HybridTask::kp);
  rw_copy(hybrid, "kd", &HybridTask::kd);
  rw_copy(hybrid, "orientation_kp", &HybridTask::orientation_kp);
  rw_copy(hybrid, "orientation_kd", &HybridTask::orientation_kd);
  rw_copy(hybrid, "p_ref", &HybridTask::p_ref);
  rw_copy(hybrid, "v_ref", &HybridTask::v_ref);
  rw_copy(hybrid, "a_ref", &HybridTask::a_ref);
  rw_copy(hybrid, "R_ref", &HybridTask::R_ref);

  // ------------------------------------------------------------------ impedance
  auto imp = nb::class_<ImpedanceTask, Task>(m, "ImpedanceTask");
  imp.def(nb::init<const MatrixXd&, std::shared_ptr<Contact>>(), nb::arg("D"), nb::arg("contact").none())
      .def_ro("contact", &ImpedanceTask::contact)
      .def_rw("fid", &ImpedanceTask::fid)
      .def_ro("k", &ImpedanceTask::k)
      .def_rw("damping_ratio", &ImpedanceTask::damping_ratio)
      .def_prop_ro("shaping", &ImpedanceTask::shaping);
  ro_copy(imp, "D", &ImpedanceTask::D);
  rw_copy(imp, "stiffness", &ImpedanceTask::stiffness);
  rw_copy(imp, "damping", &ImpedanceTask::damping);
  rw_copy(imp, "inertia", &ImpedanceTask::inertia);
  rw_copy(imp, "p_ref", &ImpedanceTask::p_ref);
  rw_copy(imp, "v_ref", &ImpedanceTask::v_ref);
  rw_copy(imp, "a_ref", &ImpedanceTask::a_ref);

  auto jimp = nb::class_<JointImpedanceTask, Task>(m, "JointImpedanceTask");
  jimp.def(nb::init<>());
  rw_copy(jimp, "stiffness", &JointImpedanceTask::stiffness);
  rw_copy(jimp, "damping", &JointImpedanceTask::damping);
  rw_copy(jimp, "q_ref", &JointImpedanceTask::q_ref);
  rw_copy(jimp, "v_ref", &JointImpedanceTask::v_ref);
  rw_copy(jimp, "a_ref", &JointImpedanceTask::a_ref);

  // ------------------------------------------------------------------ limits
  auto jpos = nb::class_<JointPositionLimit, Constraint>(m, "JointPositionLimit");
  jpos.def(nb::init<>()).def_rw("horizon", &JointPositionLimit::horizon);
  rw_copy(jpos, "q_min", &JointPositionLimit::q_min);
  rw_copy(jpos, "q_max", &JointPositionLimit::q_max);
  auto jvel = nb::class_<JointVelocityLimit, Constraint>(m, "JointVelocityLimit");
  jvel.def(nb::init<>()).def_rw("horizon", &JointVelocityLimit::horizon);
  rw_copy(jvel, "v_max", &JointVelocityLimit::v_max);
  auto tlim = nb::class_<TorqueLimit, Constraint>(m, "TorqueLimit");
  tlim.def(nb::init<>());
  rw_copy(tlim, "tau_max", &TorqueLimit::tau_max);
  auto trate = nb::class_<TorqueRateLimit, Constraint>(m, "TorqueRateLimit");
  trate.def(nb::init<>());
  rw_copy(trate, "rate", &TorqueRateLimit::rate);

  // ------------------------------------------------------------------ collision
  auto shape = nb::class_<CollisionShape>(m, "CollisionShape", "A convex shape of the collision rows (tasks/collision.py).");
  shape.def(nb::init<CollisionShape::Kind, const Vector3d&>(), nb::arg("kind"), nb::arg("size"))
      .def(nb::init<const std::string&, const Vector3d&>(), nb::arg("mesh_file"), nb::arg("scale"))
      .def_rw("fid", &CollisionShape::fid)
      .def_ro("bounding_radius", &CollisionShape::bounding_radius);
  rw_copy(shape, "R", &CollisionShape::R);
  rw_copy(shape, "p", &CollisionShape::p);
  rw_copy(shape, "vel", &CollisionShape::vel);
  rw_copy(shape, "acc", &CollisionShape::acc);
  nb::enum_<CollisionShape::Kind>(shape, "Kind")
      .value("SPHERE", CollisionShape::SPHERE)
      .value("CAPSULE", CollisionShape::CAPSULE)
      .value("BOX", CollisionShape::BOX)
      .value("MESH", CollisionShape::MESH);
  auto col = nb::class_<CollisionAvoidance, Constraint>(m, "CollisionAvoidance");
  col.def(nb::init<>())
      .def_rw("shapes", &CollisionAvoidance::shapes)
      .def_rw("ia", &CollisionAvoidance::ia)
      .def_rw("ib", &CollisionAvoidance::ib)
      .def_rw("margin", &CollisionAvoidance::margin)
      .def_rw("activation", &CollisionAvoidance::activation)
      .def_rw("kp", &CollisionAvoidance::kp)
      .def_rw("kd", &CollisionAvoidance::kd)
      .def_rw("fade", &CollisionAvoidance::fade)
      .def_ro_static("FADE_FLOOR", &CollisionAvoidance::kFadeFloor);
  ro_copy(col, "witness", &CollisionAvoidance::witness);
}

}  // namespace qposc::py
