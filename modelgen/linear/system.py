"""One labelled linear system, the plant a model linearises to, and the one function that closes a loop around it."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import ParameterError
from ..validation import check_shape
from .controllers import LinearController

__all__ = ["LinearSystem", "linear_plant", "closed_loop", "output_jacobians", "frequency_response",
           "check_frequencies"]


def _frozen(name, value, shape):
    arr = np.array(check_shape(name, value, shape), dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class LinearSystem:
    """``x' = A x + B v``, ``y = C x + D v`` with the names of its states, inputs and outputs.

    The form of a plant (its inputs the control inputs, then the
    disturbance inputs) and of a closed loop (its inputs the disturbances
    only). Arrays are read-only copies.

    Attributes
    ----------
    A, B, C, D : ndarray
    state_names, input_names, output_names : tuple of str
    control_inputs : tuple of str
        The inputs a controller drives (the leading ones; empty for a closed loop).
    road_states : tuple of int
        For each disturbance input that is a road height rate, the index of
        the state that integrates it (the road height under that tyre).
    wheelbase : float or None
        ``a + b`` in m, for input phases derived from a speed (eq 3.46).
    name : str
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple
    input_names: tuple
    output_names: tuple
    control_inputs: tuple = ()
    road_states: tuple = ()
    wheelbase: float | None = None
    name: str = ""

    def __post_init__(self):
        n = check_shape("A", self.A, (None, None)).shape[0]
        object.__setattr__(self, "A", _frozen("A", self.A, (n, n)))
        object.__setattr__(self, "B", _frozen("B", self.B, (n, None)))
        object.__setattr__(self, "C", _frozen("C", self.C, (None, n)))
        object.__setattr__(self, "D", _frozen("D", self.D, (self.C.shape[0], self.B.shape[1])))
        for attr, size in (("state_names", n), ("input_names", self.B.shape[1]),
                           ("output_names", self.C.shape[0])):
            names = tuple(getattr(self, attr))
            if len(names) != size:
                raise ParameterError(f"`{attr}` has {len(names)} names for {size}")
            object.__setattr__(self, attr, names)
        unknown = [u for u in self.control_inputs if u not in self.input_names]
        if unknown or tuple(self.input_names[:len(self.control_inputs)]) != tuple(self.control_inputs):
            raise ParameterError(f"`control_inputs` must be the leading inputs (got {self.control_inputs!r})")
        object.__setattr__(self, "control_inputs", tuple(self.control_inputs))
        road = tuple(int(i) for i in self.road_states)
        n_w = self.B.shape[1] - len(self.control_inputs)
        if road and (len(road) != n_w or not all(-1 <= i < n for i in road)):
            raise ParameterError(f"`road_states` must give each of the {n_w} disturbance inputs the index of the "
                                 f"state that integrates it, or -1 (got {road})")
        object.__setattr__(self, "road_states", road)

    n_states = property(lambda self: self.A.shape[0])
    n_inputs = property(lambda self: self.B.shape[1])
    n_outputs = property(lambda self: self.C.shape[0])

    @property
    def disturbance_inputs(self) -> tuple:
        return self.input_names[len(self.control_inputs):]

    def output_index(self, name: str) -> int:
        if name not in self.output_names:
            raise ParameterError(f"no output named {name!r}: outputs are {', '.join(self.output_names)}")
        return self.output_names.index(name)

    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)

    def response(self, frequencies) -> np.ndarray:
        """``H(j 2 pi f)`` for ``frequencies`` in Hz, shape ``(outputs, inputs, frequencies)`` (eq 3.38)."""
        return frequency_response(self.A, self.B, self.C, self.D, frequencies)

    def height_response(self, frequencies) -> np.ndarray:
        """``H'(jw) = jw H(jw)`` from road heights (eq 3.51), shape ``(outputs, inputs, frequencies)``, Hz.

        Eq 3.51 defines the magnitude, ``|H'| = w |H|``; the factor ``j`` is the
        quarter-period lead of the rate over the height (eq 3.48), kept so
        that ``H'`` is the complex response to the road height itself.

        Raises
        ------
        ParameterError
            If the system's disturbance inputs are not road rates (a road-height state integrating each): its
            inputs are then what they are, heights or forces, and :meth:`response` is their response.
        """
        f = check_frequencies(frequencies)
        if not self.rates_integrated:
            raise ParameterError(f"height_response: the disturbance inputs of {self.name or 'the system'!r} "
                                 f"({', '.join(self.disturbance_inputs) or 'none'}) are not road rates that a "
                                 f"road-height state integrates, so jw H is no response to a height; response() "
                                 f"is the response to the inputs as they are")
        return self.response(f) * (2j * np.pi * f)

    @property
    def rates_integrated(self) -> bool:
        """Whether every disturbance input is a road rate that a road-height state integrates (what a road gives, and
        what :meth:`height_response` and :meth:`height_input_form` take)."""
        return bool(self.disturbance_inputs) and bool(self.road_states) and all(i >= 0 for i in self.road_states)

    def height_input_form(self) -> "LinearSystem":
        """The same system with the road heights as inputs: the road-height states removed, their columns the input matrix.

        ``H_height(jw) = jw H(jw)`` exactly, for ``w > 0``; the input names
        are those of the removed states.

        Raises
        ------
        ParameterError
            If the road-height states are not pure integrators of the road rates.
        """
        road = list(self.road_states)
        if not self.rates_integrated or self.control_inputs:
            raise ParameterError("the height-input form needs a closed loop whose every input is a road rate")
        if np.any(self.A[road]) or np.any(self.D):
            raise ParameterError("the road-height states must be pure integrators of the road rates")
        keep = [i for i in range(self.n_states) if i not in road]
        return LinearSystem(self.A[np.ix_(keep, keep)], self.A[np.ix_(keep, road)], self.C[:, keep],
                            self.C[:, road], tuple(self.state_names[i] for i in keep),
                            tuple(self.state_names[i] for i in road), self.output_names,
                            wheelbase=self.wheelbase, name=self.name)


