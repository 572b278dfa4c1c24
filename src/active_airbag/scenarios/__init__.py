"""Named crash scenarios and their TOML files."""

from .registry import DEFAULT_SCENARIO, get_scenario, register, scenario_keys

__all__ = ["DEFAULT_SCENARIO", "get_scenario", "register", "scenario_keys"]
from .toml_io import design_scenario, load_scenario, resolve_scenario, scenario_to_toml, write_scenario

__all__ += ["design_scenario", "load_scenario", "resolve_scenario", "scenario_to_toml", "write_scenario"]
