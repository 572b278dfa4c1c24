"""One loop, two ways to run it: the compiled kernel and the stepped run give the same numbers, for every block."""

import dataclasses

import control
import numpy as np
import pytest

from active_airbag.controllers import (
    BackCalculation,
    DiscreteController,
    ErrorSwitching,
    IntegratorReset,
    LoopShapingController,
    NoAntiWindup,
    OutputSwitching,
    Parallel,
)
from active_airbag.controllers.monitor import MonitorParams
from active_airbag.controllers.strategies import Planned
from active_airbag.crash import CrashModel
from active_airbag.crash.actuators import ActuatorParams
from active_airbag.crash.sensors import FaultParams
from active_airbag.loop import DualInputLoop, SingleInputLoop
from active_airbag.plant import SelfRunningLoop
from active_airbag.reference import CommandPlan, design_reference
from active_airbag.scenarios import get_scenario
from active_airbag.sysid.experiments import InflatorChannel, VentChannel

# the tuned designs of the baseline (airbag design --json), rounded
INFLATOR = LoopShapingController(gain=-0.0326, integrator_hz=100.0, lowpass_hz=1000.0)
VENT = LoopShapingController(gain=0.211, integrator_hz=60.0, lowpass_hz=1000.0)


@pytest.fixture(scope="module")
def model():
    return CrashModel(get_scenario("thesis-baseline-noisy"))  # with sensor noise: the noise path is compared too


@pytest.fixture(scope="module")
def reference(model):
    return design_reference(model.simulate())


def test_the_controller_step_is_its_transfer_function_within_its_limits():
    """Unsaturated, the discrete controller is the LTI system C(z) python-control builds from the same design."""
    rng = np.random.default_rng(3)
    errors = rng.normal(0, 40.0, 400)
    c = DiscreteController(VENT, 1e-4, u_min=-np.inf, u_max=np.inf, anti_windup=NoAntiWindup())
    got = np.array([c.step(e) for e in errors])
    t = np.arange(errors.size) * 1e-4
    want = control.forced_response(c.transfer_function(), t, errors).outputs
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want)))


@pytest.mark.parametrize("anti_windup", [IntegratorReset(), BackCalculation(0.002), NoAntiWindup()])
def test_anti_windup_keeps_the_output_within_its_limits(anti_windup):
    rng = np.random.default_rng(3)
    errors = np.cumsum(rng.normal(0, 40.0, 400))  # crosses zero and drives the output into both limits
    c = DiscreteController(VENT, 1e-4, u_min=0.0, u_max=10.0, anti_windup=anti_windup)
    out = np.array([c.step(e) for e in errors])
    assert out.min() == 0.0 and out.max() == 10.0  # both limits were hit, never passed


def _loops(model, reference):
    vent_ref = model.info.vent_reference_m2
    yield SingleInputLoop(InflatorChannel(), INFLATOR, reference, vent_ref, u_max=4.0)
    yield SingleInputLoop(VentChannel(), VENT, reference, vent_ref, u_max=10.0, anti_windup=BackCalculation())
    for strategy in (Parallel(), ErrorSwitching(9.81), OutputSwitching(2 * 9.81)):
        yield DualInputLoop(INFLATOR, VENT, strategy, reference, vent_ref)
    actuators = ActuatorParams(ideal=False)
    yield DualInputLoop(INFLATOR, VENT, OutputSwitching(), reference, vent_ref, actuators=actuators)
    yield DualInputLoop(INFLATOR, VENT, OutputSwitching(), reference, vent_ref, feedback="estimated")
    yield DualInputLoop(INFLATOR, VENT, OutputSwitching(), reference, vent_ref, monitor=MonitorParams())
    planned = _planned(model, reference)
    yield DualInputLoop(INFLATOR, VENT, Planned(), planned, vent_ref)
    yield DualInputLoop(INFLATOR, VENT, Planned(), planned, vent_ref, actuators=actuators, monitor=MonitorParams())


def _planned(model, reference):
    """A plan of its own (no search): the original inputs with the vent 1.5x wider from 40 ms, to the run's end."""
    t = reference.time_s
    phi, vent = model.original_inputs().sample(t)
    vent = np.where(t >= 0.040, 1.5 * vent, vent)
    plan = CommandPlan(
        time_s=t, inflator_kg_per_s=phi, vent_area_m2=vent, planned_hic36=np.nan, planned_on="by hand", evaluations=0
    )
    return dataclasses.replace(reference, plan=plan, end_s=model.info.end_time_s)


