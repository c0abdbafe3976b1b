"""Coarse-grained guidance of traffic: rings and open roads of OVM, IDM or FVDM drivers as sampled-data plants."""

from . import studies as studies, sweep as sweep, waves as waves  # submodules, reached as traffic.sweep etc.
from .car_following import CarFollowingModel
from .design import RoadDesign, design_for_hold
from .fvdm import FVDM
from .idm import IDM
from .limits import HoldLimits, hold_limits
from .open_road import OpenRoad
from .ovm import OVM
from .ring import RingRoad
from .road import H2_CONVENTIONS, Road
from .scenarios import HeadBrake, wave_amplification
from .simulate import InitialOverlapWarning, Simulation, simulate
from .simulated_limit import SimulationHoldLimit, SimulationProbe, simulation_hold_limit
from .verdict import Verdict

__all__ = ["CarFollowingModel", "OVM", "IDM", "FVDM", "Road", "RingRoad", "OpenRoad", "H2_CONVENTIONS",
           "hold_limits", "HoldLimits",
           "simulate", "Simulation", "simulation_hold_limit", "SimulationHoldLimit", "SimulationProbe",
           "Verdict", "InitialOverlapWarning", "design_for_hold", "RoadDesign", "HeadBrake", "wave_amplification"]
