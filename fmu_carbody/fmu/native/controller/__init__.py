"""The SkyhookController FMU: sampled skyhook damping (docs/design.md §9.2).

C: ``controller_fmu.c`` (its hooks); the spec and build API in :mod:`.spec` (README.md of
this folder).
"""

from .spec import (
    DEFAULT_FORCE_LIMIT,
    DEFAULT_GAIN,
    MODEL_IDENTIFIER,
    SKYHOOK,
    build_skyhook_fmu,
    ensure_skyhook_fmu,
    skyhook_variables,
)

__all__ = [
    "DEFAULT_FORCE_LIMIT",
    "DEFAULT_GAIN",
    "MODEL_IDENTIFIER",
    "SKYHOOK",
    "build_skyhook_fmu",
    "ensure_skyhook_fmu",
    "skyhook_variables",
]
