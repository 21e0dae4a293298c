"""The CarbodyVertical FMU: flexible carbody on two bogies (docs/design.md §7.1-§7.5).

C: ``carbody_model.[ch]`` (the model core), ``carbody_fmu.c`` (its hooks); the spec and
build API in :mod:`.spec` (README.md of this folder).
"""

from .spec import *  # noqa: F403  (the public names of the spec: its __all__)
from .spec import __all__  # noqa: F401
