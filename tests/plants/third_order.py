"""A third-order single-chain plant, as a user would add one: a ``PlantModel`` (for scenario files,
registered as an entry point or named with ``--plugin``) whose ``build`` also serves a problem
defined in Python.

    x1' = x2,  x2' = x3,  x3' = -a x3 - b sin(x1) + g0 (1 + 0.2 cos x1) Uz(u) + delta(t)
"""
import casadi as ca

from nnbs.symbolic import Chain, StrictFeedbackPlant
from nnbs.scenarios import ChannelSpec, ParameterSpec, PlantModel


def build(params, deadzones, disturbances, p):
    """The plant from the symbols of ``a``, ``b``, ``g0``, one dead-zone and the disturbance."""
    x, t = ca.SX.sym("x", 3), ca.SX.sym("t")
    a, b, g0 = params["a"], params["b"], params["g0"]
    chain = Chain(states=(0, 1, 2), f=(0, 0, -a * x[2] - b * ca.sin(x[0])),
                  g=(1, 1, g0 * (1 + 0.2 * ca.cos(x[0]))), delta=(0, 0, disturbances(0, t)),
                  deadzone=deadzones[0], name="y")
    return StrictFeedbackPlant(x, t, [chain], p)


THIRD_ORDER = PlantModel(
    name="third_order",
    parameters={"a": ParameterSpec(1.0, low=0.0, note="damping, 1/s"),
                "b": ParameterSpec(2.0, note="restoring gain, 1/s^3"),
                "g0": ParameterSpec(1.5, low=0.0, strict=True, note="input gain")},
    channels=(ChannelSpec("y", 3, "m", "N"),), build=build,
    description="third-order single-chain test plant")
