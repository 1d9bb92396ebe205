"""Build the quadrotor :class:`~validation.problem.Problem` of a validated scenario: plant (31)-(34),
controller per chain (11), (17), (22), references and initial weights."""
from __future__ import annotations

from dataclasses import asdict

import casadi as ca
import numpy as np

from symbolic import (ChainController, Controller, DeadZone, QuadrotorParameters,
                      RBFBasis, diagonal_centres, grid_centres, nn_input_dim, quadrotor_plant)
from validation.problem import Problem

from .schema import NetworkConfig, Scenario, Sinusoid

__all__ = ["build_problem", "initial_weights", "sinusoid"]


def sinusoid(s: Sinusoid, t):
    """``offset + sin * sin(omega t) + cos * cos(omega t)`` as a CasADi expression of ``t``."""
    return s.offset + s.sin * ca.sin(s.omega * t) + s.cos * ca.cos(s.omega * t)


def _basis(net: NetworkConfig, dim: int) -> RBFBasis:
    """The RBF basis of one step with input dimension ``dim`` (SPEC 3 centre generators)."""
    if net.centres == "explicit":
        centres = np.asarray(net.points, dtype=float)
    else:
        generator = diagonal_centres if net.centres == "diagonal" else grid_centres
        centres = generator(net.nodes, net.range[0], net.range[1], dim)
    widths = np.asarray(net.width, dtype=float)
    return RBFBasis(centres, widths if widths.size > 1 else widths[0], bias=net.bias)


def build_problem(sc: Scenario) -> Problem:
    """The quadrotor problem of a scenario: plant (31)-(34), controller per SPEC 4/6."""
    params = QuadrotorParameters(**asdict(sc.plant))
    deadzones = [DeadZone(**asdict(ch.deadzone)) for ch in sc.channels]
    plant = quadrotor_plant(params, deadzones, lambda j, t: sinusoid(sc.channels[j].disturbance, t))
    chains = []
    for j, ch in enumerate(sc.channels):
        dims = [nn_input_dim(sc.network.inputs, ch.order, i, sc.network.include_reference)
                for i in range(ch.order)]
        chains.append(ChainController(
            states=(2 * j, 2 * j + 1), K=ch.K, g_min=ch.g_min, beta=ch.beta, xi=ch.xi, eta=ch.eta,
            basis=tuple(_basis(sc.network, d) for d in dims), inputs=sc.network.inputs,
            include_reference=sc.network.include_reference, name=ch.name))
    controller = Controller(chains, plant.nx, projection=sc.projection, coupling=sc.coupling)
    t = ca.SX.sym("t")
    reference = ca.Function("reference", [t], [ca.vertcat(*[sinusoid(ch.reference, t) for ch in sc.channels])],
                            ["t"], ["r"])
    return Problem(
        name=sc.name, plant=plant, controller=controller, reference=reference,
        x0=np.asarray(sc.simulation.x0, dtype=float), w0=initial_weights(sc, controller),
        Ts=sc.simulation.Ts, T=sc.simulation.T, divergence_bound=sc.simulation.divergence_bound,
        continuous=sc.simulation.continuous,
        output_units=("m", "rad", "rad", "rad"), input_units=("N", "N m", "N m", "N m"))


def initial_weights(sc: Scenario, controller: Controller) -> np.ndarray:
    """SPEC 6: all zero except the bias entries (``w0_bias`` of W, ``v0_bias`` of V per step)."""
    parts = {}
    if sc.network.bias:
        for j, ch in enumerate(sc.channels):
            for i in range(ch.order):
                for kind, values in (("V", ch.v0_bias), ("W", ch.w0_bias)):
                    block = np.zeros(controller.layout.block(j, i + 1, kind).size)
                    block[-1] = values[i]
                    parts[(j, i + 1, kind)] = block
    return controller.layout.pack(parts)
