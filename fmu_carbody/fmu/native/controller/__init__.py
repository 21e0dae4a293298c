"""The SkyhookController FMU: sampled skyhook damping (docs/design.md §9.2).

C: ``controller_fmu.c`` (its hooks); the spec and build API in :mod:`.spec` (README.md of
this folder).
"""

from .spec import *  # noqa: F403  (the public names of the spec: its __all__)
from .spec import __all__  # noqa: F401
