"""Hand-computed checks of the numpy reference implementation (validation/oracle/), its
independence (no CasADi, no nnbs.symbolic) and the numbers it reads off a Problem."""
from __future__ import annotations

import math
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from nnbs.oracle import (QuadrotorLoop, RefBasis, RefChain, RefChannel, ReferenceController,
                         chains_from_design, deadzone, deadzone_decomposition, deadzone_scalar, initial_weights,
                         quadrotor_f_g, quadrotor_loop, quadrotor_rhs, rbf, simulate_sampled)
from nnbs.scenarios import Sinusoid

# s_r = 2, s_l = 3, h_r = 0.5, h_l = 0.4
DZ = (2.0, 3.0, 0.5, 0.4)


@pytest.mark.parametrize("u, expected", [
    (0.5, 0.0),          # at right breakpoint
    (0.49, 0.0),         # just inside
    (0.6, 2.0 * 0.1),    # just right of it
    (1.0, 1.0),
    (0.0, 0.0),
    (-0.4, 0.0),         # at left breakpoint
    (-0.39, 0.0),
    (-0.5, 3.0 * -0.1),  # just left of it
    (-1.4, -3.0),
])
def test_deadzone_values(u, expected):
    assert float(deadzone(u, *DZ)) == pytest.approx(expected, abs=1e-12)