LOOPS = 10


@pytest.mark.parametrize("index", range(LOOPS))
def test_every_loop_runs_the_same_compiled_and_stepped(model, reference, index):
    loop = list(_loops(model, reference))[index]
    assert isinstance(loop, SelfRunningLoop)
    compiled = loop.run_on(model)
    logs = {k: list(v) for k, v in vars(loop).items() if k.startswith("log_")}
    estimate = loop.estimate_mps2
    stepped = loop.run_on(model, stepped=True)
    for name in ("outputs", "inflator_kg_per_s", "vent_area_m2", "states", "sensor_head_accel_mps2"):
        np.testing.assert_allclose(getattr(compiled, name), getattr(stepped, name), rtol=1e-9, atol=1e-9, err_msg=name)
    for name, values in logs.items():
        np.testing.assert_allclose(values, getattr(loop, name), rtol=1e-9, atol=1e-9, err_msg=name)
    np.testing.assert_allclose(estimate, loop.estimate_mps2, rtol=1e-9, atol=1e-9)
    assert len(logs["log_time"]) > 100  # the loop acted


@pytest.mark.parametrize(
    ("kind", "magnitude"), [("sensor_bias", 100.0), ("vent_stuck_closed", 0.0), ("inflator_late", 3e-3)]
)
def test_faults_and_the_monitor_act_the_same_compiled_and_stepped(reference, kind, magnitude):
    """A sensor fault (the estimate takes over), a jammed vent (emergency vent) and a late inflator (vent only)."""
    base = get_scenario("thesis-baseline-v1")
    model = CrashModel(dataclasses.replace(base, fault=FaultParams(kind=kind, onset_s=0.04, magnitude=magnitude)))
    loop = DualInputLoop(
        INFLATOR, VENT, OutputSwitching(), reference, model.info.vent_reference_m2, monitor=MonitorParams()
    )
    compiled = loop.run_on(model)
    detect, fallback = loop.detect_s, loop.fallback
    stepped = loop.run_on(model, stepped=True)
    np.testing.assert_allclose(compiled.outputs, stepped.outputs, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(compiled.vent_area_m2, stepped.vent_area_m2, rtol=1e-9, atol=1e-12)
    assert (detect, fallback) == (loop.detect_s, loop.fallback)
    assert fallback != ""  # the monitor saw the fault and stepped down


def test_a_diverging_controlled_run_stops_with_the_time_and_the_state(model, reference):
    from active_airbag.errors import SimulationDivergedError

    wild = LoopShapingController(gain=-50.0, integrator_hz=2000.0, lowpass_hz=4000.0)
    loop = SingleInputLoop(InflatorChannel(), wild, reference, model.info.vent_reference_m2, u_max=1e4)
    with pytest.raises(SimulationDivergedError, match=r"simulation diverged at t = \d+\.\d+ ms: state"):
        model.simulate(controller=loop)
    with pytest.raises(SimulationDivergedError, match=r"simulation diverged at t = \d+\.\d+ ms: state"):
        loop.run_on(model, stepped=True)


def test_a_dual_loop_refuses_a_single_input_strategy(reference):
    from active_airbag.controllers import VentOnly
    from active_airbag.errors import ParameterError

    with pytest.raises(ParameterError, match=r"strategy = VentOnly\(\): a dual-input loop takes one of Parallel"):
        DualInputLoop(INFLATOR, VENT, VentOnly(), reference, 1.7e-3)


def test_a_stepped_run_on_other_instants_than_the_loops_is_refused(model, reference):
    from active_airbag.errors import ParameterError
    from active_airbag.loop import bind
    from active_airbag.loop.stepped import run_stepped
    from active_airbag.plant import RunOptions

    loop = DualInputLoop(INFLATOR, VENT, OutputSwitching(), reference, model.info.vent_reference_m2)
    loop.reset(dt_s=model.info.control_dt_s, original=model.original_inputs())
    short = bind(loop.program(), model, model.original_inputs(), model.instants(0.01))
    with pytest.raises(ParameterError, match=r"instant 101 is at 10.1 ms, the loop's is none after 10 ms"):
        run_stepped(model, short, RunOptions(end_time_s=0.02))
