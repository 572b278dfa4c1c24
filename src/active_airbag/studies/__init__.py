"""Envelope studies: thousands of crashes over occupants, seats, pulses and airbags, on Dask.

The pipeline of a study: a study file (:mod:`.spec`) expands into run
points; each point becomes a scenario and a row (:mod:`.rows`); batches of
points run on a Dask cluster (:mod:`.execute`) and their rows stream into
a Parquet dataset (:mod:`.store`); :mod:`.report` draws the envelope.
"""

from .columns import FIGURE_COLUMNS, KEY_COLUMNS
from .execute import StudyOutcome, run_study
from .rows import run_point
from .spec import BUILTIN_STUDIES, CRASH_MODES, RunPoint, StudySpec, apply_point, load_study, study_points
from .store import StudyStore, read_results

__all__ = [
    "BUILTIN_STUDIES",
    "CRASH_MODES",
    "FIGURE_COLUMNS",
    "KEY_COLUMNS",
    "RunPoint",
    "StudyOutcome",
    "StudySpec",
    "StudyStore",
    "apply_point",
    "load_study",
    "read_results",
    "run_point",
    "run_study",
    "study_points",
]
