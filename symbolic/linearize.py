"""Exact Jacobians (``casadi.jacobian``) of the plant (1) and the controller (11), (17), (22)
about an operating point (the linear models built from them: :mod:`nnbs.analysis.linear`).

Conventions (one place):

* Operating point: state ``x``, reference ``r``, weights ``w`` and the plant's **trim command**
  ``u`` (what the actuator must be sent to hold ``x``; quadrotor hover ``x = 0``:
  ``Uz1 = m g``, i.e. ``u1 = m g / s_r1 + h_r``, ``u2..u4 = 0``), see :func:`trim_command`.
  Disturbances ``delta(t)`` are additive in ``t`` only, so they do not enter any Jacobian. The
  point is an operating point, not an equilibrium of the closed loop: the leakage moves the
  weights (``w' = -beta eta w`` at ``z = 0``) and the controller's own command may differ from
  the trim (paper: ``u1 = m g / s_r1``, ``h_r`` short; paper-literal: ``u = 0``).
* Dead-zone (1b) at the trim command, per channel (``deadzone=``):
  ``"exact"``: the Jacobian of the ``if_else``, i.e. the local slope (``s_r`` above ``h_r``,
  ``s_l`` below ``-h_l``, 0 in the band; at a breakpoint the branch the condition selects,
  ``u >= h_r`` -> ``s_r``); ``"mean"`` (default): the exact slope on a branch, and in the band
  ``(s_r + s_l) / 2``, the large-amplitude limit of the dead-zone's describing function (the gain
  an oscillation through the band sees); ``"steepest"``: in the band ``max(s_r, s_l)`` (worst case).
  At quadrotor hover the thrust command sits on the right branch (slope ``s_r1``); the three torque
  commands sit in the band (exact slope 0: those loops are open to first order).
* Floor ``G^ = max(W^T Theta, g_min)`` of (11), (17): CasADi differentiates ``fmax`` at a tie as
  the average (1/2 each side), which is neither one-sided derivative. :func:`controller_jacobians`
  therefore takes the one-sided Jacobian: a step with ``|W^T Theta - g_min| <= FLOOR_TIE`` is
  evaluated with its ``W`` moved by ``FLOOR_NUDGE`` along ``-Theta`` (``side="floor"``: floor active,
  ``dG^ = 0``) or ``+Theta`` (``side="raw"``). The paper scenario's initial weights are exactly
  on the floor (``W_bias = g_min``).
* Sampled data (README, Deviations): ``u_k`` is computed from ``x(t_k)`` and held, so the discrete loop is the
  ZOH plant ``x+ = Ad x + Bd du`` with the static controller ``du = Kx dx + Kr dr (+ Kw dw)`` and
  the weights' Euler step ``w+ = w + Ts w_dot`` (adaptive), not c2d of the closed continuous loop.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .controller import Controller
from .plant import StrictFeedbackPlant

__all__ = ["DEADZONE_SLOPES", "FLOOR_TIE", "FLOOR_NUDGE", "OperatingPoint", "trim_command",
           "deadzone_slopes", "plant_jacobians", "controller_G_hat", "controller_jacobians", "floor_gaps"]

#: Choices of ``deadzone=`` (see the module docstring).
DEADZONE_SLOPES = ("exact", "mean", "steepest")
#: ``|W^T Theta - g_min|`` below this counts as a tie at the G^ floor.
FLOOR_TIE = 1e-9
#: Distance (in ``W^T Theta`` units) a tied step is moved to one side of the floor.
FLOOR_NUDGE = 1e-7


@dataclass(frozen=True)
class OperatingPoint:
    """Operating point of the loop.

    Parameters
    ----------
    x : ndarray (nx,)
        State.
    r : ndarray (nr,)
        References.
    w : ndarray (nw,)
        Weights.
    u : ndarray (nu,)
        Trim command (before the dead-zone, input units).
    t : float
        Time, s.
    """

    x: np.ndarray
    r: np.ndarray
    w: np.ndarray
    u: np.ndarray
    t: float = 0.0

    def with_weights(self, w) -> "OperatingPoint":
        """The same point with weights ``w`` (nw,).

        Parameters
        ----------
        w : array_like (nw,)

        Returns
        -------
        OperatingPoint
        """
        return OperatingPoint(self.x, self.r, np.asarray(w, dtype=float).reshape(-1), self.u, self.t)


def _dm(f) -> np.ndarray:
    return np.array(ca.DM(f), dtype=float)


def _numeric(plant: StrictFeedbackPlant) -> StrictFeedbackPlant:
    """``plant`` if it has no runtime parameters left (see :meth:`StrictFeedbackPlant.bind`)."""
    if plant.np:
        raise ValueError(f"linearisation needs numbers: bind the plant's {plant.np} runtime "
                         "parameters first (StrictFeedbackPlant.bind, Problem.bound_plant)")
    return plant


def trim_command(plant: StrictFeedbackPlant, x) -> np.ndarray:
    """Command ``u`` (nu,) holding the last equation of every chain at rest at ``x``, without
    disturbances: ``Uz_j = -f_{j,n}(x) / g_{j,n}(x)``, inverted through the dead-zone
    (``Uz / s_r + h_r`` if positive, ``Uz / s_l - h_l`` if negative, 0 if zero, i.e. in the band).
    The other equations of the chains must already be at rest at ``x`` (true at hover).

    Parameters
    ----------
    plant : StrictFeedbackPlant
        Without runtime parameters (bound).
    x : array_like (nx,)

    Returns
    -------
    ndarray (nu,)
        Input units.
    """
    x = np.asarray(x, dtype=float)
    _numeric(plant)
    fn = ca.Function("fg", [plant.x], [ca.vertcat(*[c.f[-1] for c in plant.chains]),
                                       ca.vertcat(*[c.g[-1] for c in plant.chains])])
    f, g = (_dm(v).reshape(-1) for v in fn(x))
    uz = -f / g
    u = np.zeros(plant.nu)
    for j, (chain, v) in enumerate(zip(plant.chains, uz)):
        dz = chain.deadzone
        u[j] = v / dz.s_r + dz.h_r if v > 0 else (v / dz.s_l - dz.h_l if v < 0 else 0.0)
    return u


def deadzone_slopes(plant: StrictFeedbackPlant, u, deadzone: str = "mean") -> np.ndarray:
    """Dead-zone slope per channel at a command (see the module docstring).

    Parameters
    ----------
    plant : StrictFeedbackPlant
        Without runtime parameters.
    u : array_like (nu,)
        Command, input units.
    deadzone : str
        One of :data:`DEADZONE_SLOPES`.

    Returns
    -------
    ndarray (nu,)
        Output per input unit.
    """
    if deadzone not in DEADZONE_SLOPES:
        raise ValueError(f"deadzone = {deadzone!r}: must be one of {DEADZONE_SLOPES}")
    u = np.asarray(u, dtype=float).reshape(-1)
    usym = ca.SX.sym("u", plant.nu)
    jac = ca.Function("dUz", [usym], [ca.jacobian(plant.deadzones(usym, _numeric(plant).p), usym)])
    slopes = np.diag(_dm(jac(u))).copy()
    for j, chain in enumerate(plant.chains):
        dz = chain.deadzone
        if deadzone != "exact" and -dz.h_l < u[j] < dz.h_r:
            slopes[j] = 0.5 * (dz.s_r + dz.s_l) if deadzone == "mean" else max(dz.s_r, dz.s_l)
    return slopes


def plant_jacobians(plant: StrictFeedbackPlant, point: OperatingPoint,
                    deadzone: str | None = "mean") -> tuple[np.ndarray, np.ndarray]:
    """``A = d xdot / dx`` (nx, nx) at ``(x, Uz(u))`` and ``B = d xdot / d uz * diag(slopes)``
    (nx, nu), from ``dynamics_uz`` (eq. (1)) and :func:`deadzone_slopes` at the trim command.

    Parameters
    ----------
    plant : StrictFeedbackPlant
        Without runtime parameters.
    point : OperatingPoint
    deadzone : str or None
        One of :data:`DEADZONE_SLOPES`; None gives ``B = d xdot / d uz`` (input after the
        dead-zone).

    Returns
    -------
    A : ndarray (nx, nx)
    B : ndarray (nx, nu)
    """
    x, uz = plant.x, ca.SX.sym("uz", plant.nu)
    xdot = plant.dynamics_uz(x, uz, plant.t, _numeric(plant).p)
    jac = ca.Function("plant_jac", [x, uz, plant.t], [ca.jacobian(xdot, x), ca.jacobian(xdot, uz)])
    uz0 = _dm(plant.deadzones(point.u, ca.DM(0, 1))).reshape(-1)
    A, Buz = (_dm(m) for m in jac(point.x, uz0, point.t))
    if deadzone is None:
        return A, Buz
    return A, Buz * deadzone_slopes(plant, point.u, deadzone)[None, :]


def _bases_at(controller: Controller, point: OperatingPoint) -> list[np.ndarray]:
    """``Theta`` of every step (chains in order, steps 1..n) at ``point``, read off the
    controller as ``dF^/dV`` (F^ = V^T Theta is linear in V, eq. (19))."""
    jac = _dm(_gain_function(controller)(point.x, point.r, point.w, controller.gains)[9])
    return [jac[k, controller.layout.block(j, i + 1, "V").slice]
            for k, (j, i) in enumerate(_steps(controller))]


def _steps(controller: Controller) -> list[tuple[int, int]]:
    """``(chain, step)`` pairs, 0-based, in the order of z, F_hat, G_hat."""
    return [(j, i) for j, c in enumerate(controller.chains) for i in range(c.order)]


def _symbols(controller: Controller):
    return (ca.SX.sym("x", controller.nx), ca.SX.sym("r", controller.nr),
            ca.SX.sym("w", controller.layout.nw))


def floor_gaps(controller: Controller, point: OperatingPoint) -> np.ndarray:
    """``W^T Theta - g_min`` per step at ``point``: < 0 below the floor (floor active), > 0
    above it, ~0 at the kink.

    Parameters
    ----------
    controller : Controller
    point : OperatingPoint

    Returns
    -------
    ndarray (nsteps,)
    """
    return _gaps(controller, point.w, _bases_at(controller, point))


def _gaps(controller: Controller, w: np.ndarray, thetas: list[np.ndarray]) -> np.ndarray:
    """``W^T Theta - g_min`` per step of the weights ``w`` (nw,) and the bases ``thetas``
    (:func:`_bases_at`)."""
    return np.array([float(w[controller.layout.block(j, i + 1, "W").slice] @ th) - controller.chains[j].g_min[i]
                     for (j, i), th in zip(_steps(controller), thetas)])


def _one_sided_weights(controller: Controller, point: OperatingPoint, side: str, thetas: list[np.ndarray],
                       gaps: np.ndarray) -> np.ndarray:
    """``point.w`` with every step tied at its G^ floor (``gaps``, bases ``thetas`` at the
    point) moved to ``side`` ("floor" or "raw")."""
    w = np.array(point.w, dtype=float)
    for (j, i), theta, gap in zip(_steps(controller), thetas, gaps):
        if abs(gap) <= FLOOR_TIE and theta @ theta > 0:
            sign = -1.0 if side == "floor" else 1.0
            w[controller.layout.block(j, i + 1, "W").slice] += sign * FLOOR_NUDGE * theta / (theta @ theta)
    return w


#: Functions of the last few controller structures with the gains as inputs (:func:`_gain_function`).
_GAIN_FUNCTIONS: dict[tuple, ca.Function] = {}
#: Functions kept in :data:`_GAIN_FUNCTIONS` (a structure's Jacobians and its G^ are two).
GAIN_FUNCTIONS_KEPT = 8


def _gain_function(controller: Controller, jacobians: bool = True) -> ca.Function:
    """A Function of ``controller``'s structure with the gains as an input
    (:meth:`Controller.gain_laws`), made once for all the gains a study tries and then evaluated,
    so that a copy with other gains is checked without building its own laws
    (:attr:`Controller.control`). With ``jacobians``: ``(x, r, w, g) -> (u, w_dot, G_hat, du/dx,
    du/dr, du/dw, dw_dot/dx, dw_dot/dr, dw_dot/dw, dF_hat/dw)`` (about 30 ms to make for the
    quadrotor, 0.2 ms to evaluate); without: ``(x, r, w, g) -> G_hat``."""
    key = (controller.structure, jacobians)
    fn = _GAIN_FUNCTIONS.get(key)
    if fn is None:
        x, r, w = _symbols(controller)
        g = ca.SX.sym("g", len(controller.gain_names))
        laws = controller.gain_laws(x, r, w, g)
        u, w_dot, G_hat, F_hat = (ca.vertcat(*laws[k]) for k in ("u", "w_dot", "G_hat", "F_hat"))
        outs = [G_hat]
        if jacobians:
            outs = [u, w_dot, G_hat] + [ca.jacobian(e, v) for e in (u, w_dot) for v in (x, r, w)]
            outs.append(ca.jacobian(F_hat, w))
        fn = ca.Function("controller_jac" if jacobians else "controller_G_hat", [x, r, w, g], outs)
        if len(_GAIN_FUNCTIONS) >= GAIN_FUNCTIONS_KEPT:
            _GAIN_FUNCTIONS.pop(next(iter(_GAIN_FUNCTIONS)))
        _GAIN_FUNCTIONS[key] = fn
    return fn


def controller_G_hat(controller: Controller, x: np.ndarray, r: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``G^ = max(W^T Theta, g_min)`` of every step at one point, with the controller's gains:
    the ``G_hat`` output of :attr:`Controller.control`, bit for bit, from the Function of its
    structure with the gains as an input (a copy with other gains builds nothing).

    Parameters
    ----------
    controller : Controller
    x, r, w : ndarray
        State (nx,), references (nr,), weights (nw,).

    Returns
    -------
    ndarray (nsteps,)
        Chains in order, steps 1..n.
    """
    return _dm(_gain_function(controller, jacobians=False)(x, r, w, controller.gains)).reshape(-1)   # one output


