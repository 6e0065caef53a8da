"""The contract every integration method keeps, and the fixed-step and adaptive loops of the generated C and of numpy."""

from __future__ import annotations

from ..codegen.constants import METHOD_CODES
from ..errors import ParameterError
from ..validation import finite_float, positive_int
from .problem import MAX_STEPS

__all__ = ["Method", "FixedStep", "AdaptiveKuttaMerson", "positive_option", "integer_option"]


def positive_option(name, value):
    return finite_float(name, value, positive=True)


def integer_option(name, value):
    return positive_int(name, value)


def _optional_positive(name, value):
    return None if value is None else finite_float(name, value, positive=True)


class Method:
    """An integration method: what it takes and how it runs a validated :class:`~modelgen.simulation.problem.Problem`.

    A subclass provides
    ----------------------
    name : str
        Its key in :data:`modelgen.simulation.METHODS`.
    options : dict
        ``{option: (default, check)}``: every option it takes, ``check(name,
        value)`` returning the validated value; any other option is refused.
    needs_dt : bool
        Whether ``dt`` is required; ``dt_meaning`` says what it is.
    fixed_steps : bool
        Whether ``t_end / dt`` steps are taken and recorded (the step limit
        and the memory estimate apply before the run).
    backends : tuple of str
        The backends it runs on; ``default_backend`` when none is asked for.
    run(problem) -> SimulationResult
    """

    name = "?"
    options: dict = {}
    needs_dt = True
    dt_meaning = "the fixed step, s"
    fixed_steps = True
    backends = ("c", "numpy")
    default_backend = "c"

    def check_options(self, given: dict) -> dict:
        unknown = sorted(set(given) - set(self.options))
        if unknown:
            takes = ", ".join(self.options) or "no options"
            raise ParameterError(f"method {self.name!r} does not take {', '.join(map(repr, unknown))} "
                                 f"(it takes: {takes})")
        out = {}
        for key, (default, check) in self.options.items():
            out[key] = check(key, given[key]) if key in given else default
        return out

    def check_backend(self, backend: str) -> None:
        if backend not in self.backends:
            raise ParameterError(f"method {self.name!r} runs on the {' or '.join(self.backends)} backend, "
                                 f"not {backend!r}")

    def runs_in_python(self, backend) -> bool:
        """Whether the disturbance is evaluated in Python (any object with ``inputs(t)`` then works)."""
        return backend.backend != "c"

    def check_controller(self, controller) -> None:
        """Refuse a controller this method cannot run (all methods run a LinearController)."""

    def output_known(self, model, name) -> bool:
        """Whether ``name`` is an output this method computes beyond the model's own."""
        return False

    def run(self, problem):
        raise NotImplementedError

    def __repr__(self):
        return f"<method {self.name!r}>"


_LOOP_OPTIONS = {
    "record_every": (1, integer_option),
    "max_steps": (MAX_STEPS, integer_option),
    "blowup": (1e6, positive_option),
}


class FixedStep(Method):
    """A fixed-step explicit method of the generated loop: classical RK4, or Kutta-Merson (the thesis's, section 4.2).

    Every stage evaluates the road, the controller and any switching law
    (a discontinuous damper switches at stage resolution). Options:
    ``record_every`` (record every so many steps, and the last),
    ``max_steps`` (refused before the run if ``t_end / dt`` is more),
    ``blowup`` (a state beyond +-blowup or not finite stops the run).
    """

    options = dict(_LOOP_OPTIONS)

    def __init__(self, name, stages):
        self.name = name
        self.code = METHOD_CODES[name]
        self.stages = stages

    def run(self, problem):
        return problem.model.run_loop(problem)


class AdaptiveKuttaMerson(FixedStep):
    """Kutta-Merson with step control by its embedded error estimate; ``dt`` is the output interval.

    The adaptive steps land on every multiple of ``dt``. Options, beyond
    those of :class:`FixedStep`: ``rtol``, ``atol`` (the error test
    ``|err| <= atol + rtol |y|`` per state, road heights excluded), ``h_min``
    (the smallest step before giving up; ``dt * 1e-9`` by default).
    ``max_steps`` counts accepted and rejected steps.
    """

    dt_meaning = "the output interval, s (the adaptive steps land on its multiples)"
    options = {**_LOOP_OPTIONS, "rtol": (1e-6, positive_option), "atol": (1e-9, positive_option),
               "h_min": (None, _optional_positive)}

    def __init__(self):
        super().__init__("kutta-merson-adaptive", 5)
