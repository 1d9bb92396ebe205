"""nnbs.symbolic.linearize: exact Jacobians against python-control's numerical linearisation, a
hand-solvable chain, and the sampled-data Ts limit against simulation."""
import dataclasses as dc

import casadi as ca
import control
import numpy as np
import pytest

from nnbs.symbolic import ChainController, Chain, Controller, DeadZone, RBFBasis, StrictFeedbackPlant
from nnbs.symbolic.linearize import OperatingPoint, deadzone_slopes, trim_command
from nnbs.analysis.linear import linearize_loop
from nnbs.scenarios.build import build_problem
from nnbs.scenarios.schema import load_scenario
from nnbs.sim.sampled import simulate_sampled
from nnbs.analysis.stability import max_stable_Ts


def _hover(problem):
    x0 = np.zeros(problem.plant.nx)
    return OperatingPoint(x0, np.zeros(problem.controller.nr), problem.w0, trim_command(problem.bound_plant, x0))


def test_trim_is_hover_thrust():
    p = build_problem(load_scenario("paper"))
    u = trim_command(p.bound_plant, np.zeros(8))
    dz = p.bound_plant.chains[0].deadzone
    assert u[0] == pytest.approx(0.486 * 9.81 / dz.s_r + dz.h_r)
    assert np.all(u[1:] == 0)
    assert deadzone_slopes(p.bound_plant, u, "exact").tolist() == [dz.s_r, 0, 0, 0]


@pytest.mark.parametrize("name", ["paper", "paper-literal"])
def test_exact_jacobian_matches_numerical_linearize(name):
    """Dead-zone slope taken at the controller's own command at x = 0 (for "paper-literal" that is
    u = 0, in the band, not the trim command), so both sides linearise the same function."""
    p = build_problem(load_scenario(name))
    point = _hover(p)
    u_ctrl = np.array(p.controller.control(point.x, point.r, point.w)[0]).reshape(-1)
    point = dc.replace(point, u=u_ctrl)
    loop = linearize_loop(p.bound_plant, p.controller, point, deadzone="exact")
    x, r, w = ca.SX.sym("x", 8), ca.DM(point.r), ca.DM(point.w)
    f = ca.Function("f", [x], [p.plant.dynamics(x, p.controller.control(x, r, w)[0], 0, p.p)])
    sys = control.nlsys(lambda t, x, u, params: np.array(f(x)).reshape(-1), None,
                        states=8, inputs=0, outputs=8)
    A_num = control.linearize(sys, np.zeros(8), np.zeros(0)).A
    A = loop.continuous().A
    assert np.linalg.norm(A - A_num) <= 1e-6 * np.linalg.norm(A)


def test_controller_jacobians_with_gains_as_inputs_equal_those_of_the_numeric_laws():
    """The Jacobians are made once per controller structure with the gains as an input and then
    evaluated for each controller's gains: bit for bit those of the controller's own laws
    (control, adaptation) differentiated with its gains as numbers, for other gains too (weights
    off the G^ floor, so that no step is nudged to one side); so are G^ and the floor gaps
    W^T Theta - g_min, Theta read off control's F^ = V^T Theta."""
    from nnbs.symbolic.linearize import controller_G_hat, controller_jacobians
    p = build_problem(load_scenario("paper"))
    point = dc.replace(_hover(p), w=np.asarray(p.w0) * 1.3 + 0.01)
    tuned = p.with_gains({"channel.z.K[0]": 17.5, "channel.theta.g_min[1]": 5.2, "channel.phi.xi[1]": 3.1,
                          "channel.psi.beta[1]": 0.7, "channel.z.eta[1]": 0.02})
    for ctrl in (p.controller, tuned.controller):
        x, r, w = ca.SX.sym("x", ctrl.nx), ca.SX.sym("r", ctrl.nr), ca.SX.sym("w", ctrl.layout.nw)
        u, G_hat, w_dot = ctrl.control(x, r, w)[0], ctrl.control(x, r, w)[4], ctrl.adaptation(x, r, w)
        outs = [u, w_dot, G_hat] + [ca.jacobian(e, v) for e in (u, w_dot) for v in (x, r, w)]
        expected = [np.array(v) for v in ca.Function("j", [x, r, w], outs)(point.x, point.r, point.w)]
        got = controller_jacobians(ctrl, point)
        assert np.all(np.abs(got["floor_gap"]) > 1e-6)
        for key, value in zip(["u", "w_dot", "G_hat", "Kx", "Kr", "Kw", "Wx", "Wr", "Ww"], expected):
            assert np.array_equal(np.asarray(got[key]).reshape(value.shape), value), key
        assert np.array_equal(controller_G_hat(ctrl, point.x, point.r, point.w), expected[2].reshape(-1))
        dF_dw = np.array(ca.Function("f", [x, r, w], [ca.jacobian(ctrl.control(x, r, w)[3], w)])(
            point.x, point.r, point.w))
        steps = [(j, i) for j, c in enumerate(ctrl.chains) for i in range(c.order)]
        gaps = [point.w[ctrl.layout.block(j, i + 1, "W").slice] @ dF_dw[k, ctrl.layout.block(j, i + 1, "V").slice]
                - ctrl.chains[j].g_min[i] for k, (j, i) in enumerate(steps)]
        assert np.array_equal(got["floor_gap"], gaps)


