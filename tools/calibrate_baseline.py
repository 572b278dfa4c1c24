"""Calibrate the baseline scenario to the thesis's baseline crash and to published loads.

The objective (documented in ``docs/calibration.md``) is a vector of scaled
residuals, each about 1 at the edge of its band:

* the thesis's baseline figures (SPEC section 2): peak head deceleration
  614 m/s^2 and HIC36 569 (within 2 %), the peak at 64 ms (within 1.5 ms),
  head-bag contact from 30-35 ms, the unfolding slap near 24 ms and less than
  half the peak, closest approach to the wheel at 78 ms with more than 0.05 m
  left, the crash over near 100 ms;
* restraint loads: the load-limited shoulder belt within 4-6 kN, the lap belt
  below 10 kN and the knee bolster (both knees) below 8 kN (hinges, zero
  inside the band); the femur's loading rate within a factor 2 of the
  median of FMVSS 208 and NCAP tests, about 250 N/ms (Rupp et al., UMTRI);
* the bag's peak gauge pressure below 80 kPa;
* the neck's moment about the condyle below 150 N m and the chest kept more
  than 30 mm from the hub (the baseline neither strikes nor bottoms out);
* the identified vent models (SPEC section 4, order 2 as in the thesis) at
  50-80 ms: natural frequency within 30 % of the thesis's (23.2, 30.2, 36.5,
  34.3 Hz), relative damping 0.15-0.6 (thesis 0.19-0.34), a fit above 80 %
  and, from 40 to 70 ms, a gain of one sign (one controller for all); the
  models of both inputs that the default order rule picks fitting their data
  above 82 % from 50 to 80 ms; and, as a hard band (the tests' 30 %), the
  vent's natural frequencies within 28 % of the thesis's.

SciPy's ``differential_evolution`` (seeded, so the run is repeatable)
searches the physically uncertain parameters in ``KNOBS`` within their
bounds for the smallest sum of squares, and ``least_squares`` (trust region
reflective) polishes the best point, its forward-difference Jacobian (one
run per knob) computed in a process pool. The polish prints each better
point's knobs as it finds it, so a long search can be stopped and its best
point kept. Run
``python tools/calibrate_baseline.py [generations]``, or
``python tools/calibrate_baseline.py polish`` for the local step alone from
the current parameters; either prints the values to put in
``crash/parameters.py``, the figures they give and the residuals. One
identification of both inputs (40 step runs and ten realizations) costs
about 0.3 s, so the models sit inside the loop.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from scipy.optimize import differential_evolution, least_squares

from active_airbag.crash import CrashModel
from active_airbag.crash.layout import Output
from active_airbag.errors import AirbagError
from active_airbag.evaluation import summarize
from active_airbag.scenarios import get_scenario
from active_airbag.sysid import identify_point, run_step_experiments
from active_airbag.workflow import CHANNELS

# (group, field, lower, upper)
KNOBS = [
    ("inputs", "inflator_gas_mass_kg", 0.022, 0.050),
    ("gas", "inflator_gas_temperature_k", 450.0, 900.0),
    ("inputs", "inflator_time_constant_s", 0.0015, 0.006),
    ("airbag", "depth_m", 0.28, 0.40),
    ("airbag", "head_contact_area_m2", 0.02, 0.08),
    ("airbag", "head_contact_depth_m", 0.04, 0.20),
    ("airbag", "chest_contact_area_m2", 0.01, 0.12),
    ("airbag", "vent_discharge_coefficient", 0.45, 0.9),
    ("airbag", "front_mass_kg", 0.04, 0.2),
    ("airbag", "fabric_stiffness_n_per_m", 5.0e4, 1.0e6),
    ("airbag", "radius_m", 0.24, 0.32),
    ("airbag", "fabric_crimp_m", 0.002, 0.08),
    ("airbag", "unfolding_damping_ns_per_m", 0.0, 150.0),
    ("airbag", "slap_damping_ns_per_m", 0.0, 2000.0),
    ("occupant", "neck_stiffness_nm_per_rad", 30.0, 200.0),
    ("occupant", "neck_stop_angle_rad", 0.8, 1.4),
    ("occupant", "lumbar_stiffness_nm_per_rad", 50.0, 600.0),
    ("belt", "lap_stiffness_n_per_m", 4.0e4, 2.0e5),
    ("occupant", "knee_stiffness_n_per_m", 5.0e4, 3.0e5),
    ("occupant", "seat_ramp_stiffness_n_per_m", 3.0e3, 2.0e5),
    ("belt", "lap_slack_m", 0.0, 0.06),
    ("belt", "shoulder_damping_ns_per_m", 50.0, 1500.0),
    ("occupant", "lumbar_damping_nms_per_rad", 40.0, 400.0),
    ("occupant", "knee_damping_ns_per_m", 300.0, 6000.0),
]

THESIS_VENT_WN_HZ = {0.05: 23.2, 0.06: 30.2, 0.07: 36.5, 0.08: 34.3}
"""The thesis's vent models' natural frequencies at 50-80 ms (SPEC section 4) [Hz]."""

FEMUR_RATE_BAND_N_PER_S = (125.0e3, 500.0e3)
"""Femur loading rate within a factor 2 of the FMVSS 208 and NCAP tests' median, about 250 N/ms (Rupp et al.) [N/s]."""


