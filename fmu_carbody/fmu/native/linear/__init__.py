"""The LinearController FMU: any discrete linear controller (docs/design.md §9.2, §10.5).

C: ``linear_fmu.c`` (its hooks); the spec, the resource format and the build API in
:mod:`.spec` (README.md of this folder).
"""

from .spec import *  # noqa: F403  (the public names of the spec: its __all__)
from .spec import __all__  # noqa: F401
