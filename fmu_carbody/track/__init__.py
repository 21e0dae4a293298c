"""Track irregularity: spectra, synthesised and measured profiles, wheelset inputs.

Every spectrum sits behind one small interface, :class:`~fmu_carbody.track.spectra.TrackSpectrum`:
a one-sided spatial PSD S_v(Ω) and, where one exists, a rational shaping filter (German, FRA
classes 1–6, Chinese ballastless; :func:`spectrum_names`). Measured profiles can be detrended,
resampled and band-limited (EN 13848-1 bands) and assessed against the spectra
(:mod:`fmu_carbody.track.assessment`).
:func:`synthesise_profile` makes a seeded spatial realisation of a spectrum,
:func:`read_profile` reads a measured one, and :func:`wheelset_inputs` samples either at the
four wheelsets with exact delays (docs/design.md §3.3).
"""

from .profile import (
    EN13848_BANDS,
    TrackProfile,
    WheelsetInputs,
    WheelsetRun,
    band_limit,
    check_profile_length,
    detrend,
    read_profile,
    required_length,
    resample,
    resample_for_run,
    wheelset_inputs,
    write_profile,
)
from .spectra import (
    CHINESE_BALLASTLESS,
    FRA_CLASSES,
    GERMAN_HIGH,
    GERMAN_LOW,
    ChineseBallastlessSpectrum,
    FRASpectrum,
    GermanHighSpeedSpectrum,
    TrackSpectrum,
    get_spectrum,
    spectrum_names,
)
from .synthesis import DEFAULT_MAX_FREQUENCY_HZ, synthesise_inputs, synthesise_profile

__all__ = [
    "CHINESE_BALLASTLESS",
    "DEFAULT_MAX_FREQUENCY_HZ",
    "EN13848_BANDS",
    "FRA_CLASSES",
    "GERMAN_HIGH",
    "GERMAN_LOW",
    "ChineseBallastlessSpectrum",
    "FRASpectrum",
    "GermanHighSpeedSpectrum",
    "TrackProfile",
    "TrackSpectrum",
    "WheelsetInputs",
    "WheelsetRun",
    "band_limit",
    "check_profile_length",
    "detrend",
    "get_spectrum",
    "read_profile",
    "required_length",
    "resample",
    "resample_for_run",
    "spectrum_names",
    "synthesise_inputs",
    "synthesise_profile",
    "wheelset_inputs",
    "write_profile",
]
