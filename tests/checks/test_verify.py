"""nnbs.checks.verify: C in the closed loop; the verify and codegen command-line parsers."""
from __future__ import annotations


import numpy as np

from nnbs.checks.loop import run_c_in_loop
from nnbs.checks.verify import Check, VerifyResult, same_to_2_digits
from nnbs.cli.main import build_parser
from nnbs.sim.sampled import simulate_sampled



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
    assert "C double vs Python: max |dx|" in out and "| NO |" not in out


def test_failed_check_is_reported():
    result = VerifyResult("x", (Check("a", 2.0, 1.0), Check("b", "1 / 1", "same", True)))
    table = result.table()
    assert "| a | 2 | 1 | NO |" in table and "| b | 1 / 1 | same | yes |" in table
    assert not result.ok and [c.name for c in result.failed] == ["a"]
    assert result.verdict() == "verify: 1 of 2 checks FAILED: a = 2, bound <= 1"
    assert result.to_dict()["checks"][0] == {"name": "a", "value": 2.0, "bound": 1.0, "ok": False, "cause": ""}
    assert same_to_2_digits(3.41e-3, 3.44e-3) and not same_to_2_digits(3.3e-3, 3.44e-3)
