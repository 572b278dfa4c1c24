"""The monitored loop when the occupant is not the one the car's estimator assumes.

The fault campaign builds each crash's estimator on the crash's own occupant.
Here the plant's occupant has 10 % more torso mass, or 10 % more head mass,
than the estimator's (the car's occupant class), on four crashes, fault-free
and with four faults at 37 ms; it prints each run and how many miss the
campaign's target (no strike through the bag that the conventional airbag
does not have, HIC36 at most 1.05x the conventional airbag's on the same
occupant). docs/faults.md, "The campaign".

    python tools/fault_mismatch.py [--stop-margin-mm 10]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import NoReturn

from active_airbag.constants import GRAVITY_MPS2 as G
from active_airbag.controllers.monitor import MonitorParams
from active_airbag.controllers.strategies import OutputSwitching
from active_airbag.crash import CrashModel
from active_airbag.crash.sensors import FaultParams
from active_airbag.errors import AirbagError
from active_airbag.estimation.ekf import estimator_setup
from active_airbag.evaluation import summarize
from active_airbag.loop.dual import DualInputLoop
from active_airbag.reference import CausalReference, ReferenceDesign
from active_airbag.scenarios import get_scenario
from active_airbag.studies.faults import HIC_TOLERANCE, campaign_studies
from active_airbag.studies.spec import apply_point, with_controllers

CRASHES = [("hiii-95m", "rear", 64), ("hiii-95m", "forward", 64), ("hiii-5f", "rear", 40), ("hiii-50m", "mid", 56)]
FAULTS = [
    None,
    ("vent_stuck_open", 5.0),
    ("vent_stuck_closed", 0.0),
    ("inflator_weak", 0.5),
    ("sensor_bias", 10 * G),
]
ONSET_S = 0.037


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2, as the airbag command
        self.exit(2, f"{self.prog}: error: {message}\n")


def main() -> None:
    parser = _Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-margin-mm", type=float, default=MonitorParams().stop_margin_m * 1e3)
    monitor = MonitorParams(stop_margin_m=parser.parse_args().stop_margin_mm / 1e3)
    spec = with_controllers(campaign_studies(corners=False)["baseline"])  # the campaign's own design
    assert spec.controllers is not None
    source = CausalReference(design=ReferenceDesign(start_at_contact=spec.start_at_contact))
    runs = failing = 0
    for occupant, seat, speed in CRASHES:
        nominal = apply_point(
            get_scenario("frontal-barrier"), {"occupant": occupant, "seat": seat, "impact_speed_kmh": speed}
        )
        estimator = estimator_setup(CrashModel(nominal), nominal.sensors)
        o = nominal.occupant
        for label, off in [
            ("torso +10 %", dataclasses.replace(o, torso_mass_kg=1.1 * o.torso_mass_kg)),
            ("head +10 %", dataclasses.replace(o, head_mass_kg=1.1 * o.head_mass_kg)),
        ]:
            plant = dataclasses.replace(nominal, occupant=off)
            conventional = summarize(CrashModel(plant).simulate())
            for fault in FAULTS:
                scenario = plant
                if fault is not None:
                    scenario = dataclasses.replace(
                        plant, fault=FaultParams(kind=fault[0], magnitude=fault[1], onset_s=ONSET_S)
                    )
                model = CrashModel(scenario)
                reference = source.reference(model, model.simulate())
                loop = DualInputLoop(
                    *spec.controllers,
                    OutputSwitching(spec.dead_zone_mps2),
                    reference,
                    model.info.vent_reference_m2,
                    actuators=scenario.actuators,
                    monitor=monitor,
                    estimator=estimator,
                )
                run = summarize(model.simulate(controller=loop))
                strike = run.wheel_contact or (run.injury.bottoming_out and not conventional.injury.bottoming_out)
                ok = not strike and run.hic36 <= HIC_TOLERANCE * conventional.hic36
                runs, failing = runs + 1, failing + (not ok)
                print(
                    f"{occupant} {seat} {speed} km/h, {label}, {fault[0] if fault else 'no fault'}: "
                    f"HIC36 {run.hic36:.0f} (conventional {conventional.hic36:.0f}), "
                    f"closest {run.min_head_wheel_distance_m * 1e3:.1f} mm, {loop.fallback or 'no fallback'}"
                    f"{', bottomed out' if run.injury.bottoming_out else ''}"
                    f"{'' if ok else '  FAILS'}"
                )
    print(f"{failing} of {runs} runs miss the target")


if __name__ == "__main__":
    try:
        main()
    except AirbagError as exc:
        print(f"fault_mismatch: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
