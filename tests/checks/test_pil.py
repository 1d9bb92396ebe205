"""Processor in the loop on QEMU mps2-an386 (nnbs.checks.pil, nnbs.codegen.firmware): the float
"paper" controller on the emulated Cortex-M4 agrees with its host build in the closed loop, and
its instructions, linked size and RAM stay within bounds of the hand-written anchor built and run
beside it; the verdict is the target's budgets; a corrupted weight is caught; a fault or a hang
ends the run with a clear error."""
import json
from dataclasses import replace

import numpy as np
import pytest

from nnbs.codegen.firmware import (FirmwareError, PilSession, PilTimeout, build_plugin,
                              controller_firmware, firmware_flags, qemu_missing)
from nnbs.codegen.native import CompilerOptions
from nnbs.codegen.targets import TARGETS, step_stack_use
from nnbs.checks.budget import PilBudget
from nnbs.checks.pil import REL_DU_BOUND, run_pil
from nnbs.cli.main import main
from nnbs.checks.loop import generate_variant
from constants import C_NAMES

pytestmark = pytest.mark.skipif(qemu_missing() is not None, reason=str(qemu_missing()))

NAME = C_NAMES["float"]


#: Bounds against the hand-written anchor in the same run (generated / anchor; README "Processor
#: in the loop" measured 0.93x, 1.46x and 1.06x): a step twice as large fails every one.
ANCHOR_BOUNDS = {"instructions": 1.0, "text": 1.5, "ram": 1.1}


@pytest.fixture(scope="module")
def pil_2s(problem, tmp_path_factory):
    """``(result, work dir)`` of a 2 s PIL run of the float "paper" controller (-Os) and of the
    hand-written anchor beside it."""
    work = tmp_path_factory.mktemp("pil")
    return run_pil(problem, work, "float", "Os", T=2.0, anchor=True), work


@pytest.fixture(scope="module")
def sources(problem, tmp_path_factory):
    src = tmp_path_factory.mktemp("src") / NAME
    generate_variant(problem, src, "float")
    return src


def test_pil_closed_loop_matches_host_float(pil_2s):
    result, _ = pil_2s
    row = result.rows[0]
    assert row.stats.steps == 2001 == len(row.u_pil)
    assert max(row.max_rel_du(result.channels).values()) <= REL_DU_BOUND
    assert not np.any(row.rc)
    assert np.max(np.abs(row.u_host)) > 1.0             # the loop moved: not a trivially zero u


def test_pil_figures(pil_2s, problem, tmp_path):
    result, work = pil_2s
    d = result.to_dict()
    for key in ("instructions_per_step", "max_rel_du", "rc_nonzero", "stack_high_water_bytes",
                "text_bytes", "rmse", "rmse_host", "flash_used_bytes", "ram_used_bytes"):
        assert key in d
    ins = result.rows[0].stats.instructions
    assert ins.n == 2001 and 0 < ins.min <= ins.mean <= ins.max
    ratios = result.ratios()
    assert set(ratios) == set(ANCHOR_BOUNDS)
    for key, bound in ANCHOR_BOUNDS.items():
        assert ratios[key] <= bound, (key, ratios[key])
    assert result.ok and all(ok for _, _, ok in result.checks() if ok is not None)
    # SysTick under -icount counts the same window (plus the two SysTick reads) independently
    assert abs(result.rows[0].systick_instructions - ins.mean) <= 0.01 * ins.mean
    assert set(d["rmse"]) == set(d["rmse_host"]) == set(problem.channel_names)
    assert d["text_bytes"] > 0 and d["by_origin"]["libm"]["text"] > 0
    # the painted stack holds at least the static frames of step and the chain function
    static = step_stack_use(work / "src" / NAME, NAME, tmp_path,
                            CompilerOptions(TARGETS["cortex-m4"].cc, firmware_flags("Os")))
    assert static.bytes <= d["stack_high_water_bytes"] < 4096
    json.dumps(d)


