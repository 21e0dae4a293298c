"""The TrackIrregularity FMU: track input of the four wheelsets (docs/design.md §9.1).

C: ``track_model.[ch]`` (the core), ``track_fmu.c`` (its hooks); the spec and build API in
:mod:`.spec` (README.md of this folder).
"""

from .spec import *  # noqa: F403  (the public names of the spec: its __all__)
from .spec import __all__  # noqa: F401
