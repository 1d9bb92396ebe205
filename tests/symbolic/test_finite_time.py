"""The finite-time option -k sig(z)^gamma in (11), (17): symbolic = numpy oracle = C (double and
float), finite at z = 0, the scenario key validated, and the C of "paper" unchanged when it is off."""
from __future__ import annotations

import math
import re

import casadi as ca
import numpy as np
import pytest

from nnbs.codegen.binding import load
from nnbs.codegen.build import build
from nnbs.codegen.targets import ToolchainMissing, cross_compile
from nnbs.symbolic import ChainController, Controller, FiniteTime, RBFBasis, diagonal_centres, sig_power
from nnbs.checks.loop import generate_variant, variant_name
from nnbs.checks.verify import verify
from nnbs.oracle import ReferenceController, chains_from_design
from nnbs.scenarios.build import build_problem
from nnbs.scenarios.schema import ScenarioError, load_scenario, parse_scenario

from test_controller import assert_close, random_chain, random_inputs

SCENARIO = "paper-finite-time"
REALS = ("double", "float")


@pytest.fixture(scope="module")
def ft_scenario():
    return load_scenario(SCENARIO)


@pytest.fixture(scope="module")
def ft_problem(ft_scenario):
    return build_problem(ft_scenario)


@pytest.fixture(scope="module")
def ft_compiled(ft_problem, tmp_path_factory):
    root = tmp_path_factory.mktemp("ft")
    out = {}
    for real in REALS:
        src = root / real
        generate_variant(ft_problem, src, real)
        name = variant_name(ft_problem, real)
        out[real] = (src, load(build(src, name, root / f"lib-{real}"), name))
    return out


def test_sig_power_values():
    """sig(z)^gamma = sign(z) |z|^gamma: exact values, odd, 0 (not NaN) at +-0."""
    z, g = ca.SX.sym("z"), ca.SX.sym("g")
    f = ca.Function("f", [z, g], [sig_power(z, g)])
    assert float(f(-8.0, 1.0 / 3.0)) == pytest.approx(-2.0, rel=1e-15)
    assert float(f(8.0, 1.0 / 3.0)) == pytest.approx(2.0, rel=1e-15)
    assert float(f(0.25, 0.5)) == 0.5
    for zero in (0.0, -0.0):
        assert float(f(zero, 0.6)) == 0.0
    # its derivative blows up at 0 (the reason the term gives finite time), but the value does not
    df = ca.Function("df", [z, g], [ca.jacobian(sig_power(z, g), z)])
    assert float(df(1e-12, 0.6)) == pytest.approx(0.6 * 1e-12 ** -0.4, rel=1e-12)


def test_order1_by_hand():
    """u = (-F^ - K z - k sig(z)^gamma) / G^ for one order-1 chain, computed by hand."""
    basis = RBFBasis(np.array([[0.0]]), 1.0, bias=True)
    chain = ChainController(states=(0,), K=(2.0,), g_min=(0.5,), beta=(0.3,), xi=(0.4,), eta=(0.1,),
                            basis=(basis,), finite_time=FiniteTime(0.6, (1.5,)))
    sym = Controller([chain], 1)
    x, r, w = 1.0, 0.5, [0.2, 0.3, 0.0, 0.0]            # z = 0.5, G^ = g_min = 0.5
    F = 0.2 * math.exp(-0.5) + 0.3
    u = (-F - 2.0 * 0.5 - 1.5 * 0.5 ** 0.6) / 0.5
    assert float(sym.control(x, r, w)[0]) == pytest.approx(u, rel=1e-14)
    ref = ReferenceController([chain], projection=False, coupling=False)
    assert float(ref.control([x], [r], w)["u"][0]) == pytest.approx(u, rel=1e-14)
    # x = 0: z = -0.5, Theta = [1, 1], F^ = 0.5; the term changes sign with z
    assert float(sym.control(0.0, 0.5, w)[0]) == pytest.approx((-0.5 + 2.0 * 0.5 + 1.5 * 0.5 ** 0.6) / 0.5,
                                                               rel=1e-14)


FT_CASES = [((1,), False, False), ((2,), True, True), ((3,), True, False), ((2, 1, 3), True, True)]


