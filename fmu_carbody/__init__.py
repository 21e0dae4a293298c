"""fmu_carbody: flexible-carbody vertical railway vehicle model (Zhou, Goodall, Ren, Zhang 2009).

One model (:class:`VehicleParameters` → :class:`VerticalVehicle`) feeds the ride analyses,
the FMI 2.0 co-simulation FMU and the Python host.
"""

from .model import Mode, StateSpace, VerticalVehicle
from .parameters import VehicleParameters

__all__ = ["Mode", "StateSpace", "VehicleParameters", "VerticalVehicle"]
__version__ = "0.1.0"
