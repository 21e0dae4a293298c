"""``documentation/index.html`` of the native CarbodyVertical FMU (FMI 2.0 or 3.0)."""

from __future__ import annotations

from typing import NamedTuple

from ... import __version__
from ..documentation import (
    CONVENTIONS_ITEMS,
    ESTIMATE_SLOPE_HTML,
    STYLE,
    backends_html,
    default_outputs_table,
    fmpy_example_html,
    html_table,
    parameter_tables,
)
from ..interface import INPUTS
from . import toolchain

__all__ = ["render_native_index_html"]


class _VersionText(NamedTuple):
    """The parts of the page that differ between FMI 2.0 and 3.0."""

    v: str  # "2.0" or "3.0"
    filename: str
    fn: str  # function prefix, fmi2 or fmi3
    interp: str  # the input-derivatives paragraph
    status_calls: str
    binary: str
    listed: str  # where the sources are listed
    percent: str  # how messages are formatted
    sequence: str  # the calling sequence of a C host


def _version_text(fmi_version: int) -> _VersionText:
    if fmi_version == 2:
        return _VersionText(
            v="2.0",
            filename="CarbodyVertical.fmu",
            fn="fmi2",
            interp=(
                "<p><b>Input derivatives.</b> <code>canInterpolateInputs</code> is true: "
                "<code>fmi2SetRealInputDerivatives</code> with order 1 on <code>track.z[j]</code> "
                "sets the slope over the coming step, i.e. it writes <code>track.dz[j]</code> "
                "(<code>fmpy.simulate_fmu(..., set_input_derivatives=True)</code> passes the "
                "slope of its input table this way). Derivatives of the other inputs, and orders "
                "above 1, are accepted and do not enter the model (forces are held, the slope is "
                "constant over a step).</p>"
            ),
            status_calls=(
                "<code>fmi2GetBooleanStatus(fmi2Terminated)</code> and the Boolean local "
                "<code>status.terminated</code> read true after a rejected exit-initialisation; "
                "<code>fmi2GetRealStatus(fmi2LastSuccessfulTime)</code> gives the time reached."
            ),
            binary="binaries/linux64/CarbodyVertical.so",
            listed="<code>SourceFiles</code> in modelDescription.xml",
            percent=(
                "Every <code>%</code> in a message is doubled, since FMI 2 hosts treat messages "
                "as printf formats."
            ),
            sequence=(
                "fmi2Instantiate with the GUID of modelDescription.xml, fmi2SetupExperiment, "
                "fmi2EnterInitializationMode, fmi2ExitInitializationMode, per step fmi2SetReal / "
                "fmi2DoStep / fmi2GetReal, then fmi2Terminate and fmi2FreeInstance"
            ),
        )
    return _VersionText(
        v="3.0",
        filename="CarbodyVertical_fmi3.fmu",
        fn="fmi3",
        interp=(
            "<p>FMI 3.0 has no input derivatives: pass the slope over the coming step in "
            "<code>track.dz[j]</code>. The independent variable <code>time</code> "
            "(value reference after the others) reads the instance's current time.</p>"
        ),
        status_calls=(
            "<code>fmi3DoStep</code> never requests event handling and never returns early; "
            "it sets <code>lastSuccessfulTime</code> to the time reached (t + h, or t when the "
            "step was refused). The FMU has no event mode (<code>hasEventMode = false</code>): "
            "<code>fmi3InstantiateCoSimulation</code> with <code>eventModeUsed = true</code> "
            "returns NULL with an error message, as FMI 3.0 requires. The Boolean local "
            "<code>status.terminated</code> reads true after a rejected exit-initialisation."
        ),
        binary="binaries/x86_64-linux/CarbodyVertical.so",
        listed="<code>sources/buildDescription.xml</code>",
        percent="Messages are plain text (FMI 3 hosts do not format them).",
        sequence=(
            "fmi3InstantiateCoSimulation with the instantiationToken of modelDescription.xml, "
            "fmi3EnterInitializationMode, fmi3ExitInitializationMode, per step fmi3SetFloat64 "
            "/ fmi3DoStep / fmi3GetFloat64, then fmi3Terminate and fmi3FreeInstance"
        ),
    )


