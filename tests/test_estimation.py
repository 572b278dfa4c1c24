"""The head's deceleration estimated from the car's signals (an EKF on the crash model), and the loop fed it."""

import dataclasses

import numpy as np
import pytest

from active_airbag.controllers import LoopShapingController
from active_airbag.controllers.strategies import OutputSwitching
from active_airbag.crash import CrashModel
from active_airbag.crash.sensors import SensorParams
from active_airbag.errors import ParameterError
from active_airbag.estimation import estimate_run
from active_airbag.estimation.ekf import estimator_setup
from active_airbag.evaluation import summarize
from active_airbag.loop.dual import DualInputLoop
from active_airbag.plant import simulate_stepwise
from active_airbag.reference import design_reference
from active_airbag.scenarios import get_scenario

G = 9.81
INFLATOR = LoopShapingController(gain=-0.0326, integrator_hz=100.0, lowpass_hz=1000.0)
VENT = LoopShapingController(gain=0.211, integrator_hz=60.0, lowpass_hz=1000.0)


@pytest.fixture(scope="module")
def nominal():
    return CrashModel(get_scenario("thesis-baseline"))


def _window_error(estimate, run):
    k = (run.time_s >= 0.03) & (run.time_s <= 0.1)
    return float(np.sqrt(np.mean((estimate[k] - run.head_accel_mps2[k]) ** 2)))


def test_the_estimate_follows_the_head_through_the_sensors_noise(nominal):
    run = nominal.simulate()
    estimate = estimate_run(nominal, run)  # the scenario's sensors: 500 Pa, 50 N, 0.5 mm, 0.2 g of noise
    assert _window_error(estimate, run) < 0.5 * G
    assert np.max(np.abs(estimate)) == pytest.approx(np.max(np.abs(run.head_accel_mps2)), rel=0.05)


def test_the_filter_corrects_a_model_of_the_wrong_occupant(nominal):
    """Plant: 10 % more torso mass than the car's nominal occupant; the filter beats the nominal model run open loop."""
    o = nominal.scenario.occupant
    heavier = dataclasses.replace(
        nominal.scenario, occupant=dataclasses.replace(o, torso_mass_kg=1.1 * o.torso_mass_kg)
    )
    truth = CrashModel(heavier).simulate()
    open_loop = nominal.simulate().head_accel_mps2  # what the nominal model alone predicts
    filtered = _window_error(estimate_run(nominal, truth), truth)
    k = (truth.time_s >= 0.03) & (truth.time_s <= 0.1)
    unfiltered = float(np.sqrt(np.mean((open_loop[k] - truth.head_accel_mps2[k]) ** 2)))
    # measured: 1.9 g against 2.3 g (RMS, 30-100 ms; 1.6 against 2.7 on the one-contact bag before issue 10)
    assert filtered < 0.9 * unfiltered
    assert filtered < 2.5 * G


def test_noisier_sensors_give_a_worse_estimate(nominal):
    run = nominal.simulate()
    quiet = _window_error(estimate_run(nominal, run, SensorParams(pressure_noise_pa=50.0, belt_force_noise_n=5.0)), run)
    noisy = _window_error(
        estimate_run(nominal, run, SensorParams(pressure_noise_pa=5000.0, belt_force_noise_n=500.0)), run
    )
    assert quiet < noisy


def _loop(model, reference, **kw):
    return DualInputLoop(INFLATOR, VENT, OutputSwitching(2 * G), reference, model.info.vent_reference_m2, **kw)


def test_output_switching_on_the_estimate_keeps_the_head_sensors_benefit(nominal):
    """Issue 14: with --feedback estimated, HIC36 within 15 % of the measured-head loop."""
    conventional = nominal.simulate()
    reference = design_reference(conventional)
    head_loop = _loop(nominal, reference)
    head = summarize(nominal.simulate(controller=head_loop)).hic36
    est_loop = _loop(nominal, reference, feedback="estimated")
    estimated = summarize(nominal.simulate(controller=est_loop)).hic36
    assert abs(estimated / head - 1.0) < 0.15
    assert estimated < 0.4 * summarize(conventional).hic36
    assert head_loop.estimate_mps2 is not None and np.all(np.isnan(head_loop.estimate_mps2))  # no estimator needed
    assert np.all(np.isfinite(est_loop.estimate_mps2))
    assert est_loop.reason == "" and np.isnan(est_loop.detect_s)


class _External:
    """The embedded model seen only through the plant protocol, as an FMU is."""

    def __init__(self, model):
        self._model = model
        self.info = model.info

    def original_inputs(self):
        return self._model.original_inputs()

    def instants(self, end_time_s=None):
        return self._model.instants(end_time_s)

    def start(self, options=None):
        return self._model.start(options)

    def simulate(self, inputs=None, *, controller=None, end_time_s=None, seed=None):
        return simulate_stepwise(self, inputs, controller=controller)


def test_estimated_feedback_runs_on_any_plant_given_an_estimator(nominal):
    """Stepped through the plant protocol, the estimator's loop gives the compiled loop's run on the model."""
    reference = design_reference(nominal.simulate())
    external = _External(nominal)
    with pytest.raises(ParameterError, match=r"feedback = 'estimated'.*has no embedded model to estimate with"):
        _loop(nominal, reference, feedback="estimated").run_on(external)
    compiled = _loop(nominal, reference, feedback="estimated").run_on(nominal)
    setup = estimator_setup(nominal, SensorParams())  # the external plant has no [sensors]: the defaults' noise
    loop = dataclasses.replace(_loop(nominal, reference, feedback="estimated"), estimator=setup)
    stepped = loop.run_on(external)
    assert nominal.scenario.sensors == SensorParams()  # so both runs see the same car-signal noise
    np.testing.assert_allclose(stepped.outputs, compiled.outputs, rtol=1e-9, atol=1e-9)
    assert summarize(stepped).hic36 < 0.5 * summarize(nominal.simulate()).hic36  # the estimate's loop acts
    with pytest.raises(ParameterError, match="feedback = 'camera'"):
        _loop(nominal, reference, feedback="camera")


def test_the_filters_hand_written_algebra_is_numpys():
    """The compiled update avoids numba's BLAS bindings (compile time): its pieces against numpy."""
    from active_airbag.estimation.ekf import _inverse3, _sandwich

    rng = np.random.default_rng(5)
    a = rng.normal(size=(16, 16))
    cov = rng.normal(size=(16, 16))
    cov = cov @ cov.T
    out = np.empty((16, 16))
    _sandwich(a, cov, out)
    np.testing.assert_allclose(out, a @ cov @ a.T, rtol=1e-12, atol=1e-9)
    m = rng.normal(size=(3, 3)) + 3 * np.eye(3)
    inv = np.empty((3, 3))
    assert _inverse3(m, inv)
    np.testing.assert_allclose(inv, np.linalg.inv(m), rtol=1e-12)
    assert not _inverse3(np.ones((3, 3)), inv)  # singular: the filter is lost, not divided by zero
