"""A small walking layer: footstep plans, the linear-inverted-pendulum CoM of a ZMP plan, swing trajectories
and contact phases for a biped's walk and a quadruped's trot. It only produces references and contact
switches; the whole-body QP (:class:`osc.Controller`) stays the controller. Pure numpy (and pinocchio's
rotations)."""

from .footsteps import Placement, Step, plan_trot, plan_walk
from .gait import Walker, WalkingPattern, smoothstep5, swing_height
from .lipm import com_from_zmp, omega, zmp_plan

__all__ = ["Placement", "Step", "plan_walk", "plan_trot", "WalkingPattern", "Walker", "smoothstep5", "swing_height",
           "com_from_zmp", "omega", "zmp_plan"]
