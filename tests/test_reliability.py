"""The reproducers of issue 10 at the simulator boundary: each ends in a typed error or a correct result, never a crash."""

import dataclasses
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from _codegen_support import needs_compiler

from modelgen.errors import ParameterError, ShapeError, SimulationError
from modelgen.linear.controllers import LinearController
from modelgen.simulation import METHODS, SlantedBump, load, simulate, simulate_batch
from modelgen.simulation.simulate import summary
from modelgen.simulation.problem import prepare

BUMP = SlantedBump(height=0.05)


def _in_subprocess(code: str, timeout=120):
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout)


@needs_compiler
def test_a_controller_reshaped_after_construction_cannot_reach_c():
    """Reproducer 1: ``c.Ac.shape = (4, 1)`` after construction used to overflow the record buffer (rc 139)."""
    proc = _in_subprocess("""
        import numpy as np
        from modelgen.errors import ShapeError
        from modelgen.linear.controllers import LinearController
        from modelgen.simulation import SlantedBump, load, simulate
        c = LinearController(M=np.eye(18), Dc=np.zeros((4, 18)), Ac=-np.eye(2), Bc=np.zeros((2, 18)),
                             Cc=np.zeros((4, 2)))
        c.Ac.shape = (4, 1)
        try:
            simulate(load("vehicle7dof", verbose=False), SlantedBump(height=0.05), 0.002, dt=0.002, controller=c,
                     outputs=())
        except ShapeError as exc:
            print("refused:", exc)
    """)
    assert proc.returncode == 0, proc.stderr
    assert "refused: `controller.Ac`: expected shape (4, 4) but found (4, 1)" in proc.stdout


def test_controller_arrays_are_read_only_copies():
    M = np.eye(18)
    c = LinearController.state_feedback(np.zeros((4, 18)), M)
    M[0, 0] = 5.0
    assert c.M[0, 0] == 1.0
    with pytest.raises(ValueError, match="read-only"):
        c.M[0, 0] = 2.0


@needs_compiler
@pytest.mark.parametrize("change", [{"y0": np.zeros(1)}, {"y0": np.zeros(40)}, {"M": np.ones((8, 3))},
                                    {"p": np.zeros(3)}, {"Cc": np.zeros((2, 0))}])
def test_a_prepared_problem_with_sizes_that_do_not_fit_is_refused_by_the_c_itself(change):
    """Reproducer 1 again, below the validation: the C checks every dimension it is given before the first write."""
    proc = _run_replaced(change)
    assert proc.returncode == 0, proc.stderr
    assert "refused:" in proc.stdout, proc.stdout


def _run_replaced(change):
    (key, value), = change.items()
    return _in_subprocess(f"""
        import dataclasses
        import numpy as np
        from modelgen.errors import ShapeError
        from modelgen.simulation import METHODS, SlantedBump, load
        from modelgen.simulation.problem import prepare
        cm = load("vehicle7dof", verbose=False)
        problem = prepare(cm, METHODS["rk4"], SlantedBump(height=0.05), 0.01, dt=0.002, outputs=())
        try:
            cm.run_loop(dataclasses.replace(problem, {key}=np.zeros({value.shape})))
        except ShapeError as exc:
            print("refused:", exc)
    """)


@needs_compiler
def test_diverging_observer_at_2_ms_is_refused_not_returned():
    """Reproducer 2: vehicle 4 at RK4 2 ms used to return z = 0.0152 m (true 5e-5) without a word."""
    from modelgen.thesis.vehicles import vehicle
    with pytest.raises(ParameterError, match="outside the stability region"):
        simulate(load(verbose=False), BUMP, 0.024, dt=0.002, controller=vehicle(4).controller)


