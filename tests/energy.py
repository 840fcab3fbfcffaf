"""Total mechanical energy of an assembled model, for the free-motion validation tests of
new bodies and joints (tests/test_spherical.py, tests/test_legs.py)."""
from __future__ import annotations

import sympy as sm
from sympy.physics.mechanics import dynamicsymbols

from nohands.config import ModelSpec
from nohands.model.assembly import GRAVITY, assemble
from nohands.model.build import _components
from nohands.model.loads import JointSpringDamper


def total_energy(spec: ModelSpec, model):
    """Kinetic, gravitational and joint-spring energy as a function of (q, u, values): every
    joint spring-damper of the model (any joint carrying a ``JointSpringDamper``) counted."""
    system, parts = assemble(spec)
    ground = parts.bicycle.ground
    up = ground.get_normal(ground.origin)
    t = dynamicsymbols._t
    qdot = {q.diff(t): u for q, u in zip(parts.q, parts.u, strict=True)}
    energy = sum(body.kinetic_energy(ground.frame) + body.mass * GRAVITY *
                 body.masscenter.pos_from(ground.origin).dot(up) for body in system.bodies)
    for joint in _components(parts.root):
        for group in getattr(joint, "load_groups", ()):
            if isinstance(group, JointSpringDamper):
                for i in joint.actuated_dofs():
                    tag = joint.dofs[i].tag
                    energy += group.symbols[f"k{tag}"] * (
                        joint.q[i] - group.symbols[f"q_ref{tag}"]) ** 2 / 2
    constants = sorted(model.constants, key=lambda s: s.name)
    args = (list(model.coordinates.values()), list(model.speeds.values()), constants)
    func = sm.lambdify(args, sm.sympify(energy).xreplace(qdot), cse=True)
    return lambda q, u, values: func(q, u, [values[s] for s in constants])