def test_hand_solvable_chain_eigenvalues():
    a, b, s, K1, K2, g1, g2 = -0.3, 2.0, 1.5, 4.0, 3.0, 0.5, 0.8
    x, t = ca.SX.sym("x", 2), ca.SX.sym("t")
    dz = DeadZone(s, s, 0.01, 0.01)
    plant = StrictFeedbackPlant(x, t, [Chain((0, 1), (0, a * x[1]), (1, b), (0, 0), dz)])
    basis = RBFBasis(np.array([[0.0, 0.0], [1.0, 1.0]]), 1.0, bias=True)
    chain = ChainController((0, 1), (K1, K2), (g1, g2), (0.1, 0.1), (0.1, 0.1), (0.0, 0.0), (basis, basis))
    ctrl = Controller([chain], 2)
    w = ctrl.layout.pack({(0, 1, "W"): [0, 0, g1], (0, 2, "W"): [0, 0, g2]})   # G^ = g_min, F^ = 0
    point = OperatingPoint(np.zeros(2), np.zeros(1), w, trim_command(plant, np.zeros(2)))
    loop = linearize_loop(plant, ctrl, point, deadzone="mean")                 # slope s in the band
    k, c = b * s * K2 / g2, K1 / g1                                            # u = -(K2/g2)(x2 + c x1)
    expected = np.roots([1.0, k - a, k * c])
    assert np.sort_complex(np.linalg.eigvals(loop.continuous().A)) == pytest.approx(np.sort_complex(expected), rel=1e-10)


def test_max_stable_Ts_matches_simulation_both_sides():
    """A near-linear variant of "paper" (symmetric dead-zones, 1e-4 band): the linear bound holds
    on both sides within 10 %."""
    sc = load_scenario("paper")
    chs = tuple(dc.replace(c, deadzone=dc.replace(c.deadzone, s_l=c.deadzone.s_r, h_r=1e-4, h_l=1e-4))
                for c in sc.channels)
    sc = dc.replace(sc, channels=chs)
    p = build_problem(sc)
    Ts = max_stable_Ts(linearize_loop(p.bound_plant, p.controller, _hover(p)))
    assert 1e-3 < Ts < 5e-3
    below = simulate_sampled(dc.replace(build_problem(sc.replace({"simulation.Ts": 0.9 * Ts})), T=3.0))
    above = simulate_sampled(dc.replace(build_problem(sc.replace({"simulation.Ts": 1.1 * Ts})), T=3.0))
    assert below.status == "ok" and above.status == "diverged"


def test_floor_jacobian_is_one_sided():
    """At w0 of "paper" every W^T Theta equals g_min (a tie, where CasADi's fmax derivative is
    1/2): side="floor" gives dG^/dW = 0, so u does not depend on W; side="raw" does."""
    from nnbs.symbolic.linearize import controller_jacobians
    p = build_problem(load_scenario("paper"))
    point = _hover(p)
    W_cols = np.concatenate([np.arange(b.start, b.start + b.size) for b in p.controller.layout.blocks
                             if b.kind == "W"])
    floor = controller_jacobians(p.controller, point, side="floor")
    raw = controller_jacobians(p.controller, point, side="raw")
    assert np.allclose(floor["floor_gap"], 0.0)
    assert np.all(floor["Kw"][:, W_cols] == 0.0)
    assert np.abs(raw["Kw"][0, W_cols]).max() > 1.0          # thrust: du1/dW = -u1 Theta / G^


def test_per_channel_loops_carry_the_mimo_poles():
    """At hover the chains decouple: the four per-channel closed loops hold exactly the MIMO poles,
    and each is a named StateSpace with r_j in, y_j and u_j out."""
    p = build_problem(load_scenario("paper"))
    loop = linearize_loop(p.bound_plant, p.controller, _hover(p))
    for Ts in (None, p.Ts):
        mimo = loop.continuous() if Ts is None else loop.sampled(Ts)
        per_channel = np.concatenate([loop.channel(j, Ts).poles() for j in range(4)])
        assert np.sort_complex(per_channel) == pytest.approx(np.sort_complex(mimo.poles()), rel=1e-9, abs=1e-12)
    sys = loop.channel(1).ss()
    assert sys.input_labels == ["r_phi"] and sys.output_labels == ["y_phi", "u2"]
    assert sys.state_labels == ["x3", "x4"]
