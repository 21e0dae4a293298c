"""Track irregularity: spectra (``spectra``) and time-series input for the host.

Every spectrum sits behind one small interface, :class:`~fmu_carbody.track.spectra.TrackSpectrum`:
a one-sided spatial PSD S_v(Ω) and, where one exists, a rational shaping filter.
"""

from .spectra import (
    GERMAN_HIGH,
    GERMAN_LOW,
    GermanHighSpeedSpectrum,
    ShapingFilter,
    TrackSpectrum,
    get_spectrum,
    spectrum_names,
)

__all__ = [
    "GERMAN_HIGH",
    "GERMAN_LOW",
    "GermanHighSpeedSpectrum",
    "ShapingFilter",
    "TrackSpectrum",
    "get_spectrum",
    "spectrum_names",
]