def controller_jacobians(controller: Controller, point: OperatingPoint,
                         side: str = "floor") -> dict[str, np.ndarray]:
    """One-sided Jacobians at ``point`` of ``u`` (17) and ``w_dot`` (22) with respect to ``x``,
    ``r``, ``w``: keys ``Kx`` (nu, nx), ``Kr`` (nu, nr), ``Kw`` (nu, nw), ``Wx`` (nw, nx),
    ``Wr`` (nw, nr), ``Ww`` (nw, nw); also ``u`` (nu,), ``w_dot`` (nw,) and ``G_hat`` (nsteps,),
    ``floor_gap`` (nsteps,) (:func:`floor_gaps`) at the point.

    Parameters
    ----------
    controller : Controller
    point : OperatingPoint
    side : str
        "floor" or "raw": the side of the G^ floor a tied step is taken on (see the module
        docstring).

    Returns
    -------
    dict of str to ndarray
        Raises ``ValueError`` for a controller with the finite-time option (``sig(z)^gamma``
        has an infinite slope at ``z = 0``: there is no linearisation).
    """
    if any(c.finite_time is not None and any(c.finite_time.k) for c in controller.chains):
        raise ValueError("controller_jacobians: the finite-time term k sig(z)^gamma has an infinite "
                         "slope at z = 0, so the loop has no linearisation; analyse the design "
                         "without finite_time")
    if side not in ("floor", "raw"):
        raise ValueError(f"side = {side!r}: must be 'floor' or 'raw'")
    thetas = _bases_at(controller, point)
    gaps = _gaps(controller, point.w, thetas)
    w_eval = _one_sided_weights(controller, point, side, thetas, gaps)
    vals = [_dm(v) for v in _gain_function(controller)(point.x, point.r, w_eval, controller.gains)]
    keys = ["Kx", "Kr", "Kw", "Wx", "Wr", "Ww"]
    out = dict(zip(keys, vals[3:9]))
    out["u"], out["w_dot"], out["G_hat"] = (v.reshape(-1) for v in vals[:3])
    out["floor_gap"] = gaps
    return out