def _intro_html(t: _VersionText, plats: str) -> str:
    v, listed = t.v, t.listed
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>CarbodyVertical FMU (native, FMI {v})</title>
<style>{STYLE}</style></head><body>
<h1>CarbodyVertical &mdash; native FMI {v} co-simulation FMU</h1>
<p>Vertical dynamics of a railway vehicle with a flexible carbody (free&ndash;free
Euler&ndash;Bernoulli beam, 0&ndash;4 bending modes) on two bogies with primary and secondary
suspensions, after Zhou, Goodall, Ren and Zhang (Proc. IMechE F 223(5), 2009), with actuators
in parallel with the secondary suspensions. Built by fmu_carbody {__version__}: compiled C,
cross-compiled with zig {toolchain.ZIG_VERSION} for {plats}.
The default parameters are a <em>reconstructed</em> set (the paper's Table 1 values were lost),
not the paper's table.</p>

<h2>Requirements</h2>
<p><b>No Python is needed.</b> The binaries depend on the C runtime only (glibc 2.17 or newer on
Linux, macOS 11 or newer, the Windows C runtime). Any FMI {v} co-simulation master loads them:
Dymola, Simulink, Simcenter, OpenModelica/OMSimulator, libcosim/OSP, FMPy or a C/C++ program
(dlopen/LoadLibrary; no LD_PRELOAD). Many instances (up to 4096 at a time per FMU binary)
may live in one process; they share nothing. The FMU sets every byte it uses: FMI 2 hosts whose
<code>allocateMemory</code> does not zero the memory work too.</p>
<p>The FMU carries its C sources in <code>sources/</code> ({listed}):
a tool without a matching binary can compile them (C99, e.g. <code>fmpy compile</code>).</p>

"""


def _parameters_html(t: _VersionText) -> str:
    fn, status_calls = t.fn, t.status_calls
    return f"""<h2>Conventions</h2>
<ul>
{CONVENTIONS_ITEMS}
</ul>

<h2>Parameters (fixed: set them before exitInitializationMode)</h2>
{parameter_tables()}
<p>Invalid parameters (the rules of <code>VehicleParameters</code>: positive masses,
stiffnesses and lengths, non-negative dampings, l<sub>w</sub> &lt; l<sub>b</sub>,
l<sub>b</sub> + l<sub>w</sub> &lt; L/2, damping ratios in [0, 1), positive bending
frequencies; sensor fractions outside [0, 1]; <code>flex.n_modes</code> outside 0..4) make
<code>{fn}ExitInitializationMode</code> return Error with a log message naming the parameter,
its value and the rule. The instance is then terminated: every doStep returns Error until
<code>{fn}Reset</code>, which restores a clean instance. {status_calls}</p>
{ESTIMATE_SLOPE_HTML}

"""


def _inputs_outputs_html() -> str:
    inputs = [(v.name, v.unit, v.description) for v in INPUTS]
    return f"""<h2>Inputs</h2>
{html_table(inputs, ("name", "unit", "meaning"))}

<h2>Outputs</h2>
{default_outputs_table()}
<p>ModelStructure declares the true direct feedthrough of y = C x + D u: carbody
accelerations depend on the actuator forces; bogie accelerations on the actuator forces,
<code>track.dz</code> (primary dampers) and <code>track.z</code> (primary springs);
displacements and velocities on no input.</p>

"""


def _step_semantics_html(t: _VersionText) -> str:
    interp = t.interp
    return f"""<h2>Step semantics</h2>
<p>Over each communication step [t<sub>k</sub>, t<sub>k</sub> + h] the FMU takes the track
under wheelset j as the ramp z<sub>j</sub>(t) = z<sub>j,k</sub> + dz<sub>j,k</sub>
(t &minus; t<sub>k</sub>), with z<sub>j,k</sub> = <code>track.z[j]</code> and
dz<sub>j,k</sub> = <code>track.dz[j]</code> at t<sub>k</sub>; the actuator forces are held.
The linear model is integrated <em>exactly</em> for these inputs: one matrix exponential of
the augmented generator per distinct step size (scaling and squaring with a Pad&eacute;
approximant, Al-Mohy &amp; Higham 2009), cached on the exact bits of h for the last 16
step sizes. Variable communication steps are supported; any h &gt; 0 is stable.</p>
<ul>
<li><b>Chord slope (recommended).</b> dz<sub>k</sub> = (z<sub>k+1</sub> &minus;
z<sub>k</sub>)/h gives the exact response to the piecewise-linear interpolant of the track
samples: second order in h against a smooth track.</li>
<li><b>Instantaneous derivative.</b> dz<sub>k</sub> = &#380;(t<sub>k</sub>) is first order
in h. <b>Zero slope</b> (track.dz never set) holds the track over each step; the FMU warns
once in its log when track.z changes while track.dz stays zero.</li>
<li><b>Slope estimate</b> (<code>track.estimate_slope</code> = true, above): track.dz is
ignored; the slope comes from the last three track.z samples, second order in h.</li>
</ul>
{interp}
<p>Outputs after doStep are the exact continuous outputs at t<sub>k</sub> + h, evaluated with
the end of the input ramp (z<sub>k</sub> + h dz<sub>k</sub>, dz<sub>k</sub>, F<sub>k</sub>).
If the master then sets inputs, outputs with direct feedthrough are re-evaluated with the
inputs as set.</p>

"""


def _statuses_html(t: _VersionText) -> str:
    percent = t.percent
    return f"""<h2>Statuses</h2>
<ul>
<li>A non-finite input, a step size that is not finite and positive, or a step so large that
its exact map leaves the floating-point range: doStep returns <b>Discard</b> with a log
message; the state is left untouched.</li>
<li>A doStep whose <code>currentCommunicationPoint</code> is not the FMU's time &mdash; the
start time, the end of the last successful step, or the time of a restored FMU state, within
16 units in the last place of |t| + h &mdash; returns <b>Error</b> naming both times; nothing
is changed, and a step from the right time continues the run. To step again from an earlier
time, restore an FMU state taken there.</li>
<li>Calls in the wrong state, NULL pointers, instance pointers the FMU does not own (freed,
or an instance of another FMU), unknown value references, writes to outputs and changes of
fixed parameters after initialisation: <b>Error</b> with a log message where there is an
instance to log through; nothing is changed, and no call can crash the host. A call with
several value references is checked in full before anything is applied.</li>
<li>Error and discard messages are always logged; <code>logEvents</code> only with
<code>loggingOn</code>. {percent}</li>
</ul>

"""


def _state_and_use_html(t: _VersionText) -> str:
    v, filename, binary, sequence = t.v, t.filename, t.binary, t.sequence
    return f"""<h2>FMU state</h2>
<p>Get, set, serialise and deserialise continue bit-identically (the state is the exact bits
of the model state, the variables and the flags). Serialised states are a versioned,
checksummed little-endian format (portable between platforms); malformed, truncated or
foreign bytes (another model, build, FMI version or format version) give Error and leave the
instance untouched.</p>

<h2>Use from FMPy</h2>
{fmpy_example_html(filename)}

<h2>Use from a C/C++ host</h2>
<p>Load <code>{binary}</code> (or the binary of your platform) with dlopen/LoadLibrary and
call the FMI {v} functions as usual: {sequence}.
The value references are those of modelDescription.xml. A complete example is
<code>examples/c_host/</code> in fmu_carbody.</p>

{backends_html("native")}
</body></html>
"""


def render_native_index_html(fmi_version: int) -> str:
    """The FMU's HTML documentation: variables, step semantics, statuses, platforms, use."""
    plats = ", ".join(
        f"<code>{p.name}</code>" + (" (universal x86_64 + arm64)" if len(p.targets) > 1 else "")
        for p in toolchain.platforms(fmi_version)
    )
    t = _version_text(fmi_version)
    return (
        _intro_html(t, plats)
        + _parameters_html(t)
        + _inputs_outputs_html()
        + _step_semantics_html(t)
        + _statuses_html(t)
        + _state_and_use_html(t)
    )