@pytest.mark.parametrize("orders, projection, coupling", FT_CASES)
def test_functions_equal_reference(orders, projection, coupling):
    """control, adaptation and step with the option on equal the numpy oracle at 1000 points."""
    chains, start = [], 0
    rng = np.random.default_rng(len(orders))
    for k, n in enumerate(orders):
        base = random_chain(n, tuple(range(start, start + n)), True, "chain_states", False, seed=10 * k + n)
        ft = FiniteTime(float(rng.uniform(0.3, 0.9)), tuple(rng.uniform(0.0, 3.0, n)))
        chains.append(ChainController(**{**base.__dict__, "finite_time": ft}))
        start += n
    sym = Controller(chains, start, projection=projection, coupling=coupling)
    ref = ReferenceController(chains, projection=projection, coupling=coupling)
    plain = Controller([ChainController(**{**c.__dict__, "finite_time": None}) for c in chains], start,
                       projection=projection, coupling=coupling)
    x, r, w = random_inputs(sym)
    u = np.array(sym.control.map(len(x))(x.T, r.T, w.T)[0]).T
    u_step, w_next = (np.array(v).T for v in sym.step(1e-3).map(len(x))(x.T, r.T, w.T))
    u_mx, w_mx = (np.array(v).T for v in sym.step_mx(1e-3).map(len(x))(x.T, r.T, w.T))
    expected = [ref.step(x[k], r[k], w[k], 1e-3) for k in range(len(x))]
    assert_close(u, [e[0] for e in expected])
    assert_close(u_step, [e[0] for e in expected])
    assert_close(w_next, [e[1] for e in expected])
    assert_close(u_mx, u_step)
    assert_close(w_mx, w_next)
    u_plain = np.array(plain.control.map(len(x))(x.T, r.T, w.T)[0]).T
    assert np.mean(np.abs(u - u_plain) > 1e-6) > 0.9              # the term is really there


def test_bad_finite_time_design():
    for gamma in (0.0, 1.0, 1.5, float("nan")):
        with pytest.raises(ValueError, match="gamma"):
            FiniteTime(gamma, (1.0,))
    with pytest.raises(ValueError, match="k"):
        FiniteTime(0.5, (-1.0,))
    basis = RBFBasis(diagonal_centres(3, -1, 1, 2), 1.0)
    with pytest.raises(ValueError, match="finite_time.k"):
        ChainController(states=(0, 1), K=(1.0, 1.0), g_min=(0.1, 0.1), beta=(0.1, 0.1), xi=(0.1, 0.1),
                        eta=(0.01, 0.01), basis=(basis, basis), finite_time=FiniteTime(0.5, (1.0,)))


def _with_finite_time(value) -> dict:
    data = load_scenario("paper").to_dict()
    data["channel"][1]["finite_time"] = value
    return data


@pytest.mark.parametrize("value, expected", [
    ({"gamma": 1.0, "k": [1.0, 1.0]}, ["channel[1] (phi).finite_time.gamma = 1.0", "< 1"]),
    ({"gamma": 0.0, "k": [1.0, 1.0]}, ["finite_time.gamma = 0.0", "> 0"]),
    ({"gamma": 0.5, "k": [1.0, -1.0]}, ["finite_time.k[1] = -1.0", ">= 0"]),
    ({"gamma": 0.5, "k": [1.0]}, ["finite_time.k = [1.0]", "2 entries"]),
    ({"gamma": 0.5}, ["finite_time.k: missing"]),
    ({"gamma": 0.5, "k": [1.0, 1.0], "p": 2}, ["finite_time.p", "unknown key"]),
    (0.6, ["finite_time = 0.6", "table"]),
])
def test_scenario_key_validated(value, expected):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_with_finite_time(value))
    for text in expected:
        assert text in str(info.value)


def test_scenario_round_trip_and_default(ft_scenario):
    assert all(c.finite_time is None for c in load_scenario("paper").channels)
    assert "finite_time" not in load_scenario("paper").to_dict()["channel"][0]
    assert parse_scenario(ft_scenario.to_dict()) == ft_scenario
    assert [(c.finite_time.gamma, c.finite_time.k) for c in ft_scenario.channels] == [(0.7, (1.0, 0.0))] * 4
    chains = chains_from_design(ft_scenario.to_dict())
    assert chains[2].finite_time.gamma == 0.7


def test_c_equals_casadi_and_numpy_at_points_and_in_the_loop(ft_problem, tmp_path):
    """The verify checks (C double = CasADi = numpy to 1e-12, float within 1e-3, at random
    points and along the 20 s closed loop) all pass with the option on."""
    checks = verify(ft_problem, tmp_path, points=1000).checks
    failed = [c for c in checks if not c.ok]
    assert not failed, failed
    names = {c.name for c in checks}
    assert "1000 points, C double vs numpy: max rel err u" in names
    assert any(n.startswith("20 s loop, C float vs C double: max |dx|") for n in names)


