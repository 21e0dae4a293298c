"""``documentation/index.html`` of the system FMUs (TrackIrregularity, SkyhookController,
LinearController): the variable table of a spec plus the FMU's own explanation
(docs/design.md §9)."""

from __future__ import annotations

import html

from ... import __version__
from ..documentation import STYLE, html_table, range_text
from . import toolchain
from .package import NativeVariable

__all__ = ["render_system_index_html"]


def render_system_index_html(
    title: str,
    variables: list[NativeVariable],
    fmi_version: int,
    body_html: str,
) -> str:
    """One page: title, the explanation ``body_html``, variables by causality (parameters with
    their declared ranges), platforms."""
    groups = []
    for causality, heading in (
        ("parameter", "Parameters (fixed: set before exit-initialisation)"),
        ("input", "Inputs"),
        ("output", "Outputs"),
    ):
        ranged = causality == "parameter"
        rows = [
            (
                v.name,
                v.unit or f"({v.type})",
                "" if v.start is None else (f"{v.start:.10g}" if v.type == "Real" else v.start),
                *([range_text(v.minimum, v.maximum)] if ranged else []),
                v.description,
            )
            for v in variables
            if v.causality == causality
        ]
        header = ("name", "unit", "default", *(["range"] if ranged else []), "description")
        if rows:
            groups.append(f"<h2>{html.escape(heading)}</h2>\n" + html_table(rows, header))
    plats = ", ".join(f"<code>{p.name}</code>" for p in toolchain.platforms(fmi_version))
    v = "2.0" if fmi_version == 2 else "3.0"
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>{STYLE}</style></head><body>
<h1>{html.escape(title)} (FMI {v} co-simulation, native C)</h1>
{body_html}
{"".join(groups)}
<h2>Build</h2>
<p>fmu_carbody {__version__}; compiled C without Python, binaries for {plats}; the C sources
are in <code>sources/</code>. Error messages name the parameter, its value and the rule it
breaks; invalid parameters give Error from exit-initialisation. A doStep must start at the
FMU's time (the start time, the end of the last step or the time of a restored FMU state,
within 16 units in the last place of |t| + h): another communication point gives Error naming
both times and changes nothing. NULL, freed or foreign instance pointers (an instance of
another FMU) give Error and are never dereferenced; FMI 2 hosts whose
<code>allocateMemory</code> does not zero memory work too. FMI 3: no event mode, so
<code>eventModeUsed = true</code> is refused at instantiation.</p>
</body></html>
"""
