"""Every parameter object validates with the shared bounds and lists every problem in one error."""

import math

import pytest

from active_airbag.controllers import BackCalculation, DesignCriteria, LoopShapingController
from active_airbag.controllers.strategies import ErrorSwitching, OutputSwitching
from active_airbag.errors import ParameterError
from active_airbag.sysid.experiments import StepDesign
from active_airbag.sysid.identify import FixedOrder, GapRatioOrder, ValidatedOrder


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        (lambda: BackCalculation(tracking_time_s=-1.0), ["back_calculation.tracking_time_s = -1.0"]),
        (lambda: DesignCriteria(low_frequency_hz=math.nan), ["criteria.low_frequency_hz = nan"]),
        (
            lambda: DesignCriteria(min_gain_margin=0.5, min_phase_margin_deg=200.0),
            ["criteria.min_gain_margin = 0.5", "criteria.min_phase_margin_deg = 200.0"],
        ),
        (lambda: ValidatedOrder(max_order=0), ["validated_order.max_order = 0: must be an integer in [1, 8]"]),
        (lambda: ValidatedOrder(max_order=2.5), ["validated_order.max_order = 2.5: must be an integer"]),
        (lambda: ValidatedOrder(tolerance_percent=-1.0), ["validated_order.tolerance_percent = -1.0"]),
        (lambda: GapRatioOrder(max_order=9), ["gap_ratio_order.max_order = 9"]),
        (lambda: FixedOrder(order=0), ["fixed_order.order = 0: must be an integer in [1, inf)"]),
        (
            lambda: LoopShapingController(gain=math.nan, integrator_hz=-1.0, lowpass_hz=0.0),
            ["controller.gain = nan", "controller.integrator_hz = -1.0", "controller.lowpass_hz = 0.0"],
        ),
        (
            lambda: StepDesign(step_sizes=(), horizon_s=math.inf, filter_order=0),
            ["step_design.step_sizes = ()", "step_design.horizon_s = inf", "step_design.filter_order = 0"],
        ),
        (lambda: OutputSwitching(dead_zone_mps2=math.inf), ["OutputSwitching.dead_zone_mps2 = inf"]),
        (lambda: ErrorSwitching(dead_zone_mps2=-1.0), ["ErrorSwitching.dead_zone_mps2 = -1.0"]),
    ],
)
def test_parameter_objects_list_every_problem(make, expected):
    with pytest.raises(ParameterError) as err:
        make()
    text = str(err.value)
    assert text.startswith("invalid parameters: ")
    for part in expected:
        assert part in text


def test_the_defaults_are_valid():
    for make in (BackCalculation, DesignCriteria, ValidatedOrder, GapRatioOrder, StepDesign):
        make()
    LoopShapingController(gain=-0.03, integrator_hz=100.0)
