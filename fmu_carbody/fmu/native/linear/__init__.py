"""The LinearController FMU: any discrete linear controller (docs/design.md §9.2, §10.5).

C: ``linear_fmu.c`` (its hooks); the spec, the resource format and the build API in
:mod:`.spec` (README.md of this folder).
"""

from .spec import (
    CTRL_JSON,
    MODEL_IDENTIFIER,
    RESOURCE,
    LinearTable,
    controller_resource,
    linear_spec,
    read_controller_resource,
)

__all__ = [
    "CTRL_JSON",
    "MODEL_IDENTIFIER",
    "RESOURCE",
    "LinearTable",
    "controller_resource",
    "linear_spec",
    "read_controller_resource",
]
