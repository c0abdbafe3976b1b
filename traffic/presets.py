"""Rings of real experiments: Sugiyama's and Stern's, each with its source."""

from __future__ import annotations

from dataclasses import dataclass, field

from sampledata.errors import InvalidValueError

from .car_following import CarFollowingModel
from .idm import IDM
from .ring import RingRoad

__all__ = ["Preset", "PRESETS", "preset"]


@dataclass(frozen=True)
class Preset:
    """A ring of a real experiment: its size, its drivers' model and where it is described.

    Attributes
    ----------
    name : str
    n : int
        Vehicles.
    length : float
        Circumference (m).
    model : car-following model
        The human drivers (IDM with Treiber's parameters as Flow uses them).
    guided : int
        The guided vehicle (the experiment's automated one).
    source : str
        The experiment's publication.
    """

    name: str
    n: int
    length: float
    model: CarFollowingModel = field(default_factory=IDM)
    guided: int = 1
    source: str = ""

    def road(self, model: CarFollowingModel | None = None, guidance: str = "acceleration", *,
             action_step: float | None = None) -> RingRoad:
        """The experiment's ring.

        Parameters
        ----------
        model : car-following model, optional
            Other drivers instead of the preset's.
        guidance : {"acceleration", "velocity"}, optional
        action_step : float, optional
            The human drivers' decision interval (s; :class:`~traffic.road.Road`).

        Returns
        -------
        RingRoad
        """
        return RingRoad(self.n, self.length, self.model if model is None else model, guidance, self.guided,
                        action_step=action_step)


#: The presets, by name.
PRESETS = {
    "sugiyama": Preset("sugiyama", 22, 230.0, source=(
        "Sugiyama et al. (2008), Traffic jams without bottlenecks: experimental evidence for the physical mechanism "
        "of the formation of a jam, New J. Phys. 10, 033001: 22 cars on a 230 m circuit")),
    "stern": Preset("stern", 22, 260.0, source=(
        "Stern et al. (2018), Dissipation of stop-and-go waves via control of autonomous vehicles: field "
        "experiments, Transp. Res. C 89, 205-221: 22 vehicles, one of them automated, on a ring of about 260 m")),
}


def preset(name: str) -> Preset:
    """A preset by name (:data:`PRESETS`).

    Parameters
    ----------
    name : {"sugiyama", "stern"}

    Returns
    -------
    Preset
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise InvalidValueError(f"preset must be one of {sorted(PRESETS)}; got {name!r}") from None
