"""CasADi controller Functions (11), (17), (22) against the independent numpy reference."""

import numpy as np
import pytest

from nnbs.symbolic import ChainController, Controller, RBFBasis, diagonal_centres, grid_centres, nn_input_dim
from nnbs.oracle import ReferenceController

POINTS = 1000
TS = 1e-3


def random_chain(order: int, states, bias: bool, inputs: str, include_reference: bool, seed: int):
    rng = np.random.default_rng(seed)
    basis = []
    for i in range(order):
        dim = nn_input_dim(inputs, order, i, include_reference)
        centres = grid_centres(2, -1.0, 1.0, dim) if dim <= 2 else diagonal_centres(4, -2.0, 2.0, dim)
        basis.append(RBFBasis(centres, rng.uniform(0.5, 2.0, len(centres)), bias=bias))
    return ChainController(
        states=states, K=tuple(rng.uniform(1, 10, order)), g_min=tuple(rng.uniform(0.05, 0.5, order)),
        beta=tuple(rng.uniform(0.1, 1, order)), xi=tuple(rng.uniform(0.1, 1, order)),
        eta=tuple(rng.uniform(0.01, 0.1, order)), basis=tuple(basis), inputs=inputs,
        include_reference=include_reference, name=f"c{seed}")


CASES = [
    # (orders of the chains, bias, projection, coupling, inputs, include_reference)
    ((1,), False, False, False, "chain_states", False),
    ((1,), True, True, False, "errors", True),
    ((2,), True, True, False, "chain_states", False),
    ((2,), False, False, True, "leading_states", False),
    ((2,), True, True, True, "errors", False),
    ((3,), False, True, True, "chain_states", False),
    ((3,), True, False, False, "leading_states", True),
    ((3,), True, True, True, "errors", False),
    ((2, 1, 3), True, True, True, "chain_states", False),
]


def _pair(orders, bias, projection, coupling, inputs, include_reference):
    chains, start = [], 0
    for k, n in enumerate(orders):
        chains.append(random_chain(n, tuple(range(start, start + n)), bias, inputs, include_reference, seed=10 * k + n))
        start += n
    sym = Controller(chains, start, projection=projection, coupling=coupling)
    ref = ReferenceController(chains, projection=projection, coupling=coupling)
    return sym, ref


def random_inputs(ctrl, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-2, 2, (POINTS, ctrl.nx))
    r = rng.uniform(-1, 1, (POINTS, ctrl.nr))
    w = rng.uniform(-1, 1, (POINTS, ctrl.layout.nw))
    return x, r, w


def assert_close(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = np.maximum(np.abs(b).max(), 1e-300)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize("case", CASES, ids=[f"orders{c[0]}-bias{c[1]}-proj{c[2]}-coup{c[3]}-{c[4]}" for c in CASES])
def test_functions_equal_reference(case):
    sym, ref = _pair(*case)
    x, r, w = random_inputs(sym)
    u, z, alpha, F_hat, G_hat = (np.array(v).T for v in sym.control.map(POINTS)(x.T, r.T, w.T))
    w_dot = np.array(sym.adaptation.map(POINTS)(x.T, r.T, w.T)).T
    u_step, w_next = (np.array(v).T for v in sym.step(TS).map(POINTS)(x.T, r.T, w.T))
    expected = {k: [] for k in ("u", "z", "alpha", "F_hat", "G_hat", "w_dot", "w_next")}
    for k in range(POINTS):
        out = ref.control(x[k], r[k], w[k])
        for key in ("u", "z", "alpha", "F_hat", "G_hat"):
            expected[key].append(out[key])
        expected["w_dot"].append(ref.adaptation(x[k], r[k], w[k]))
        expected["w_next"].append(ref.step(x[k], r[k], w[k], TS)[1])
    for key, got in (("u", u), ("z", z), ("F_hat", F_hat), ("G_hat", G_hat), ("w_dot", w_dot),
                     ("w_next", w_next)):
        assert_close(got, expected[key])
    if alpha.size:
        assert_close(alpha, expected["alpha"])
    assert_close(u_step, expected["u"])


def test_points_exercise_both_branches():
    """The random points hit the floor and the projection both on and off."""
    sym, _ = _pair((2,), True, True, False, "chain_states", False)
    x, r, w = random_inputs(sym)
    G_hat = np.array(sym.control.map(POINTS)(x.T, r.T, w.T)[4])
    on_floor = np.isclose(G_hat, np.array(sym.chains[0].g_min)[:, None], rtol=0, atol=0)
    assert 0.1 < on_floor.mean() < 0.9
    plain = Controller(sym.chains, sym.nx, projection=False)
    differs = np.any(np.array(sym.adaptation.map(POINTS)(x.T, r.T, w.T))
                     != np.array(plain.adaptation.map(POINTS)(x.T, r.T, w.T)), axis=0)
    assert 0.05 < differs.mean() < 0.95


def test_weight_layout_pack_unpack():
    sym, ref = _pair((2, 1), True, False, False, "chain_states", False)
    layout = sym.layout
    assert layout.nw == ref.nw == sum(2 * b.size for ch in sym.chains for b in ch.basis)
    w = np.arange(layout.nw, dtype=float)
    parts = layout.unpack(w)
    assert np.array_equal(layout.pack(parts), w)
    assert [(b.chain, b.step, b.kind) for b in layout.blocks] == [
        (0, 1, "V"), (0, 1, "W"), (0, 2, "V"), (0, 2, "W"), (1, 1, "V"), (1, 1, "W")]
    assert layout.labels()[0] == "c2.1.V[0]"
    with pytest.raises(ValueError, match="entries"):
        layout.unpack(np.zeros(layout.nw + 1))


@pytest.mark.parametrize("kwargs, match", [
    (dict(K=(1.0, -2.0)), "K"),
    (dict(K=(1.0,)), "K"),
    (dict(g_min=(0.1, float("nan"))), "g_min"),
    (dict(inputs="everything"), "inputs"),
    (dict(include_reference=True), "dim"),
])
def test_bad_chain_design(kwargs, match):
    basis = RBFBasis(diagonal_centres(3, -1, 1, 2), 1.0)
    design = dict(states=(0, 1), K=(1.0, 1.0), g_min=(0.1, 0.1), beta=(0.1, 0.1), xi=(0.1, 0.1),
                  eta=(0.01, 0.01), basis=(basis, basis))
    design.update(kwargs)
    with pytest.raises(ValueError, match=match):
        ChainController(**design)


def test_step_rejects_bad_sample_time():
    sym, _ = _pair((1,), False, False, False, "chain_states", False)
    with pytest.raises(ValueError, match="Ts"):
        sym.step(0.0)