def build(base, z):
    """The scenario with the knobs at normalised positions ``z`` in [0, 1]."""
    groups: dict[str, dict[str, float]] = {}
    for (grp, name, lo, hi), zi in zip(KNOBS, z, strict=True):
        groups.setdefault(grp, {})[name] = float(lo + (hi - lo) * zi)
    return dataclasses.replace(base, **{g: dataclasses.replace(getattr(base, g), **kv) for g, kv in groups.items()})


def _hinge(value, low, high, scale):
    return (max(0.0, low - value) + max(0.0, value - high)) / scale


N_MODEL = 4 * len(THESIS_VENT_WN_HZ) + 3 + 8
N_CRASH = 16


def _points(model, baseline, channel):
    """The operating points' step responses of ``channel`` (one set of step runs)."""
    return run_step_experiments(model, CHANNELS[channel], baseline=baseline, workers=1)


def model_residuals(model, baseline):
    """Scaled residuals of the identified models (see the module docstring).

    The vent's models at order 2 (the thesis's) carry the frequency, damping
    and sign targets; the models the default order rule picks, for both
    inputs, must fit their data from 50 to 80 ms.
    """
    try:
        vent = _points(model, baseline, "vent")
        inflator = _points(model, baseline, "inflator")
        at_two = {round(pt.tau_s, 3): identify_point(pt, vent.dt_s, order=2) for pt in vent.points}
        chosen = [identify_point(pt, e.dt_s) for e in (vent, inflator) for pt in e.points if pt.tau_s > 0.045]
    except AirbagError:
        return np.full(N_MODEL, 30.0)
    res = []
    for tau, wn in THESIS_VENT_WN_HZ.items():
        m = at_two[tau]
        summary = m.summary
        if summary.wn_hz is None or summary.zeta is None:
            res += [10.0, 10.0, _hinge(m.fit_percent, 80.0, 100.0, 5.0)]
            continue
        res += [
            (summary.wn_hz / wn - 1.0) / 0.3,
            _hinge(summary.zeta, 0.15, 0.6, 0.05),
            _hinge(m.fit_percent, 80.0, 100.0, 5.0),
        ]
    for tau, wn in THESIS_VENT_WN_HZ.items():  # the tests' band (30 %), held hard at 28 %
        got = at_two[tau].summary.wn_hz
        res.append(10.0 if got is None else _hinge(got / wn - 1.0, -0.28, 0.28, 0.02))
    gain50 = at_two[0.05].summary.gain
    sign = np.sign(gain50) or 1.0
    res += [_hinge(sign * at_two[t].summary.gain / abs(gain50), 0.2, 1e9, 0.1) for t in (0.04, 0.06, 0.07)]
    res += [_hinge(m.fit_percent, 82.0, 100.0, 5.0) for m in chosen]
    return np.array(res)


def residuals(s):
    """Scaled residuals of scenario ``s`` and its summary (None if the run fails)."""
    try:
        model = CrashModel(s)
        r = model.simulate()
    except AirbagError:
        return np.full(N_CRASH + N_MODEL, 30.0), None, None
    m = summarize(r)
    t = r.time_s
    onset = m.contact_onset_s or 0.045
    touch = np.flatnonzero(r.output(Output.BAG_FORCE) > 50.0)
    first = float(t[touch[0]]) if touch.size else 0.045
    res = np.array(
        [
            (m.peak_head_decel_mps2 / 614.0 - 1.0) / 0.02,
            (m.t_peak_s * 1e3 - 64.0) / 1.5,
            (m.hic36 / 569.0 - 1.0) / 0.02,
            _hinge(onset * 1e3, 30.5, 34.5, 0.5),
            ((m.slap_time_s or first) * 1e3 - 24.0) / 3.0,
            _hinge(m.slap_decel_mps2 or 0.0, 0.0, 0.5 * m.peak_head_decel_mps2, 30.0),
            (m.t_min_distance_s * 1e3 - 78.0) / 2.0,
            _hinge(m.min_head_wheel_distance_m, 0.05, 1.0, 0.005),
            ((m.crash_over_s or 0.15) * 1e3 - 100.0) / 5.0,
            _hinge(m.peak_belt_force_n, 4000.0, 6000.0, 200.0),
            _hinge(float(r.output(Output.LAP_BELT_FORCE).max()), 0.0, 10_000.0, 500.0),
            _hinge(float(r.output(Output.KNEE_FORCE).max()), 0.0, 8000.0, 500.0),
            _hinge(m.injury.femur_loading_rate_n_per_s or 0.0, *FEMUR_RATE_BAND_N_PER_S, 25.0e3),
            _hinge(float(r.output(Output.NECK_CONDYLE_MOMENT).max()), -1e9, 150.0, 20.0),
            _hinge(float(r.output(Output.CHEST_WHEEL_DISTANCE).min()), 0.03, 1.0, 0.005),
            _hinge(m.peak_bag_pressure_pa, 0.0, 80_000.0, 5000.0),
        ]
    )
    return np.concatenate([res, model_residuals(model, r)]), m, r