def test_deadzone_vectorised_and_decomposition_identity():
    u = np.array([-2.0, -0.4, -0.1, 0.0, 0.2, 0.5, 3.0])
    uz = deadzone(u, *DZ)
    np.testing.assert_allclose(uz, [-4.8, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0], atol=1e-12)
    s, d = deadzone_decomposition(u, *DZ)
    np.testing.assert_allclose(s, [3, 3, 3, 3, 2, 2, 2])
    # d = s h_l left, -s u inside, -s h_r right
    np.testing.assert_allclose(d, [1.2, 1.2, 0.3, 0.0, -0.4, -1.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(s * u + d, uz, atol=1e-12)


@pytest.mark.parametrize("u, uz, s, d", [
    (math.inf, math.inf, 2.0, -1.0), (-math.inf, -math.inf, 3.0, 3.0 * 0.4), (math.nan, math.nan, math.nan, math.nan),
])
def test_deadzone_non_finite(u, uz, s, d):
    np.testing.assert_array_equal([deadzone(u, *DZ), *deadzone_decomposition(u, *DZ)], [uz, s, d])
    np.testing.assert_array_equal(deadzone_scalar(u, *DZ), uz)


def test_deadzone_rejects_nonpositive():
    with pytest.raises(ValueError, match="positive"):
        deadzone(0.0, 1.0, -2.0, 0.001, 0.4)


def test_rbf_one_node_by_hand():
    # ||[1, 2] - [0, 0]||^2 = 5; b = 1 -> exp(-5/2); b = 2 -> exp(-5/8)
    np.testing.assert_allclose(rbf([1.0, 2.0], [[0.0, 0.0]], 1.0, False), [math.exp(-2.5)])
    np.testing.assert_allclose(rbf([1.0, 2.0], [[0.0, 0.0]], [2.0], True), [math.exp(-0.625), 1.0])


def _order1(K=2.0, g_min=0.5, beta=0.3, xi=0.4, eta=0.1):
    basis = RefBasis(centres=np.array([[0.0]]), widths=np.array([1.0]), bias=True)
    return RefChain(states=(0,), K=(K,), g_min=(g_min,), beta=(beta,), xi=(xi,), eta=(eta,),
                    basis=(basis,))


def test_order1_controller_floor_active_and_inactive():
    ctrl = ReferenceController([_order1()], projection=False, coupling=False)
    assert ctrl.nw == 4  # V (2) then W (2)
    x, r = np.array([1.0]), np.array([0.5])
    a = math.exp(-0.5)              # Theta = [exp(-1/2), 1] at X = x = 1
    z = 0.5
    F = 0.2 * a + 0.3
    # floor active: W = 0 -> G^ = g_min = 0.5
    w = np.array([0.2, 0.3, 0.0, 0.0])
    out = ctrl.control(x, r, w)
    u = (-F - 2.0 * z) / 0.5
    assert out["u"][0] == pytest.approx(u)          # = -2.8426...
    assert out["u"][0] == pytest.approx(-2.842612264, rel=1e-9)
    np.testing.assert_allclose(out["z"], [z])
    np.testing.assert_allclose(out["F_hat"], [F])
    np.testing.assert_allclose(out["G_hat"], [0.5])
    assert out["alpha"].shape == (0,)
    # adaptive law (22), n = 1: W' = beta (Theta u z - eta W), V' = xi (Theta z - eta V)
    wd = ctrl.adaptation(x, r, w)
    np.testing.assert_allclose(wd[:2], [0.4 * (a * z - 0.1 * 0.2), 0.4 * (z - 0.1 * 0.3)])
    np.testing.assert_allclose(wd[2:], [0.3 * a * u * z, 0.3 * u * z])
    # floor inactive: W = [0, 2] -> G^ = 2
    w = np.array([0.2, 0.3, 0.0, 2.0])
    out = ctrl.control(x, r, w)
    assert out["u"][0] == pytest.approx((-F - 1.0) / 2.0)
    np.testing.assert_allclose(out["G_hat"], [2.0])
    # sampled step: w + Ts w'
    u_s, w_next = ctrl.step(x, r, w, 0.01)
    np.testing.assert_allclose(u_s, out["u"])
    np.testing.assert_allclose(w_next, w + 0.01 * ctrl.adaptation(x, r, w))


def test_projection_by_hand():
    # X at the centre -> Theta = [1, 1]; K = 1, g_min = 1, beta = eta = 1, xi = 1.
    chain = _order1(K=1.0, g_min=1.0, beta=1.0, xi=1.0, eta=1.0)
    x, r = np.array([0.0]), np.array([-1.0])           # z = 1
    w = np.array([0.0, 0.0, 0.5, -0.5])                # V = 0 -> F = 0; W.Theta = 0 <= 1 -> G^ = 1
    # u = -1; W' = Theta u z - W = [-1.5, -0.5]; W'.Theta = -2 < 0
    # projected: [-1.5, -0.5] - (-2 / 2) [1, 1] = [-0.5, 0.5]
    plain = ReferenceController([chain], projection=False, coupling=False).adaptation(x, r, w)
    proj = ReferenceController([chain], projection=True, coupling=False).adaptation(x, r, w)
    np.testing.assert_allclose(plain, [1.0, 1.0, -1.5, -0.5])
    np.testing.assert_allclose(proj, [1.0, 1.0, -0.5, 0.5])
    # law increasing W.Theta: no projection. V = [-1, -1] -> F = -2, u = 1, W' = [0.5, 1.5]
    w = np.array([-1.0, -1.0, 0.5, -0.5])
    proj = ReferenceController([chain], projection=True, coupling=False).adaptation(x, r, w)
    np.testing.assert_allclose(proj[2:], [0.5, 1.5])


@pytest.mark.parametrize("inputs, c1, c2, width2", [
    ("chain_states", [1.0, 0.5], [1.0, 0.5], 1.0),    # X_1 = X_2 = [x1, x2], equal bases
    ("chain_states", [1.0, 0.5], [1.0, 0.5], 0.7),    # ... different widths
    ("leading_states", [1.0], [1.0, 0.5], 0.7),       # X_1 = [x1], X_2 = [x1, x2]
    ("errors", [1.0], [1.0, 4.5], 0.7),               # X_1 = [z1], X_2 = [z1, z2]
])
def test_order2_chain_with_and_without_coupling(inputs, c1, c2, width2):
    # every X_i sits on its single centre -> Theta_i = [1, 1] (with the bias)
    b1 = RefBasis(centres=np.array([c1]), widths=np.array([1.0]), bias=True)
    b2 = RefBasis(centres=np.array([c2]), widths=np.array([width2]), bias=True)
    chain = RefChain(states=(1, 0), K=(2.0, 1.0), g_min=(0.5, 0.1), beta=(1.0, 1.0),
                     xi=(1.0, 1.0), eta=(0.0, 0.0), basis=(b1, b2), inputs=inputs)
    x = np.array([0.5, 1.0])       # x_{1} = x[1] = 1, x_{2} = x[0] = 0.5
    w = np.array([0, 0, 0, 0, 0.25, 0.25, 1.0, 1.0])
    # z1 = 1, G1 = 0.5, alpha1 = -2 / 0.5 = -4, z2 = 4.5, F2 = 0.5, G2 = 2
    for coupling, u in ((False, (-0.5 - 4.5) / 2.0), (True, (-0.5 - 4.5 - 0.5 * 1.0) / 2.0)):
        ctrl = ReferenceController([chain], projection=False, coupling=coupling)
        out = ctrl.control(x, [0.0], w)
        np.testing.assert_allclose(out["alpha"], [-4.0])
        np.testing.assert_allclose(out["z"], [1.0, 4.5])
        np.testing.assert_allclose(out["F_hat"], [0.0, 0.5])
        np.testing.assert_allclose(out["G_hat"], [0.5, 2.0])
        np.testing.assert_allclose(out["u"], [u])
        wd = ctrl.adaptation(x, [0.0], w)
        # V1' = Theta z1, W1' = Theta x2 z1, V2' = Theta z2, W2' = Theta u z2
        np.testing.assert_allclose(wd, [1, 1, 0.5, 0.5, 4.5, 4.5, 4.5 * u, 4.5 * u])


def _plant():
    return SimpleNamespace(m=0.486, g=9.81, Ix=3.8278e-3, Iy=3.8278e-3, Iz=7.6566e-3,
                           Jr=2.8385e-5, Omega_r=0.0, Kaz=6.354e-4, Kax3=5.567e-4,
                           Kax5=5.567e-4, Kax7=6.354e-4)


def test_quadrotor_f_g_and_rhs():
    p = _plant()
    x = np.array([0.0, 1.0, 0.0, 2.0, 0.0, 3.0, 0.0, 4.0])
    f, g = quadrotor_f_g(x, p)
    np.testing.assert_allclose(f, [-p.Kaz / p.m - p.g,
                                   -p.Kax3 / p.Ix * 4 + (p.Iy - p.Iz) / p.Ix * 12,
                                   -p.Kax5 / p.Iy * 9 + (p.Iz - p.Ix) / p.Iy * 8,
                                   -p.Kax7 / p.Iz * 16 + 0.0])
    np.testing.assert_allclose(g, [1 / p.m, 1 / p.Ix, 1 / p.Iy, 1 / p.Iz])
    # hover: Uz1 = m g at rest, no disturbance -> zero derivative
    loop = SimpleNamespace(plant=p, channels=[SimpleNamespace(disturbance=lambda t: 0.0)] * 4)
    np.testing.assert_allclose(quadrotor_rhs(np.zeros(8), [p.m * p.g, 0, 0, 0], 0.0, loop),
                               np.zeros(8), atol=1e-12)


def _design(centres="diagonal", nodes=9):
    """A scenario's design as plain data (the TOML layout): the network and four channels."""
    channels = []
    for j, (s_r, g2) in enumerate(((1, 0.5), (0.9, 3), (1.1, 4), (2.8, 3))):
        channels.append({"name": str(j), "K": [10.0, 8.0], "g_min": [0.1, g2], "beta": [0.2, 0.2],
                         "xi": [0.2, 0.2], "eta": [0.01, 0.01], "w0_bias": [0.1, g2],
                         "v0_bias": [0.0, -g2 * 0.486 * 9.81 / s_r if j == 0 else 0.0]})
    net = {"centres": centres, "nodes": nodes, "range": [-2.0, 2.0], "width": [2.0], "bias": True,
           "inputs": "chain_states"}
    return {"network": net, "channel": channels}


def _loop(T=0.2, bound=1e3):
    design = _design()
    sin = lambda a, om: Sinusoid(sin=a, omega=om)  # noqa: E731
    channels = tuple(RefChannel(str(j), sin(0.1, 1.0), sin(3.0, 2.0), (s_r, s_l, 0.001, 0.4))
                     for j, (s_r, s_l) in enumerate(((1, 2), (0.9, 0.5), (1.1, 3), (2.8, 2.8))))
    return QuadrotorLoop(_plant(), channels, tuple(chains_from_design(design)), projection=True,
                         coupling=False, x0=np.zeros(8), w0=initial_weights(design), Ts=1e-3, T=T,
                         divergence_bound=bound)


def test_design_chains_weights_and_short_simulation():
    design = _design()
    chains = chains_from_design(design)
    assert [c.states for c in chains] == [(0, 1), (2, 3), (4, 5), (6, 7)]
    np.testing.assert_allclose(chains[0].basis[0].centres[:, 0], np.linspace(-2, 2, 9))
    np.testing.assert_allclose(chains[0].basis[0].centres[:, 1], np.linspace(-2, 2, 9))
    w = initial_weights(design)
    assert w.shape == (4 * 2 * 2 * 10,)
    # chain 0, step 2: V_2 at [20:30], W_2 at [30:40]; bias last
    assert w[29] == pytest.approx(-0.5 * 0.486 * 9.81)
    assert w[39] == 0.5 and w[19] == 0.1
    assert np.count_nonzero(w) == 9
    out = simulate_sampled(_loop())
    assert out["diverged_at"] is None
    assert out["t"].shape == (201,) and out["x"].shape == (201, 8)
    assert out["u"].shape == (200, 4) and out["Uz"].shape == (200, 4)
    assert np.all(np.isfinite(out["x"]))


def test_grid_centres_order():
    c = chains_from_design(_design(centres="grid", nodes=3))[0].basis[0].centres
    assert c.shape == (9, 2)
    np.testing.assert_allclose(c[:3], [[-2, -2], [-2, 0], [-2, 2]])


def test_divergence_reported():
    out = simulate_sampled(_loop(T=0.5, bound=1e-3))   # tiny bound: the altitude leaves it quickly
    assert out["diverged_at"] is not None
    n = out["x"].shape[0]
    assert out["t"].shape == (n,) and out["u"].shape == (n - 1, 4)
    assert out["t"][-1] == pytest.approx(out["diverged_at"])
    assert np.max(np.abs(out["x"][-1])) > 1e-3


def test_paper_start_is_hover_feedforward():
    from nnbs.scenarios import load_problem
    problem = load_problem("paper")
    loop = quadrotor_loop(problem)
    ctrl = loop.controller()
    assert ctrl.nw == loop.w0.shape[0] == 4 * 2 * 2 * 10
    out = ctrl.control(np.zeros(8), np.zeros(4), loop.w0)
    # G^(0) = g_min; at rest on the reference only V_2,bias of z acts: u1 = m g / s_r1
    np.testing.assert_allclose(out["G_hat"], [0.1, 0.5, 0.1, 3.0, 0.1, 4.0, 0.1, 3.0])
    p = loop.plant
    np.testing.assert_allclose(out["u"], [p.m * p.g / loop.channels[0].deadzone[0], 0, 0, 0], atol=1e-12)
    assert (p.m, p.g, loop.channels[0].deadzone[0]) == (0.486, 9.81, 1.0)


@pytest.mark.parametrize("name", ["paper", "paper-literal", "paper-finite-time"])
def test_the_numbers_read_off_a_problem_are_its_own(name):
    """The oracle's own initial weights of the scenario equal the problem's (built by
    nnbs.scenarios.build), and the runtime values come from the problem, not its origin."""
    from nnbs.scenarios import load_problem
    problem = load_problem(name)
    loop = quadrotor_loop(problem)
    np.testing.assert_array_equal(initial_weights(problem.origin.scenario), problem.w0)
    changed = quadrotor_loop(problem.with_parameters({"plant.m": 0.6, "channel.phi.deadzone.h_l": 0.3,
                                                      "channel.z.reference.cos": -2.0}))
    assert (changed.plant.m, changed.channels[1].deadzone[3]) == (0.6, 0.3)
    assert changed.channels[0].reference(0.0) == -2.0 + loop.channels[0].reference.offset
    assert changed.channels[0].reference.omega == loop.channels[0].reference.omega == 0.5
    with pytest.raises(ValueError, match="no scenario origin"):
        quadrotor_loop(__import__("dataclasses").replace(problem, origin=None))


def test_the_oracle_imports_neither_casadi_nor_symbolic():
    """In a fresh interpreter: importing the oracle and reading a scenario loads neither CasADi nor
    any nnbs.symbolic module (nor the Problem, which builds with CasADi)."""
    code = ("import sys, nnbs.oracle, nnbs.scenarios; nnbs.scenarios.load_scenario('paper'); "
            "bad = [m for m in sys.modules if m == 'casadi' or m.startswith(('casadi.', 'nnbs.symbolic')) "
            "or m in ('nnbs.problem', 'nnbs.scenarios.build')]; "
            "assert 'nnbs.oracle.quadrotor' in sys.modules and not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)
