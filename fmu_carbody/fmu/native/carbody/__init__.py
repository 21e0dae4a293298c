"""The CarbodyVertical FMU: flexible carbody on two bogies (docs/design.md §7.1-§7.5).

C: ``carbody_model.[ch]`` (the model core), ``carbody_fmu.c`` (its hooks); the spec and
build API in :mod:`.spec` (README.md of this folder).
"""

from .spec import (
    CARBODY,
    CARBODY_FIXED,
    CARBODY_RESOURCE,
    MAX_CARBODY_EQUIPMENT,
    MAX_CARBODY_MODES,
    MAX_CARBODY_STATIONS,
    MODEL_IDENTIFIER,
    build_native_fmu,
    carbody_resource,
    carbody_spec,
    carbody_variables,
    ensure_native_fmu,
)

__all__ = [
    "CARBODY",
    "CARBODY_FIXED",
    "CARBODY_RESOURCE",
    "MAX_CARBODY_EQUIPMENT",
    "MAX_CARBODY_MODES",
    "MAX_CARBODY_STATIONS",
    "MODEL_IDENTIFIER",
    "build_native_fmu",
    "carbody_resource",
    "carbody_spec",
    "carbody_variables",
    "ensure_native_fmu",
]