def check_frequencies(frequencies, name: str = "frequencies") -> np.ndarray:
    """Return ``frequencies`` (Hz) as a 1-D float array, or raise :class:`ParameterError`.

    The grid must be non-empty, finite, positive and strictly increasing.
    """
    try:
        f = np.asarray(frequencies, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be an array of frequencies in Hz") from None
    if f.ndim != 1:
        raise ParameterError(f"`{name}` must be 1-dimensional (got shape {f.shape})")
    if f.size == 0:
        raise ParameterError(f"`{name}` is empty: give at least one frequency in Hz")
    if not np.all(np.isfinite(f)):
        raise ParameterError(f"all entries of `{name}` must be finite")
    if np.any(f <= 0):
        raise ParameterError(f"all entries of `{name}` must be positive (got minimum {f.min()!r} Hz)")
    if f.size > 1 and np.any(np.diff(f) <= 0):
        k = int(np.argmax(np.diff(f) <= 0))
        raise ParameterError(f"`{name}` must be strictly increasing (entry {k + 1} = {f[k + 1]!r} Hz "
                             f"follows {f[k]!r} Hz)")
    return f


def frequency_response(A, B, C, D, frequencies) -> np.ndarray:
    """``C (j 2 pi f I - A)^-1 B + D`` for every frequency (Hz) at once (eq 3.38 with outputs).

    Returns
    -------
    ndarray, complex, shape (outputs, inputs, frequencies)
        The layout of python-control's ``frequency_response``.

    Notes
    -----
    Eq 3.38 prints ``[jw I - (A - B1 K_r)] B2`` without the inverse. The
    linear systems for all frequencies are solved in one batched LAPACK call.
    """
    A = check_shape("A", A, (None, None))
    n = A.shape[0]
    A = check_shape("A", A, (n, n))
    B = check_shape("B", B, (n, None))
    C = check_shape("C", C, (None, n))
    D = check_shape("D", D, (C.shape[0], B.shape[1]))
    f = check_frequencies(frequencies)
    s = 2j * np.pi * f
    if n == 0:
        return np.broadcast_to(D[:, :, None], D.shape + (f.size,)).astype(complex)
    M = s[:, None, None] * np.eye(n) - A                      # (nf, n, n)
    X = np.linalg.solve(M, np.broadcast_to(B, (f.size,) + B.shape))   # (nf, n, m)
    H = C @ X + D                                              # (nf, p, m)
    return np.moveaxis(H, 0, -1)


@lru_cache(maxsize=None)
def _output_symbols(model):
    import sympy as sp

    names = tuple(model.outputs)
    if not names:
        return names, None
    exprs = sp.Matrix([model.outputs[k] for k in names])
    rest = model.operating_point()
    mats = []
    for label, wrt in (("Hx", model.states), ("Hu", model.inputs), ("Hw", model.road_inputs)):
        jac = exprs.jacobian(list(wrt)).xreplace(rest) if wrt else sp.zeros(len(names), 0)
        mats.append(model.labelled(label, jac, names, map(str, wrt)))
    return names, mats


def output_jacobians(model, params=None):
    """``(names, Hx, Hu, Hw)``: the model's named outputs linearised about its operating point.

    ``y = Hx x + Hu u + Hw w`` to first order (the outputs of
    :class:`~modelgen.symbolic.vehicle7dof.Vehicle7DOF` use the exact
    kinematics; this is the part the linear equations of motion are
    consistent with). The one output linearisation of modelgen: the linear
    simulation, the frequency responses and the closed loop all use it.
    """
    names, mats = _output_symbols(model)
    nx, nu, nw = len(model.states), len(model.inputs), len(model.road_inputs)
    if mats is None:
        return names, np.zeros((0, nx)), np.zeros((0, nu)), np.zeros((0, nw))
    return (names,) + tuple(m.numeric(params) for m in mats)


def _road_states(A, B, input_names, n_control):
    """Index of the state each disturbance input integrates (a pure integrator), or () if any is not."""
    out = []
    for k, name in enumerate(input_names[n_control:]):
        e = np.zeros(B.shape[1])
        e[n_control + k] = 1.0
        rows = [i for i in range(A.shape[0]) if not np.any(A[i]) and np.array_equal(B[i], e)]
        if len(rows) != 1:
            return ()
        out.append(rows[0])
    return tuple(out)


def linear_plant(model, params=None, *, matrices=None, name=None) -> LinearSystem:
    """The linearisation of ``model`` at ``params`` as a plant: inputs ``(u, w)``, outputs the model's named outputs.

    Parameters
    ----------
    model : Model
        A tracking model (``model.tracking``, eq 3.8) or any model (its
        :meth:`~modelgen.symbolic.model.Model.linearise`).
    params : ParameterSet, optional
        Catalogue defaults when omitted.
    matrices : (A, B1, B2), optional
        Numeric matrices to use instead of evaluating the linearisation
        (a design that already holds them).
    """
    params = params if params is not None else model.catalogue.defaults()
    if matrices is None:
        mats = model.tracking if hasattr(model, "tracking") else (lambda l: (l.A, l.B1, l.B2))(model.linearise())
        matrices = tuple(m.numeric(params) for m in mats)
    A, B1, B2 = matrices
    names, Hx, Hu, Hw = output_jacobians(model, params)
    B = np.hstack([B1, B2])
    inputs = tuple(model.input_names) + tuple(model.road_input_names)
    catalogue = getattr(params, "catalogue", ())
    wheelbase = float(params["a"] + params["b"]) if {"a", "b"} <= set(catalogue) else None
    return LinearSystem(A, B, Hx, np.hstack([Hu, Hw]), model.state_names, inputs, names,
                        control_inputs=tuple(model.input_names),
                        road_states=_road_states(A, B, inputs, len(model.input_names)),
                        wheelbase=wheelbase, name=name or model.name)


def _plant_and_controller(plant, controller, params):
    if isinstance(plant, LinearSystem):
        return plant, controller
    if hasattr(plant, "plant") and hasattr(plant, "controller"):
        # a configuration that brings its own plant and controller (a vehicle of the study)
        if controller is not None:
            raise ParameterError(f"{plant.plant.name} carries its own controller: do not pass `controller` too")
        if params is not None:
            raise ParameterError(f"{plant.plant.name} carries its own parameters: do not pass `params` too")
        return plant.plant, plant.controller
    if hasattr(plant, "rhs") and hasattr(plant, "catalogue"):
        return linear_plant(plant, params), controller
    raise ParameterError(f"`plant` must be a LinearSystem, a Model or a vehicle with its own controller "
                         f"(got {type(plant).__name__})")


def closed_loop(plant, controller: LinearController | None = None, *, outputs=None, params=None) -> LinearSystem:
    """Connect ``plant`` and ``controller`` into the closed loop ``s' = F s + G w``, ``s = (x, xc)``: the one place a loop is closed.

    ``y = M x``, ``xc' = Ac xc + Bc y``, ``u = -(Cc xc + Dc y)`` on the plant
    ``x' = A x + B1 u + B2 w``: ``F = [[A - B1 Dc M, -B1 Cc], [Bc M, Ac]]``,
    ``G = [B2; 0]`` (eq 3.52 for ``M = D``, ``Dc = K_r``). Actuators between
    the controller and the plant are part of the controller
    (:func:`modelgen.linear.actuators.with_actuator`).

    Parameters
    ----------
    plant : LinearSystem, Model, or a vehicle with ``plant`` and ``controller``
        A Model is linearised at ``params`` (:func:`linear_plant`).
    controller : LinearController, optional
        ``None``: the passive plant (``u = 0``).
    outputs : sequence of str, optional
        Each one of: a plant or controller state; a named plant output
        (``"F_a"``, ``"defl_a"``); a control input (``"F_1"``); or the time
        derivative of a state, its name followed by ``d`` where that is not a
        name itself (``"zdd"``: body acceleration). Default: the plant's
        outputs and the control inputs.
    params : ParameterSet, optional
        For a Model.

    Raises
    ------
    ParameterError, ShapeError
        For an unknown output (the message lists the known ones) or a
        controller that does not fit the plant.
    """
    plant, ctrl = _plant_and_controller(plant, controller, params)
    n, nu = plant.n_states, len(plant.control_inputs)
    B1, B2 = plant.B[:, :nu], plant.B[:, nu:]
    Hx, Hu, Hw = plant.C, plant.D[:, :nu], plant.D[:, nu:]
    if ctrl is None:
        ctrl = LinearController(M=np.zeros((0, n)), Dc=np.zeros((nu, 0)))
    if not isinstance(ctrl, LinearController):
        raise ParameterError(f"`controller` must be a LinearController or None (got {type(ctrl).__name__})")
    check_shape("controller.M", ctrl.M, (None, n))
    check_shape("controller.Dc", ctrl.Dc, (nu, None))
    c, nc = ctrl, ctrl.n_states
    Ku = np.hstack([-c.Dc @ c.M, -c.Cc])            # u = Ku s
    F = np.vstack([np.hstack([plant.A, np.zeros((n, nc))]) + B1 @ Ku, np.hstack([c.Bc @ c.M, c.Ac])])
    G = np.vstack([B2, np.zeros((nc, B2.shape[1]))])
    snames = tuple(plant.state_names) + tuple(c.state_names)
    onames, unames = plant.output_names, plant.control_inputs
    if outputs is None:
        outputs = tuple(onames) + tuple(u for u in unames if u not in onames)
    elif isinstance(outputs, str):
        outputs = (outputs,)
    outputs = tuple(outputs)
    C = np.zeros((len(outputs), n + nc))
    D = np.zeros((len(outputs), B2.shape[1]))
    for r, out in enumerate(outputs):
        if out in snames:
            C[r, snames.index(out)] = 1.0
        elif out in onames:
            i = onames.index(out)
            C[r, :n] = Hx[i]
            C[r] += Hu[i] @ Ku
            D[r] = Hw[i]
        elif out in unames:
            C[r] = Ku[unames.index(out)]
        elif out.endswith("d") and out[:-1] in snames:
            i = snames.index(out[:-1])
            C[r], D[r] = F[i], G[i]
        else:
            known = list(snames) + list(onames) + list(unames) + [s + "d" for s in plant.state_names
                                                                  if s + "d" not in snames]
            raise ParameterError(f"unknown output {out!r}: outputs are {', '.join(known)}")
    return LinearSystem(F, G, C, D, snames, plant.disturbance_inputs, outputs, road_states=plant.road_states,
                        wheelbase=plant.wheelbase, name=plant.name)
