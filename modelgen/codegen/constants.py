"""The numbers the generated C and the Python side must agree on, defined once and passed into the templates."""

__all__ = ["METHOD_CODES", "ROAD_KINDS", "STATUS", "MAX_CONTROLLER", "STOP_POLL_STEPS", "LANES", "MAX_BLOCKS"]

#: Fixed-step and adaptive integration loops of the generated C, by the name ``simulate`` takes.
METHOD_CODES = {"rk4": 0, "kutta-merson": 1, "kutta-merson-adaptive": 2}
#: Road kinds of the generated road evaluator.
ROAD_KINDS = {"bump": 0, "step": 1, "sampled": 2, "input": 3}
#: Status codes the generated loop returns.
STATUS = {"ok": 0, "bad_input": 1, "blowup": 2, "step_underflow": 3, "too_many_steps": 4, "no_memory": 5,
          "interrupted": 6, "bad_size": 7, "vector_range": 8, "within": 9}
#: How many steps the generated loop takes between two looks at its stop flag (Ctrl-C within milliseconds).
STOP_POLL_STEPS = 1024
#: Largest controller (states and measurements): the C keeps its work arrays on the stack.
MAX_CONTROLLER = 4096
#: Simulations the batch kernel (``<model>_simulate_lanes``) integrates in lock-step: eight doubles fill
#: one AVX-512 register, two AVX2 ones.
LANES = 8
#: Blocks of LANES runs one call of the kernel (``<model>_simulate_blocks``) takes at most: the Python around a
#: call (packing the lanes, the step check, the results) is paid once for them all.
MAX_BLOCKS = 4
