"""The TrackIrregularity FMU: track input of the four wheelsets (docs/design.md §9.1).

C: ``track_model.[ch]`` (the core), ``track_fmu.c`` (its hooks); the spec and build API in
:mod:`.spec` (README.md of this folder).
"""

from .spec import (
    DEFAULT_PERIOD_M,
    MEASURED_CODE,
    MODEL_IDENTIFIER,
    PROFILE_RESOURCE,
    SPECTRUM_CODES,
    TRACK,
    build_track_fmu,
    ensure_track_fmu,
    profile_resource,
    track_spec,
    track_variables,
)

__all__ = [
    "DEFAULT_PERIOD_M",
    "MEASURED_CODE",
    "MODEL_IDENTIFIER",
    "PROFILE_RESOURCE",
    "SPECTRUM_CODES",
    "TRACK",
    "build_track_fmu",
    "ensure_track_fmu",
    "profile_resource",
    "track_spec",
    "track_variables",
]
