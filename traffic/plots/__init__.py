"""Figures: they draw results and tables and compute nothing."""

from .paper import (design_figure, gain_profile_figure, human_error_figure, lyapunov_parts_figure, ov_function_figure,
                    sensitivity_figure, wave_figure)
from .runs import time_space, time_velocity, sweep, search_figure
from .studies import (as_they_are_figure, design_front_figure, drivers_figure, hold_designs_figure, penetration_figure,
                      safety_figure, sumo_figure, timing_figure)

__all__ = ["time_space", "time_velocity", "sweep", "search_figure", "design_figure", "sensitivity_figure",
           "human_error_figure", "design_front_figure", "hold_designs_figure", "wave_figure",
           "lyapunov_parts_figure", "ov_function_figure", "gain_profile_figure", "timing_figure",
           "penetration_figure", "drivers_figure", "safety_figure", "sumo_figure", "as_they_are_figure"]
