"""The closed-loop :class:`Problem`: the one input of every stage (simulation, fast path and
batch, verify, faults, soak, analysis, baselines, code generation, campaigns, the claims
study, bench).

A scenario file is one way to make a ``Problem`` (:func:`nnbs.scenarios.load_problem`,
:meth:`nnbs.scenarios.Scenario.problem`); such a problem remembers its scenario
(:class:`ScenarioOrigin`). Python is another way, with the same power: build the plant and
controller from :mod:`nnbs.symbolic` and give everything else or take the defaults.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import casadi as ca
import numpy as np

from nnbs.symbolic import Controller, StrictFeedbackPlant
from nnbs.symbolic.gains import bias_weight_index, parse_gain_key
from nnbs.symbolic.linearize import controller_G_hat

from nnbs.limits import run_limits_problem
from nnbs.names import c_name, c_name_problem, name_problem
from nnbs.options import ContinuousOptions
from nnbs.scenario_origin import ScenarioOrigin

__all__ = ["Problem", "ProblemError", "ScenarioOrigin", "ContinuousOptions"]


class ProblemError(ValueError):
    """An invalid :class:`Problem` field: ``Problem.<field> = <value>: <rule>``."""


def _fail(field_name: str, value: Any, rule: str) -> ProblemError:
    text = repr(value)
    return ProblemError(f"Problem.{field_name} = {text if len(text) <= 80 else text[:77] + '...'}: {rule}")


def _positive(name: str, value: Any) -> float:
    if not (isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
            and math.isfinite(value) and value > 0):
        raise _fail(name, value, "must be a finite number > 0")
    return float(value)


def _reference_function(reference: Any, plant: StrictFeedbackPlant, nr: int) -> ca.Function:
    """``reference`` as a Function ``(t, p) -> r (nr,)``: given as such, as a Function of ``t``
    alone, as a CasADi expression of the plant's ``t`` (and ``p``), or as numbers (constant)."""
    t, p = ca.SX.sym("t"), ca.SX.sym("p", plant.np)
    if isinstance(reference, ca.Function) and reference.name() == "reference" \
            and reference.name_in() == ["t", "p"] and reference.size_in(1) == (plant.np, 1) \
            and reference.size_out(0) == (nr, 1):
        return reference                      # already normalised (e.g. by dataclasses.replace)
    if isinstance(reference, ca.Function):
        if reference.n_in() not in (1, 2) or reference.n_out() != 1:
            raise _fail("reference", reference, "a Function must map t (s) -> r, or (t, p) -> r, "
                        "with p the plant's parameters")
        if reference.n_in() == 2 and reference.size_in(1) != (plant.np, 1):
            raise _fail("reference", reference, f"its second input must be the plant's {plant.np} "
                        f"parameters, not {reference.size_in(1)}")
        r = reference(t) if reference.n_in() == 1 else reference(t, p)
    elif isinstance(reference, (ca.SX, ca.MX, ca.DM, int, float, list, tuple, np.ndarray)) \
            and not isinstance(reference, bool):
        if isinstance(reference, ca.MX):
            raise _fail("reference", reference, "must be SX (the plant's symbols), not MX")
        try:
            expr = ca.SX(reference) if not isinstance(reference, (list, tuple, np.ndarray)) \
                else ca.vertcat(*[ca.SX(v) for v in np.ravel(np.asarray(reference, dtype=object))])
        except (NotImplementedError, TypeError, ValueError, RuntimeError):
            raise _fail("reference", reference, "must be numbers or CasADi SX expressions") from None
        r = ca.substitute(ca.substitute(expr, plant.t, t), plant.p, p)
        free = ca.symvar(r)
        if any(not (ca.depends_on(t, v) or ca.depends_on(p, v)) for v in free):
            raise _fail("reference", reference, "an expression may use only the plant's t and p")
    else:
        raise _fail("reference", reference, "must be a CasADi Function t -> r (or (t, p) -> r), "
                    "an SX expression of the plant's t and p, or numbers (not a Python callable)")
    r = ca.vec(r)
    if r.numel() != nr:
        raise _fail("reference", reference, f"must give {nr} values (one per chain), not {r.numel()}")
    return ca.Function("reference", [t, p], [r], ["t", "p"], ["r"])


