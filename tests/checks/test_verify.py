"""nnbs.checks.verify: C in the closed loop; points where the loop operates judged against the
rounding bound of the step (a user's two-chain plant passes, cancellation passes, a wrong C step
and float range fail with their causes); the verify and codegen command-line parsers."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from nnbs.codegen.binding import load
from nnbs.codegen.build import build
from nnbs.checks.loop import compiled_controller, generate_variant, run_c_in_loop
from nnbs.checks.points import STATE_MARGIN, WEIGHT_SPREAD, OperatingBox, operating_box
from nnbs.checks.verify import Check, VerifyResult, loop_checks, point_checks, same_to_2_digits, verify
from nnbs.cli.main import build_parser
from nnbs.sim.sampled import simulate_sampled


@pytest.fixture(scope="module")
def compiled_two_chain(two_chain, tmp_path_factory):
    """{real: the two-chain plant's C controller}."""
    work = tmp_path_factory.mktemp("two-chain")
    return {real: compiled_controller(two_chain, work, real) for real in ("double", "float")}


def _parser():
    return build_parser()


def test_c_in_the_loop_matches_python_and_float_matches_double(problem, compiled):
    py = simulate_sampled(problem)
    c = run_c_in_loop(problem, compiled["double"]).result()
    f = run_c_in_loop(problem, compiled["float"]).result()
    assert c.status == py.status == f.status == "ok"
    assert np.max(np.abs(c.x - py.x)) <= 1e-9
    for a, b in ((f.u, c.u), (f.x, c.x)):
        assert np.max(np.abs(a - b)) <= 1e-3 * np.max(np.abs(b))
    mf, mc = f.metrics()["channels"], c.metrics()["channels"]
    for ch in mc:
        for key in ("rmse", "peak_u", "max_error"):
            assert same_to_2_digits(mf[ch][key], mc[ch][key]), (ch, key)


def test_codegen_cli_writes_sources(tmp_path, capsys):
    args = _parser().parse_args(["codegen", "--scenario", "paper", "--real", "float", "--out", str(tmp_path)])
    assert args.func(args) == 0
    assert (tmp_path / "nnbs_quadrotor_f32.h").exists() and "wrote" in capsys.readouterr().out


def test_verify_cli_table_and_exit_code(tmp_path, capsys):
    args = _parser().parse_args(["verify", "--scenario", "paper", "--points", "200", "--work", str(tmp_path)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "C double vs Python: max \\|dx\\|" in out and "| NO |" not in out


def test_failed_check_is_reported():
    result = VerifyResult("x", (Check("a", 2.0, 1.0), Check("b", "1 / 1", "same", True)))
    table = result.table()
    assert "| a | 2 | 1 | NO |" in table and "| b | 1 / 1 | same | yes |" in table
    assert not result.ok and [c.name for c in result.failed] == ["a"]
    assert result.verdict() == "verify: 1 of 2 checks FAILED: a = 2, bound <= 1"
    assert result.to_dict()["checks"][0] == {"name": "a", "value": 2.0, "bound": 1.0, "ok": False, "cause": ""}
    assert same_to_2_digits(3.41e-3, 3.44e-3) and not same_to_2_digits(3.3e-3, 3.44e-3)


# -- a user's own plant: the two-chain plant (orders 3 and 2) of tests/plants ------------------

def test_two_chain_plant_passes_verify(two_chain, tmp_path):
    """Points where the loop operates and errors judged against the rounding bound: every check
    passes (it failed with |x| <= 2 points and a 1e-12 relative bound on w_next)."""
    result = verify(two_chain, tmp_path, points=2000)
    print(result.summary())
    assert result.ok, result.verdict()
    assert result.region.startswith("the states and references the 10 s closed loop visited")


def test_cancellation_in_the_projection_passes_the_rounding_bound(two_chain, compiled_two_chain):
    """At |x| <= 2 the cascade drives |u| far beyond the loop's and the projection subtracts two
    large, nearly equal terms: relative errors of w_next far above 1e-12 (the old bound), yet
    within the rounding bound of the step's operations."""
    box = OperatingBox(np.array([[-2.0] * 5, [2.0] * 5]), np.array([[-1.0] * 2, [1.0] * 2]),
                       np.vstack([two_chain.w0 - 0.5, two_chain.w0 + 0.5]), "|x| <= 2")
    checks = {c.name: c for c in point_checks(two_chain, compiled_two_chain, 2000, box)}
    rel = checks["2000 points, CasADi vs numpy: max rel err w_next"].value
    assert rel > 1e-11                                           # cancellation: the old check failed
    judged = [c for c in checks.values() if c.bound == 1.0]
    assert len(judged) == 8 and all(c.ok for c in judged), [c for c in judged if not c.ok]
    assert checks["2000 points, C float vs C double: max rel err w_next"].value > 1e-3   # old float bound


def test_a_wrong_c_step_fails_verify(two_chain, compiled_two_chain, tmp_path):
    """One gain of the generated C (K_3 of chain y, 60) off in the 6th digit: the C double checks
    fail, naming the cause; CasADi against numpy still passes."""
    src = generate_variant(two_chain, tmp_path / "src", "double")[0].parent
    path = src / f"nnbs_{two_chain.controller_name}.c"
    text = path.read_text()
    assert text.count("{80.0, 20.0, 60.0, ") == 1
    path.write_text(text.replace("{80.0, 20.0, 60.0, ", "{80.0, 20.0, 60.00006, "))
    name = two_chain.controller_name
    wrong = load(build(src, name, tmp_path / "lib"), name)
    box = operating_box(simulate_sampled(two_chain))
    checks = {c.name: c for c in point_checks(two_chain, {"double": wrong, "float": compiled_two_chain["float"]},
                                              2000, box)}
    bad = checks["2000 points, C double vs CasADi: max err / rounding bound u"]
    assert not bad.ok and bad.value > 1e3 and bad.cause.startswith("not rounding")
    assert not checks["2000 points, C double vs numpy: max err / rounding bound u"].ok
    assert checks["2000 points, CasADi vs numpy: max err / rounding bound u"].ok
    loop = {c.name: c for c in loop_checks(two_chain, {"double": wrong, "float": compiled_two_chain["float"]})}
    assert not loop["10 s loop, C double vs Python: max |dx|"].ok


def test_float_range_is_named(two_chain, compiled_two_chain):
    box = OperatingBox(np.array([[1e36] * 5, [2e36] * 5]), np.array([[-1.0] * 2, [1.0] * 2]),
                       np.vstack([two_chain.w0 - 0.5, two_chain.w0 + 0.5]), "far out")
    failed = [c for c in point_checks(two_chain, compiled_two_chain, 50, box) if not c.ok]
    assert failed and all("C float vs C double" in c.name and c.cause.startswith("float range") for c in failed)


def test_float_rounding_of_a_high_gain_cascade_is_named(tmp_path):
    """Gains K = 80/80/160 on chain y: float against double along the loop parts by 1.8e-3 of
    peak |u|; the cause names the float step's own rounding at the visited states."""
    from constants import TWO_CHAIN_PLUGIN, TWO_CHAIN_SCENARIO
    from nnbs.scenarios import load_plugin, load_problem
    text = TWO_CHAIN_SCENARIO.read_text().replace("K = [80.0, 20.0, 60.0]", "K = [80.0, 80.0, 160.0]")
    scenario = tmp_path / "high-gain.toml"
    scenario.write_text(text.replace("xi = [0.02, 0.02, 0.02]", "xi = [0.2, 0.2, 0.2]"))
    problem = load_problem(scenario, load_plugin(TWO_CHAIN_PLUGIN))
    compiled = {real: compiled_controller(problem, tmp_path, real) for real in ("double", "float")}
    du = {c.name: c for c in loop_checks(problem, compiled)}["10 s loop, C float vs C double: max |du| / peak |u|"]
    assert not du.ok and "the float step's own rounding of u" in du.cause


def test_operating_box_widens_what_the_loop_visited(problem):
    run = simulate_sampled(replace(problem, T=2.0))
    box = operating_box(run)
    span = run.x.max(axis=0) - run.x.min(axis=0)
    np.testing.assert_allclose(box.x[1] - run.x.max(axis=0), STATE_MARGIN * np.where(span > 0, span, np.maximum(np.abs(run.x).max(axis=0), 1.0)))
    np.testing.assert_allclose(box.w[0], run.w.min(axis=0) - WEIGHT_SPREAD)
    X, R, W = box.sample(500, seed=1)
    assert np.all((X >= box.x[0]) & (X <= box.x[1])) and np.all((W >= box.w[0]) & (W <= box.w[1]))


def test_a_verify_table_gives_the_box(tmp_path, capsys):
    """``[verify]`` in the scenario file: the states' and references' ranges as given, checked
    with the scenario's error style."""
    from constants import TWO_CHAIN_PLUGIN, TWO_CHAIN_SCENARIO
    text = TWO_CHAIN_SCENARIO.read_text() + (
        "\n[verify]\nstates = [[0.0, 0.4], [-1.0, 1.0], [-4.0, 4.0], [-0.7, 0.1], [-1.5, 1.5]]\n"
        "references = [[0.0, 0.4], [-0.6, 0.0]]\n")
    scenario = tmp_path / "boxed.toml"
    scenario.write_text(text)
    args = _parser().parse_args(["verify", "--scenario", str(scenario), "--plugin", str(TWO_CHAIN_PLUGIN),
                                 "--points", "300", "--work", str(tmp_path / "w")])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert out.startswith("random points: states and references as given, the run's weights +-0.5")
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[-0.7, 0.1]", "[0.1, -0.7]"))
    from nnbs.cli.main import main
    code = main(["verify", "--scenario", str(bad), "--plugin", str(TWO_CHAIN_PLUGIN), "--points", "10"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err == f"nnbs verify: error: {bad}: verify.states[3] = [0.1, -0.7]: must be [low, high] with low < high"