def _knob_values(z):
    """``{"group.field": value}`` of the knobs at normalised positions ``z``."""
    return {f"{g}.{n}": float(lo + (hi - lo) * zi) for (g, n, lo, hi), zi in zip(KNOBS, z, strict=True)}


def _residuals_at(z):
    """The residual vector at normalised knobs ``z`` (a picklable worker for the Jacobian's pool)."""
    return residuals(build(get_scenario("thesis-baseline"), z))[0]


def _cost(z):
    res = _residuals_at(z)
    return float(res @ res)


class ParallelJacobian:
    """Residuals and their forward-difference Jacobian, its columns computed in a pool.

    ``least_squares`` evaluates the residuals serially; its Jacobian, one
    run per knob, is what costs, and those runs are independent. A step
    that would leave the unit box goes backward instead. ``func`` must be
    picklable for a process pool (a module-level function).
    """

    def __init__(self, func, pool, step, report=None):
        self.func, self.pool, self.step, self.report = func, pool, step, report
        self.last = None
        self.best = np.inf

    def fun(self, z):
        """The residuals at ``z``; a better point than any before goes to ``report``."""
        f = np.asarray(self.func(z), dtype=float)
        self.last = (np.array(z, dtype=float), f)
        cost = float(f @ f)
        if cost < self.best:
            self.best = cost
            if self.report is not None:
                self.report(cost, z)
        return f

    def __call__(self, z):
        z = np.asarray(z, dtype=float)
        if self.last is not None and np.array_equal(self.last[0], z):
            f0 = self.last[1]
        else:
            f0 = np.asarray(self.func(z), dtype=float)
        h = np.where(z + self.step <= 1.0, self.step, -self.step)
        points = list(z + h[:, None] * np.eye(z.size))
        cols = list(self.pool.map(self.func, points))
        return np.column_stack([(np.asarray(c, dtype=float) - f0) / h[i] for i, c in enumerate(cols)])


def _report(cost, z):
    """Print a better point's knobs (a long search can be stopped and its best point kept)."""
    print("best", round(cost, 2), json.dumps(_knob_values(z)), flush=True)


def main() -> int:
    base = get_scenario("thesis-baseline")
    z0 = np.array([(getattr(getattr(base, g), n) - lo) / (hi - lo) for g, n, lo, hi in KNOBS])
    z0 = np.clip(z0, 0.0, 1.0)
    arg = sys.argv[1] if len(sys.argv) > 1 else "60"
    start = z0
    if arg != "polish":  # a global search first; "polish" starts the local step from the current parameters
        start = differential_evolution(
            _cost,
            [(0.0, 1.0)] * len(KNOBS),
            x0=z0,
            seed=1,
            maxiter=int(arg),
            popsize=8,
            polish=False,
            workers=-1,
            updating="deferred",
            disp=True,
        ).x
    with ProcessPoolExecutor() as pool:
        jac = ParallelJacobian(_residuals_at, pool, 0.03, report=_report)
        sol = least_squares(jac.fun, start, jac=jac, bounds=(0.0, 1.0), max_nfev=100, verbose=2)
    s = build(base, sol.x)
    res, m, r = residuals(s)
    for grp, name, _, _ in KNOBS:
        print(f"{grp}.{name} = {getattr(getattr(s, grp), name):.4g}")
    print("cost", float(res @ res), "residuals", np.round(res, 2).tolist())
    print(json.dumps(m.to_json(), indent=1))
    print("lap", r.output(Output.LAP_BELT_FORCE).max(), "knee", r.output(Output.KNEE_FORCE).max())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