@dataclass(frozen=True, eq=False)
class Problem:
    """A closed-loop problem: the plant (1) with its dead-zones, the controller (11), (17), (22),
    the references and the horizon; everything but ``plant``, ``controller``, ``reference`` and
    ``T`` has a default. Checked when made (:class:`ProblemError` names the field).

    Parameters
    ----------
    plant : nnbs.symbolic.StrictFeedbackPlant
        The plant: ``nx`` states, ``nu`` inputs (one per chain), its own units (the quadrotor's:
        m, rad, s, N, N m).
    controller : nnbs.symbolic.Controller
        Its controller (same ``nx``, ``nu``); gains in the plant's units.
    reference : casadi.Function, casadi.SX or numbers
        ``r(t)`` (nr,), one value per chain in that chain's output unit: a Function ``t -> r``
        or ``(t, p) -> r`` (``t`` in s), an SX expression of the plant's ``t`` and ``p``, or
        numbers (constant); stored as the Function ``(t, p) -> r``.
    T : float
        Horizon, s.
    Ts : float
        Sample time of the sampled-data loop, s (default 1 ms).
    name : str
        Names files and folders (no unit; :data:`nnbs.names.NAME_RULE`).
    parameters : mapping of str to float
        The value of every runtime parameter of the plant (its ``parameter_names``), each in its
        own unit (the quadrotor's mass in kg, inertias in kg m^2, ...); they enter the
        simulations as inputs, so changing them never recompiles.
    x0 : array_like
        Initial state (nx,), state units (m, m/s, rad, rad/s for the quadrotor); default 0.
    w0 : str, array_like or mapping
        Initial weights (nw,), each block in the unit of what it estimates (the RBF features
        ``Theta`` are unitless: ``V`` that of its step's F^, ``W`` that of its G^, the gain from
        the step's drive to its state's derivative): ``"floor"`` (default: every G^ on its
        floor, see :meth:`nnbs.symbolic.Controller.floor_weights`), ``"zero"``, an array (nw,) or
        a mapping ``{(chain name or index, step, "V"|"W"): values}`` (missing blocks 0).
    divergence_bound : float
        State units: any ``|x_i|`` above it ends a run as diverged (default 1e3).
    continuous : ContinuousOptions
        CVODES settings of the continuous-time loop (tolerances, output step in s).
    output_units, input_units : tuple of str
        One unit label per chain (nr,), e.g. ``("m", "rad", "rad", "rad")`` and
        ``("N", "N m", "N m", "N m")``; default ``""`` each.
    controller_name : str, optional
        Prefix of the generated C files and symbols (no unit; default: from ``name``,
        :data:`nnbs.names.C_NAME_RULE`).
    state_names : tuple of str, optional
        One label per state (nx,) (default: each chain's name with ``""``, ``"_dot"``,
        ``"_ddot"``, ``"_d3"``, ... for its states).
    state_scale, input_scale : array_like, optional
        Typical excursions (nx,) and (nu,), state and input units, that weigh the LQR baseline
        of the analysis (Bryson's rule); default: measured on the NN run itself.
    origin : ScenarioOrigin, optional
        The scenario it was made from (None for a problem built in Python).
    """

    plant: StrictFeedbackPlant
    controller: Controller
    reference: Any
    T: float
    Ts: float = 1e-3
    name: str = "problem"
    parameters: Mapping[str, float] = field(default_factory=dict)
    x0: Any = None
    w0: Any = "floor"
    divergence_bound: float = 1e3
    continuous: ContinuousOptions = field(default_factory=ContinuousOptions)
    output_units: tuple[str, ...] | None = None
    input_units: tuple[str, ...] | None = None
    controller_name: str | None = None
    state_names: tuple[str, ...] | None = None
    state_scale: Any = None
    input_scale: Any = None
    origin: ScenarioOrigin | None = None

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)      # noqa: E731 (frozen dataclass)
        if not isinstance(self.plant, StrictFeedbackPlant):
            raise _fail("plant", self.plant, "must be an nnbs.symbolic.StrictFeedbackPlant")
        if not isinstance(self.controller, Controller):
            raise _fail("controller", self.controller, "must be an nnbs.symbolic.Controller")
        c, plant = self.controller, self.plant
        if c.nx != plant.nx or c.nu != plant.nu:
            raise _fail("controller", self.controller, f"is for nx = {c.nx}, nu = {c.nu}; the plant "
                        f"has nx = {plant.nx}, nu = {plant.nu}")
        if name_problem(self.name):
            raise _fail("name", self.name, name_problem(self.name))
        if self.origin is not None and not isinstance(self.origin, ScenarioOrigin):
            raise _fail("origin", self.origin, "must be an nnbs.problem.ScenarioOrigin or None")
        set_("T", _positive("T", self.T))
        set_("Ts", _positive("Ts", self.Ts))
        if self.Ts > self.T:
            raise _fail("Ts", self.Ts, f"must be <= T = {self.T:g} s")
        set_("divergence_bound", _positive("divergence_bound", self.divergence_bound))
        if not isinstance(self.continuous, ContinuousOptions):
            raise _fail("continuous", self.continuous, "must be an nnbs.options.ContinuousOptions")
        self._check_run_limits()
        set_("parameters", self._checked_parameters(self.parameters))
        set_("reference", _reference_function(self.reference, plant, c.nr))
        set_("x0", self._vector("x0", self.x0, plant.nx, "state"))
        set_("w0", self._weights(self.w0))
        for key in ("output_units", "input_units"):
            units = getattr(self, key)
            units = ("",) * c.nr if units is None else tuple(units)
            if len(units) != c.nr or not all(isinstance(u, str) for u in units):
                raise _fail(key, getattr(self, key), f"must be {c.nr} strings (one per chain)")
            set_(key, units)
        cname = self.controller_name or c_name(self.name)
        if c_name_problem(cname):
            raise _fail("controller_name", cname, c_name_problem(cname))
        set_("controller_name", cname)
        names = self.state_names
        if names is None:
            suffix = lambda i: ("", "_dot", "_ddot")[i] if i < 3 else f"_d{i}"      # noqa: E731
            by_state = {s: ch.name + suffix(i) for ch in plant.chains for i, s in enumerate(ch.states)}
            names = tuple(by_state[k] for k in range(plant.nx))
        names = tuple(names)
        if len(names) != plant.nx or not all(isinstance(n, str) for n in names):
            raise _fail("state_names", self.state_names, f"must be {plant.nx} strings (one per state)")
        set_("state_names", names)
        for key, n in (("state_scale", plant.nx), ("input_scale", plant.nu)):
            value = getattr(self, key)
            if value is not None:
                value = self._vector(key, value, n, "typical excursions")
                if not np.all(value > 0):
                    raise _fail(key, getattr(self, key), f"must be {n} numbers > 0")
                set_(key, value)
        self._check_initial_floor()

    # -- checks ----------------------------------------------------------------------------
    def _check_run_limits(self) -> None:
        """Refuse a problem whose sampled or continuous run is above :mod:`nnbs.limits`."""
        c = self.controller
        broken = run_limits_problem(self.T, self.Ts, self.continuous, self.plant.nx, c.nr, c.nu,
                                    c.nsteps, c.layout.nw)
        if broken is None:
            return
        where, reason = broken
        if where == "T":
            raise ProblemError(f"Problem.T = {self.T:g}, Problem.Ts = {self.Ts:g}: {reason}; "
                               "split a longer run into segments (see nnbs.checks.soak)")
        raise _fail("continuous", self.continuous, reason)

    def _checked_parameters(self, values: Mapping[str, float]) -> dict[str, float]:
        names = self.plant.parameter_names
        if not isinstance(values, Mapping):
            raise _fail("parameters", values, "must be a mapping name -> value")
        missing = [n for n in names if n not in values]
        unknown = [n for n in values if n not in names]
        if missing or unknown:
            raise _fail("parameters", dict(values), f"must give exactly the plant's parameters "
                        f"{list(names)}" + (f"; missing {missing}" if missing else "")
                        + (f"; unknown {unknown}" if unknown else ""))
        out = {}
        for n in names:
            v = values[n]
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) \
                    or not math.isfinite(v):
                raise _fail(f"parameters[{n!r}]", v, "must be a finite number")
            out[n] = float(v)
        return out

    def _vector(self, name: str, value: Any, n: int, what: str) -> np.ndarray:
        if value is None:
            return np.zeros(n)
        try:
            arr = np.array(value, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise _fail(name, value, f"must be {n} numbers ({what})") from None
        if arr.size != n:
            raise _fail(name, value, f"must be {n} finite numbers ({what}), got {arr.size}")
        if not np.all(np.isfinite(arr)):
            bad = int(np.argmax(~np.isfinite(arr)))
            raise _fail(name, value, f"must be {n} finite numbers ({what}); entry {bad} is {arr[bad]}")
        arr.setflags(write=False)
        return arr

    def _weights(self, value: Any) -> np.ndarray:
        layout = self.controller.layout
        if isinstance(value, str):
            if value not in ("floor", "zero"):
                raise _fail("w0", value, "must be 'floor', 'zero', an array or a mapping "
                            "{(chain, step, 'V'|'W'): values}")
            w = self.controller.floor_weights() if value == "floor" else np.zeros(layout.nw)
        elif isinstance(value, Mapping):
            try:
                w = layout.pack(value)
            except (KeyError, ValueError, TypeError) as exc:
                raise _fail("w0", dict(value), str(exc).strip('"')) from None
        else:
            return self._vector("w0", value, layout.nw, "weights, see Controller.layout")
        return self._vector("w0", w, layout.nw, "weights")

    def _check_initial_floor(self) -> None:
        """(11) and (17) divide by G^ = max(W^T Theta, g_min): it must be > 0 at the start; the
        plant's terms and the references must be finite there (a NaN from the user's expressions
        would otherwise surface only as a run that fails at its first sample)."""
        bad = self.plant.nonfinite_terms(self.x0, 0.0, self.p)
        if bad:
            raise ProblemError(f"Problem.plant: {', '.join(bad)} {'is' if len(bad) == 1 else 'are'} NaN or "
                               "infinite at the start (x = x0, t = 0, the problem's parameters): check the "
                               "expression (casadi functions, not math ones; no division by a state that "
                               "starts at 0)")
        r0 = np.array(self.reference(0.0, self.p), dtype=float).reshape(-1)
        if not np.all(np.isfinite(r0)):
            raise ProblemError(f"Problem.reference: r(0) = {r0.tolist()} is not finite")
        G = controller_G_hat(self.controller, self.x0, r0, self.w0)
        steps = [(ch.name, i + 1) for ch in self.controller.chains for i in range(ch.order)]
        for (chain, step), g in zip(steps, G):
            if not g > 0:
                raise ProblemError(f"Problem.w0: G^ of {chain} step {step} is {g:g} at the start; "
                                   "G^(0) = max(W^T Theta, g_min) must be > 0, or (11)/(17) divide "
                                   "by zero at start-up: raise that step's g_min or its initial W "
                                   "(e.g. w0='floor' with a bias basis)")

    # -- derived ---------------------------------------------------------------------------
    @property
    def p(self) -> np.ndarray:
        """Parameter values (np,) in the plant's order."""
        return np.array([self.parameters[n] for n in self.plant.parameter_names], dtype=float)

    @property
    def bound_plant(self) -> StrictFeedbackPlant:
        """The plant with this problem's parameter values in place of its symbols (for analysis)."""
        return self.plant.bind(self.p)

    @property
    def channel_names(self) -> list[str]:
        """The chains' names, in order (one output and one input each)."""
        return [c.name for c in self.controller.chains]

    @property
    def samples(self) -> int:
        """Number of controller samples ``N = round(T / Ts)``."""
        return int(round(self.T / self.Ts))

    def with_parameters(self, values: Mapping[str, float]) -> Problem:
        """A copy with some parameter values changed (same symbols: a compiled horizon of this
        problem runs it without recompiling; the origin is kept, see :class:`ScenarioOrigin`).

        Parameters
        ----------
        values : mapping of str to float
            Parameter name -> value (names of ``parameters``).

        Returns
        -------
        Problem
        """
        unknown = [n for n in values if n not in self.parameters]
        if unknown:
            raise _fail("parameters", dict(values), f"unknown {unknown}; the plant's parameters "
                        f"are {list(self.parameters)}")
        return replace(self, parameters={**self.parameters, **values})

    def with_gains(self, values: Mapping[str, float]) -> Problem:
        """A copy with some controller gains or initial bias weights changed: the same controller
        structure (:meth:`nnbs.symbolic.Controller.with_gains`), so a compiled horizon of this
        problem runs it without recompiling (its gains are inputs of the loop); the origin is
        kept (:func:`nnbs.scenarios.origin.scenario_of` writes the gains in).

        Parameters
        ----------
        values : mapping of str to float
            ``channel.<c>.K[i]``, ``g_min[i]``, ``beta[i]``, ``xi[i]``, ``eta[i]`` (step ``i``
            from 0; K > 0 in 1/s, the others >= 0) and ``channel.<c>.w0_bias[i]`` /
            ``v0_bias[i]`` (the initial bias weight of ``W`` / ``V`` of step i, with a bias
            basis); every other weight of ``w0`` is kept.

        Returns
        -------
        Problem
            Raises :class:`ProblemError` naming the key.
        """
        gains, w0 = self._gain_values(values)
        return replace(self, controller=self.controller.with_gains(gains) if gains else self.controller, w0=w0)

    def gain_inputs(self, values: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
        """What :meth:`with_gains` changes, as the compiled loop reads it, without building the
        copy (no controller is made: for many candidates on one compiled loop).

        Parameters
        ----------
        values : mapping of str to float
            As :meth:`with_gains`.

        Returns
        -------
        gains : ndarray (len(controller.gain_names),)
            The copy's gain vector (:attr:`nnbs.symbolic.Controller.gains` of its controller).
        w0 : ndarray (nw,)
            Its initial weights.
        """
        gains, w0 = self._gain_values(values)
        return self.controller.gain_vector(gains), w0

    def _gain_values(self, values: Mapping[str, float]) -> tuple[dict[str, float], np.ndarray]:
        """``values`` split into the gains (checked) and ``w0`` with the bias weights set."""
        gains, w0 = {}, np.array(self.w0)
        try:
            for key, value in values.items():
                index = None if parse_gain_key(key) else bias_weight_index(
                    self.controller.chains, self.controller.layout, key)
                if index is not None:
                    if not math.isfinite(float(value)):
                        raise ValueError(f"{key} = {value!r}: must be finite")
                    w0[index] = float(value)
                elif parse_gain_key(key):
                    gains[key] = float(value)
                else:
                    raise ValueError(f"{key!r} names no gain (channel.<c>.K[i], g_min, beta, xi, eta) "
                                     "and no initial bias weight (channel.<c>.w0_bias[i], v0_bias[i])")
            self.controller.gain_vector(gains)
        except (TypeError, ValueError) as exc:
            raise _fail("gains", dict(values), str(exc)) from None
        return gains, w0