def test_verdict_is_the_targets_budgets(pil_2s):
    """The verdict follows the budgets the user gives, not the anchor: a target with less RAM,
    less flash or a slower clock than the step needs fails on that line alone."""
    result, _ = pil_2s
    gen = result.rows[0]
    share = 2 * gen.stats.instructions.mean / 168.0 / 1000.0            # CPI 2, 168 MHz, Ts = 1 ms
    for budget, line in ((PilBudget(ram_bytes=gen.ram_used - 1), "RAM"),
                         (PilBudget(flash_bytes=gen.flash_used - 1), "flash"),
                         (PilBudget(clock_mhz=168.0 * share * 0.999), "share of Ts")):
        tight = replace(result, budget=budget)
        failed = [what for what, _, ok in tight.checks() if ok is False]
        assert not tight.ok and len(failed) == 1 and line in failed[0], failed
    with pytest.raises(ValueError, match="PilBudget.ram_bytes"):
        PilBudget(ram_bytes=0)


def test_corrupted_weight_is_caught(problem, tmp_path):
    result = run_pil(problem, tmp_path, "float", "Os", T=0.2, anchor=False,
                     test_defines=("PIL_CORRUPT_WEIGHT=9",))
    assert max(result.rows[0].max_rel_du(result.channels).values()) > REL_DU_BOUND
    assert not result.ok


def test_fault_ends_the_run_with_a_clear_error(sources, tmp_path):
    fw = controller_firmware(sources, NAME, tmp_path / "fw", "Os", ("PIL_FAULT_AT=3",))
    with pytest.raises(FirmwareError, match="exit code 10[25].*(HardFault|UsageFault)"):
        with PilSession(fw, tmp_path / "run", None, timeout=5.0) as session:
            for _ in range(10):
                session.step(np.zeros(8), np.zeros(4))


def test_hang_ends_the_run_with_a_timeout(sources, tmp_path):
    fw = controller_firmware(sources, NAME, tmp_path / "fw", "Os", ("PIL_HANG_AT=2",))
    with pytest.raises(PilTimeout, match="no reply within 0.5 s at step 3"):
        with PilSession(fw, tmp_path / "run", build_plugin(tmp_path)) as session:
            session.timeout = 0.5          # after the boot, which a loaded machine can make slow
            for _ in range(10):
                session.step(np.zeros(8), np.zeros(4))


def test_a_timeout_too_short_to_boot_says_so(sources, tmp_path):
    """--timeout 0.001 said "firmware hung?"; the message names the timeout as the likely cause."""
    fw = controller_firmware(sources, NAME, tmp_path / "fw", "Os")
    with pytest.raises(PilTimeout, match=r"no reply within 0.001 s at boot: the firmware hung, or the timeout "
                                         r"\(--timeout\) is too short for the emulator to boot"):
        with PilSession(fw, tmp_path / "run", None, timeout=0.001):
            pass


def test_cli_writes_pil_json(tmp_path, capsys):
    """``nnbs pil --scenario paper`` passes on the target's budgets (it exited 1 on the anchor's
    RAM ratio, 1.06x); the anchor ratios stay in the table, within the bounds above."""
    code = main(["pil", "--scenario", "paper", "--seconds", "0.05", "--out", str(tmp_path)])
    data = json.loads((tmp_path / "pil.json").read_text())
    judged = [c for c in data["checks"] if c["ok"] is not None]
    assert code == 0 and data["ok"] and len(judged) == 5 and all(c["ok"] for c in judged), data["checks"]
    assert data["anchor"] is not None and set(data["ratios"]) == set(ANCHOR_BOUNDS)
    for key, bound in ANCHOR_BOUNDS.items():
        assert data["ratios"][key] <= bound, (key, data["ratios"][key])
    assert "hand-written anchor" in capsys.readouterr().out


def test_cli_budget_flags_decide_the_verdict(tmp_path, capsys):
    """``--ram-budget`` below what the step needs: exit 1 on the RAM line alone."""
    code = main(["pil", "--scenario", "paper", "--seconds", "0.02", "--ram-budget", "1000", "--out", str(tmp_path)])
    data = json.loads((tmp_path / "pil.json").read_text())
    failed = [c["check"] for c in data["checks"] if c["ok"] is False]
    assert code == 1 and len(failed) == 1 and failed[0].startswith("RAM (.data + .bss added + stack of step) <= 1000 B")
    assert data["settings"]["ram_budget_bytes"] == 1000 and "a check failed" in capsys.readouterr().out