@needs_compiler
@pytest.mark.parametrize("batch", ["single", "batch", "lanes", "sweep"])
def test_ctrl_c_stops_a_long_compiled_run(batch):
    """Reproducer 3: a run of 1e9 steps used to ignore Ctrl-C; now it stops, promptly, with KeyboardInterrupt.

    "lanes": a batch-kernel call made in the main thread. "sweep": a sweep on two threads, whose chunk's
    runs went on after Ctrl-C until the chunk had ended (its thread pool waited for every queued run).
    """
    call = {"batch": "simulate_batch(cm, [SlantedBump(height=0.05)] * 4, 1e4, dt=1e-5",
            "single": "simulate(cm, SlantedBump(height=0.05), 1e4, dt=1e-5",
            "lanes": "run_lanes([_problem(cm, SlantedBump(height=0.05), 1e4, dt=1e-5, method='rk4', controller=None, "
                     "params=None, x0=None, xc0=None, outputs=(), backend=None, "
                     "options=dict(max_steps=10**9, record_every=10**5))] * 4",
            "sweep": "sweep(cm, SlantedBump(height=0.05), 1e4, dt=1e-5, params={'k_f': np.linspace(1.5e4, 2.5e4, 16)}, "
                     "workers=2"}[batch]
    tail = {"lanes": ")", "sweep": ", max_steps=10**9, record_every=10**5)"}.get(
        batch, ", max_steps=10**9, record_every=10**5, outputs=())")
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys
        from modelgen.simulation import SlantedBump, load, simulate, simulate_batch
        from modelgen.simulation.lanes import run_lanes
        from modelgen.simulation.simulate import _problem
        from modelgen.simulation.sweep import sweep
        import numpy as np
        import modelgen.thesis.sweep_metrics
        cm = load("vehicle7dof", verbose=False)
        if {batch!r} == "sweep":           # ready once the sweep's runs have started, not while it sets up
            chunks = sys.modules["modelgen.simulation.sweep"]
            real = chunks.run_tasks
            chunks.run_tasks = lambda *a, **k: print("ready", flush=True) or real(*a, **k)
        else:
            print("ready", flush=True)
        try:
            {call}{tail}
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            sys.exit(3)
    """)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(0.5)
        sent = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
        waited = time.perf_counter() - sent
    finally:                                  # a run that ignored the signal must not outlive the test
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 3 and "interrupted" in out, err
    # The whole run would take hours; it ended with the interrupt (a bound for a loaded machine, not a benchmark).
    assert waited < 30


def test_every_method_has_a_step_limit():
    with pytest.raises(ParameterError, match="more than `max_steps`"):
        simulate("vehicle7dof", BUMP, 1e4, dt=1e-6, backend="numpy")
    with pytest.raises(ParameterError, match="more than `max_steps`"):
        simulate("vehicle7dof", BUMP, 100.0, dt=1e-3, method="linear", max_steps=1000)


@needs_compiler
def test_a_failing_run_stops_the_batch_and_names_itself():
    K = np.zeros((4, 18))
    K[:, 4] = -2e5                                    # positive feedback of the bounce: the body runs away
    with pytest.raises(SimulationError, match=r"run 1 of the batch: .* blew up at t = 0\.\d+ s: state 'zd'"):
        simulate_batch(load(verbose=False), BUMP, 2.0, dt=1e-3, controllers=[None, LinearController.state_feedback(K)])
    with pytest.raises(SimulationError, match=r"run 1 of the batch: .* blew up at t = 0\.\d+ s: state 'zd'"):
        simulate_batch(load(verbose=False), BUMP, 2.0, dt=1e-3, controllers=[None, LinearController.state_feedback(K)],
                       reduce=summary(["zd"]))        # reduced in the calling thread: the same error


@needs_compiler
def test_point_functions_and_system_rhs_check_sizes():
    cm = load(verbose=False)
    problem = prepare(cm, METHODS["rk4"], BUMP, 0.01, dt=0.001, outputs=())
    with pytest.raises(ShapeError):
        cm.system_rhs(dataclasses.replace(problem, Ac=np.zeros((3, 3))))


def test_an_interrupt_while_the_worker_starts_still_waits_for_it(monkeypatch):
    """Ctrl-C landing inside Thread.start: the C call must have stopped before the exception propagates
    (its caller frees the arrays it writes; returning early crashed the interpreter, SIGSEGV, in CI)."""
    import threading
    from modelgen.simulation.interrupt import interruptible
    flag = np.zeros(1, dtype=np.int32)
    finished = []

    def call():                          # a C loop: runs until the flag is set, then returns
        while not flag[0]:
            time.sleep(0.001)
        time.sleep(0.05)
        finished.append(True)
        return 6

    real_start = threading.Thread.start

    def start_then_interrupt(self):
        real_start(self)
        raise KeyboardInterrupt

    monkeypatch.setattr(threading.Thread, "start", start_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        interruptible(call, flag)
    assert flag[0] == 1 and finished == [True]


@needs_compiler
@pytest.mark.parametrize("method", ["radau", "bdf"])
def test_an_implicit_run_stops_at_its_batch_s_flag(method):
    """The implicit methods poll the batch's stop flag at every step, as the compiled loops do: a Ctrl-C of a batch
    or a sweep on worker threads (which sets the flag) stops them, not only the end of the run."""
    from modelgen.simulation.simulate import _problem
    problem = _problem(load(verbose=False), BUMP, 1.0, dt=1e-3, method=method, controller=None, params=None,
                       x0=None, xc0=None, outputs=(), backend=None, options={})
    with pytest.raises(KeyboardInterrupt, match="stopped at t = 0 s"):
        problem.method.run(problem, np.ones(1, dtype=np.int32))
    assert problem.method.run(problem, np.zeros(1, dtype=np.int32)).t[-1] == 1.0


@needs_compiler
def test_an_implicit_run_s_outputs_stop_at_the_flag_too(monkeypatch):
    """The outputs of an implicit run are computed point by point after its steps: the flag, set while they are,
    stops them as well (before, a Ctrl-C waited for every point)."""
    from modelgen.simulation.simulate import _problem
    problem = _problem(load(verbose=False), BUMP, 1.0, dt=1e-3, method="radau", controller=None, params=None,
                       x0=None, xc0=None, outputs=("F_a",), backend=None, options={})
    flag, real, calls = np.zeros(1, dtype=np.int32), type(problem.model).outputs, []

    def outputs(self, *args):
        calls.append(1)
        flag[0] = 1                             # Ctrl-C of the batch, while the outputs are being computed
        return real(self, *args)

    monkeypatch.setattr(type(problem.model), "outputs", outputs)
    with pytest.raises(KeyboardInterrupt, match="while its outputs were computed"):
        problem.method.run(problem, flag)
    assert len(calls) == 1                      # stopped at the next point, not after all 1,001


def test_a_sweep_in_this_thread_leaves_ctrl_c_to_its_runs(monkeypatch):
    """A sweep whose runs are not the compiled backend's runs them in this thread, with no stop flag: there
    Ctrl-C reaches the run itself (a flag nobody sets would leave a long compiled sensitivity run running)."""
    import threading
    from modelgen.simulation import sensitivities
    from modelgen.simulation.sweep import sweep

    seen, here = [], threading.current_thread()

    def stub(*args, stop=None, **kwargs):
        seen.append((stop, threading.current_thread() is here))
        raise RuntimeError("stub")

    monkeypatch.setattr(sensitivities, "simulate_sensitivities", stub)
    frame = sweep("vehicle7dof", BUMP, 0.1, dt=1e-3, params={"k_f": [1.5e4, 2.5e4]}, backend="numpy",
                  metrics={"one": lambda result: 1.0}, sensitivities=["k_f"], progress=False)
    assert list(frame["status"]) == ["RuntimeError"] * 2
    assert seen == [(None, True), (None, True)]
