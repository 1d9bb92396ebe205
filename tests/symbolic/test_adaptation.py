"""nnbs.symbolic.adaptation: the factored weight update (22) read back from a chain's step
Function (what lets the generated C loop over weight blocks) finds the blocks of "paper", gives
the same next weights as the whole Function, and refuses an update of another form."""
from __future__ import annotations

import casadi as ca
import numpy as np

from nnbs.symbolic import factor_weight_update


def test_factor_update_finds_the_weight_blocks_and_refuses_other_forms(problem):
    group = problem.controller.chain_groups(problem.Ts)[0]
    assert group.chains == [0, 1, 2, 3] and group.parameters.shape == (4, 10)
    split = factor_weight_update(group.function)
    assert split.blocks == [(0, 10, 0), (10, 10, 0), (20, 10, 0), (30, 10, 0)]   # V1 W1 V2 W2
    assert split.function.nnz_out(0) == 10 and split.function.nnz_out(2) == 8     # shared theta; (c, d) x 4
    args = group.function.sx_in()
    theta, u, w_next = group.function.call(args)
    assert factor_weight_update(ca.Function("f", args, [theta, u, 2 * w_next])) is None


def test_factored_update_gives_the_chain_functions_next_weights(problem):
    """The wrapper's loop ``w + ((c * theta) - (d * w))`` over the blocks equals the whole
    Function's ``w_next`` bit for bit, and ``u`` is the same, at random points."""
    group = problem.controller.chain_groups(problem.Ts)[0]
    split = factor_weight_update(group.function)
    rng = np.random.default_rng(4)
    w0 = problem.w0[group.weights[:40]]
    for _ in range(50):
        xs, r, w = rng.uniform(-2, 2, 2), rng.uniform(-1, 1), w0 + rng.uniform(-0.5, 0.5, 40)
        _, u, w_next = (np.array(v).ravel() for v in group.function(xs, r, w, group.parameters[1]))
        theta, u_split, coef = (np.array(v).ravel() for v in split.function(xs, r, w, group.parameters[1]))
        loop = np.empty(40)
        for b, (first, size, t0) in enumerate(split.blocks):
            c, d = coef[2 * b], coef[2 * b + 1]
            k = slice(first, first + size)
            loop[k] = w[k] + ((c * theta[t0:t0 + size]) - (d * w[k]))
        assert np.array_equal(u_split, u) and np.array_equal(loop, w_next)