@pytest.mark.parametrize("real", REALS)
def test_c_finite_at_zero_error(ft_problem, ft_compiled, real):
    """At x = 0, r = 0, w = w0 every z_i is exactly 0: the C step returns 0 and the command of
    the same design without the option (the term vanishes, no NaN from pow)."""
    _, c = ft_compiled[real]
    c.init()
    code, u = c.step_status(np.zeros(8), np.zeros(4))
    assert code == 0 and np.all(np.isfinite(u))
    z = np.array(ft_problem.controller.control(np.zeros(8), np.zeros(4), ft_problem.w0)[1]).ravel()
    assert np.all(z == 0.0)
    plain = Controller([ChainController(**{**ch.__dict__, "finite_time": None})
                        for ch in ft_problem.controller.chains], 8, projection=True)
    u_plain = np.array(plain.control(np.zeros(8), np.zeros(4), ft_problem.w0)[0]).ravel()
    np.testing.assert_allclose(u, u_plain, rtol=1e-6 if real == "float" else 1e-15)


def test_generated_c_uses_pow_and_float_uses_powf(ft_compiled):
    double = (ft_compiled["double"][0] / "nnbs_quadrotor_eval.c").read_text()
    single = (ft_compiled["float"][0] / "nnbs_quadrotor_f32_eval.c").read_text()
    assert re.search(r"\bpow\(", double) and "casadi_sign(" in double
    assert re.search(r"\bpowf\(", single) and not re.search(r"\bpow\(", single)
    assert "fabsf(" in single and not re.search(r"\bfabs\(", single) and "double" not in single
    wrapper = (ft_compiled["double"][0] / "nnbs_quadrotor.c").read_text()
    assert "finite-time option, [k (one per step); gamma]" in wrapper


def test_float_cortex_m4_calls_no_double_helper(ft_compiled, tmp_path):
    try:
        report = cross_compile(ft_compiled["float"][0], "quadrotor_f32", tmp_path)
    except ToolchainMissing as exc:
        pytest.skip(str(exc))
    assert "powf" in report.undefined
    assert not [s for s in report.undefined if s.startswith("__aeabi_d") or s in ("pow", "exp", "fmax", "fabs")], \
        report.undefined


def test_paper_c_unchanged_by_the_option_code(problem, tmp_path):
    """With the option absent the generated C of "paper" has no pow and names no finite-time
    parameters (the committed generated/ output is compared byte for byte in test_codegen)."""
    for real in REALS:
        for path in generate_variant(problem, tmp_path / real, real):
            text = path.read_text()
            assert "pow" not in text and "finite-time" not in text, path.name


def test_no_linearisation_with_the_option(ft_problem):
    from nnbs.symbolic import OperatingPoint, controller_jacobians
    point = OperatingPoint(x=np.zeros(8), r=np.zeros(4), w=ft_problem.w0, u=np.zeros(4), t=0.0)
    with pytest.raises(ValueError, match="infinite slope"):
        controller_jacobians(ft_problem.controller, point)


def test_fast_path_and_numpy_loop_with_the_option(ft_scenario, tmp_path):
    """The compiled fast path (which the claims study runs) equals the CasADi loop bit for bit
    with the option on, and the independent numpy loop to 1e-8, from a perturbed start."""
    from nnbs import oracle
    from nnbs.sim.fast.horizon import CompileOptions, simulate_fast
    from nnbs.sim.sampled import simulate_sampled
    data = ft_scenario.to_dict()
    data["simulation"]["T"] = 0.5
    data["simulation"]["x0"] = [0.3, 0.0, 0.1, 0.0, -0.1, 0.0, 0.05, 0.0]
    sc = parse_scenario(data)
    fast = simulate_fast(build_problem(sc), CompileOptions(cache_dir=tmp_path))
    vm = simulate_sampled(build_problem(sc))
    assert fast.status == vm.status == "ok"
    for name in ("x", "u", "z", "w"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(vm, name), err_msg=name)
    ref = oracle.simulate_sampled(oracle.quadrotor_loop(build_problem(sc)))
    np.testing.assert_allclose(fast.x, ref["x"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(fast.w[-1], ref["w"], rtol=0, atol=1e-8)
