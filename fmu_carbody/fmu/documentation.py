"""``documentation/index.html`` of the pythonfmu CarbodyVertical FMU, rendered from the interface
tables, and the parts the native FMU's documentation shares (docs/design.md §6.1, §7.1)."""

from __future__ import annotations

import html

from .. import __version__
from ..model.vehicle import VerticalVehicle
from .interface import (
    BELOW_ONE,
    ESTIMATE_SLOPE_VARIABLE,
    INPUTS,
    MAX_MODES,
    N_MODES_VARIABLE,
    PARAMETERS,
    POSITIVE_MIN,
    SENSOR_FRACTIONS,
    SENSOR_POSITIONS,
    output_maps,
    parameters_from_values,
)

#: The conventions both FMU variants document (pythonfmu and native), as HTML list items.
CONVENTIONS_ITEMS = """\
<li>SI units throughout (declared in UnitDefinitions). Displacements positive upward; a pitch
angle is positive when the front rises. x is measured from the <em>leading</em> end of the
carbody (0 &le; x &le; L). Wheelsets 1..4 run from leading to trailing; bogie 1 leads.</li>
<li>Array indices are 1-based (structured names, e.g. <code>track.z[1]</code>).</li>
<li>The state starts at rest in static equilibrium with the inputs set before
exitInitializationMode (all zero by default). In initialisation mode the outputs already
show that equilibrium for the parameters and inputs set so far (InitialUnknowns).</li>"""

__all__ = [
    "CONVENTIONS_ITEMS",
    "ESTIMATE_SLOPE_HTML",
    "STYLE",
    "backends_html",
    "fmpy_example_html",
    "html_table",
    "range_text",
    "render_index_html",
]

#: File name of the pythonfmu FMU (fmu/build.py: PYTHONFMU_FMU_NAME).
_PYTHONFMU_FILE = "CarbodyVertical_pythonfmu.fmu"


def html_table(rows, header) -> str:
    """An HTML table of ``rows`` (any values, shown with ``str``) under ``header``, escaped."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "\n".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows
    )
    return f"<table>\n<tr>{head}</tr>\n{body}\n</table>"


#: What ``track.estimate_slope`` does, as both variants document it (docs/design.md §6.2).
ESTIMATE_SLOPE_HTML = """<p><code>track.estimate_slope</code> (Boolean parameter, default false)
is for masters that can set neither <code>track.dz</code> nor input derivatives: the FMU then
ignores <code>track.dz</code> and takes the slope over [t<sub>k</sub>, t<sub>k</sub> + h] as
(p(t<sub>k</sub> + h) &minus; z<sub>k</sub>)/h, p the parabola through the
<code>track.z</code> of the last two successful steps and z<sub>k</sub> (unequal steps
allowed; first step: slope 0, second: the backward chord): second order in h. The samples
are part of the FMU state.</p>"""

#: Sensor positions, calculated parameters and declared ranges, as both variants state them
#: (docs/design.md §6.1).
_SENSORS_HTML = """<p><b>Sensor positions.</b> <code>sensor.fraction[1..3]</code> place the
three acceleration sensors as fractions of <code>carbody.length</code> from the leading end
(defaults 0, 0.5, 1: the ends and the centre), so they stay on the carbody whatever its length.
The positions in metres, <code>sensor.x[1..3]</code> = <code>sensor.fraction[i]</code>
&middot; <code>carbody.length</code>, are calculated parameters: read them after setting the
parameters; they cannot be set. Every parameter means its start value unless the master sets
it, so a tool that writes every start value runs the FMU as one that writes none.</p>
<p><b>Ranges.</b> Each parameter declares the range its rule enforces (<code>min</code>,
<code>max</code>), and a value outside it is refused at exitInitializationMode, used or not (the
frequencies and damping ratios of unused modes too). A bound the rule excludes is declared as
the nearest double inside it: &gt; 0 as <code>min = 5e-324</code>, the smallest positive
double, and &lt; 1 as <code>max = 0.9999999999999999</code>. Rules between parameters
(l<sub>w</sub> &lt; l<sub>b</sub>, l<sub>b</sub> + l<sub>w</sub> &lt; L/2) have no declared
form.</p>"""


def range_text(lo: float | None, hi: float | None) -> str:
    """A declared range [lo, hi] (None: unbounded) in words: "> 0", "≥ 0", "[0, 1)",
    "[0, 1]", "(0, inf]"; the exclusive bounds are POSITIVE_MIN and BELOW_ONE."""
    if lo is None:
        return "" if hi is None else f"≤ {hi:g}"
    if hi is None:
        return "> 0" if lo == POSITIVE_MIN else f"≥ {lo:g}"
    left = "(0" if lo == POSITIVE_MIN else f"[{lo:g}"
    return f"{left}, {'1)' if hi == BELOW_ONE else f'{hi:g}]'}"


def parameter_tables() -> str:
    """The tables of the parameters (with their declared ranges) and of the calculated
    parameters, and what both variants say about them."""
    rows = [
        (p.name, p.unit, f"{p.default:.6g}", range_text(p.minimum, p.maximum), p.description)
        for p in (*PARAMETERS, *SENSOR_FRACTIONS)
    ]
    n_modes = (N_MODES_VARIABLE.name, "(Integer)", "2", f"0..{MAX_MODES}")
    rows.insert(len(PARAMETERS), (*n_modes, N_MODES_VARIABLE.description))
    estimate = ESTIMATE_SLOPE_VARIABLE
    rows.insert(
        len(PARAMETERS) + 1, (estimate.name, "(Boolean)", "false", "", estimate.description)
    )
    calculated = [(v.name, v.unit, v.description) for v in SENSOR_POSITIONS]
    return f"""{html_table(rows, ("name", "unit", "default", "range", "meaning"))}
<p>Calculated parameters (fixed; computed from the parameters, not settable):</p>
{html_table(calculated, ("name", "unit", "meaning"))}
{_SENSORS_HTML}"""


def default_outputs_table() -> str:
    """The table of the outputs (names and order do not depend on the parameters)."""
    _, sensors = parameters_from_values({})
    outputs = [(o.name, o.unit, o.description) for o in output_maps(VerticalVehicle(), sensors)]
    return html_table(outputs, ("name", "unit", "meaning"))


#: The style sheet of every FMU's documentation page.
STYLE = """body{font-family:sans-serif;max-width:60em;margin:auto;line-height:1.4}
table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px;text-align:left}
code,pre{background:#f4f4f4}pre{padding:6px;overflow-x:auto}"""


def fmpy_example_html(filename: str = "CarbodyVertical.fmu") -> str:
    """The documentation's fmpy.simulate_fmu example (a track table with chord slopes)."""
    return f"""<pre>import numpy as np, fmpy
h = 1e-3
t = np.arange(0, 10 + h/2, h)
z = 1e-3 * np.sin(2 * np.pi * 2.0 * t)            # same track under all wheelsets here
dz = np.append(np.diff(z) / h, 0.0)               # chord slope over the coming step
names = [f"track.z[{{j}}]" for j in range(1, 5)] + [f"track.dz[{{j}}]" for j in range(1, 5)]
dtype = [("time", float)] + [(n, float) for n in names]
u = np.array(list(zip(t, *[z] * 4, *[dz] * 4)), dtype=dtype)
res = fmpy.simulate_fmu("{filename}", step_size=h, stop_time=10, input=u,
                        output=["carbody.acc_centre"], start_values={{"flex.n_modes": 2}})</pre>"""


def backends_html(this: str) -> str:
    """The section on the two builds of the model and when to choose each; ``this`` is
    "native" or "python", the build the documentation belongs to."""
    mark = {b: " &larr; <em>this FMU</em>" if b == this else "" for b in ("native", "python")}
    return f"""<h2>Two builds of this model: which to choose</h2>
<p>fmu_carbody builds the same model two ways, with the same variables, value references,
units, defaults and step semantics (the native build is tested against the other to 1e-10):</p>
<ul>
<li><b>Native</b> (the product): <code>CarbodyVertical.fmu</code> (FMI 2.0) and
<code>CarbodyVertical_fmi3.fmu</code> (FMI 3.0), <code>fmu-carbody build [--fmi 3]</code>.
Compiled C: <b>no Python is needed</b> where it runs; binaries for Linux, Windows and macOS
(x86_64 and arm64); the fastest (several times the steps per second of the pythonfmu build
in a Python host, far more in a C host). Choose it for any simulator or C/C++ host, any
platform, and speed.{mark["native"]}</li>
<li><b>pythonfmu</b> (the reference implementation): <code>{_PYTHONFMU_FILE}</code>,
<code>fmu-carbody build --backend python</code>. The package's Python model run by pythonfmu;
FMI 2.0 only, Linux and Windows x86_64 only, and it needs Python 3.10+ with numpy and scipy
in the process that loads it (a C/C++ host must preload libpython). Choose it to check results
against the Python model, or to co-simulate a change made to the Python model before it is
carried into C.{mark["python"]}</li>
</ul>"""


def render_index_html() -> str:
    """The FMU's HTML documentation: variables with units, step semantics and host usage."""
    return (
        _intro_html()
        + _interface_html()
        + _step_semantics_html()
        + _use_from_fmpy_html()
        + _use_from_hosts_html()
    )


def _intro_html() -> str:
    """The page head and what the FMU is."""
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>CarbodyVertical FMU (pythonfmu)</title>
<style>{STYLE}</style></head><body>
<h1>CarbodyVertical &mdash; FMI 2.0 co-simulation FMU (pythonfmu build)</h1>
<p>Vertical dynamics of a railway vehicle with a flexible carbody (free&ndash;free
Euler&ndash;Bernoulli beam, 0&ndash;4 bending modes) on two bogies with primary and secondary
suspensions, after Zhou, Goodall, Ren and Zhang (Proc. IMechE F 223(5), 2009), with actuators
in parallel with the secondary suspensions. Built by fmu_carbody {__version__} with pythonfmu:
the reference build of the model (see below for the native build, the product).
The default parameters are a <em>reconstructed</em> set (the paper's Table 1 values were lost),
not the paper's table.</p>
"""


def _interface_html() -> str:
    """The backends, conventions, parameters, inputs and outputs (from the interface tables)."""
    inputs = [(v.name, v.unit, v.description) for v in INPUTS]
    return f"""
{backends_html("python")}

<h2>Conventions</h2>
<ul>
{CONVENTIONS_ITEMS}
</ul>

<h2>Parameters (fixed: set them before exitInitializationMode)</h2>
{parameter_tables()}
<p>Invalid parameters (the rules of <code>VehicleParameters</code>: positive masses,
stiffnesses and lengths, l<sub>w</sub> &lt; l<sub>b</sub>, l<sub>b</sub> + l<sub>w</sub> &lt;
L/2, damping ratios in [0, 1), positive bending frequencies; sensor fractions outside [0, 1];
<code>flex.n_modes</code> outside 0..4) make <b>fmi2ExitInitializationMode return
fmi2Error</b>, with a log message naming the parameter and the rule it breaks. The instance is
then terminated (<code>status.terminated</code> reads true, doStep returns fmi2Discard);
<code>fmi2Reset</code> restores a clean instance.</p>
{ESTIMATE_SLOPE_HTML}

<h2>Inputs</h2>
{html_table(inputs, ("name", "unit", "meaning"))}

<h2>Outputs</h2>
{default_outputs_table()}
<p>ModelStructure declares the true direct feedthrough, computed from the output maps
y = C x + D u: carbody accelerations depend on the actuator forces; bogie accelerations on
the actuator forces, <code>track.dz</code> (primary dampers) and <code>track.z</code>
(primary springs); displacements and velocities on no input.</p>

"""


def _step_semantics_html() -> str:
    """How a step treats its inputs: the ramp, the slope options, statuses, FMU states."""
    return """<h2>Step semantics</h2>
<p>Over each communication step [t<sub>k</sub>, t<sub>k</sub> + h] the FMU takes the track
under wheelset j as the ramp z<sub>j</sub>(t) = z<sub>j,k</sub> + dz<sub>j,k</sub>
(t &minus; t<sub>k</sub>), with z<sub>j,k</sub> = <code>track.z[j]</code> and
dz<sub>j,k</sub> = <code>track.dz[j]</code> at t<sub>k</sub>, so that
&#380;<sub>j</sub> = dz<sub>j,k</sub>; the actuator forces are held. The linear model is
integrated <em>exactly</em> for these inputs (one augmented matrix exponential per distinct
step size, cached: variable communication steps are supported and cost nothing after the first
step of each size; any h &gt; 0 is stable).</p>
<ul>
<li><b>Chord slope (recommended).</b> A master that passes
dz<sub>k</sub> = (z<sub>k+1</sub> &minus; z<sub>k</sub>)/h gets the exact response to the
piecewise-linear interpolant of its track samples: the error against a smooth track is
<b>second order</b> in h (about 0.02 % in amplitude at 7.9 Hz and h = 1 ms).</li>
<li><b>Instantaneous derivative.</b> A master that passes &#380;(t<sub>k</sub>) holds the
velocity over the step, so the primary dampers see a half-step lag: <b>first order</b> in h
(about 1.3 % at 7.9 Hz and h = 1 ms).</li>
<li><b>Input derivatives</b> (canInterpolateInputs): fmi2SetRealInputDerivatives with order 1
on <code>track.z[j]</code> sets <code>track.dz[j]</code>, the slope over the coming step; it
stays until set again. Derivatives of the held inputs and orders above 1 are ignored.
<code>fmpy.simulate_fmu(..., set_input_derivatives=True)</code> passes the slope of the table
segment that ends at t<sub>k</sub>: first order.</li>
<li><b>Neither.</b> With <code>track.dz</code> left at 0 the track stands still within each
step and the bogie accelerations come out too low (about 30 % at 200 km/h); the FMU logs one
warning when <code>track.z</code> changes while <code>track.dz</code> stays 0.</li>
</ul>
<p>Outputs after doStep are the exact continuous outputs at t<sub>k</sub> + h, evaluated with
the end of the input ramp (z<sub>k</sub> + h dz<sub>k</sub>, dz<sub>k</sub>, F<sub>k</sub>).
If the master then sets inputs, outputs with direct feedthrough are re-evaluated with the
inputs as set.</p>
<p>Non-finite inputs or a non-positive step size make doStep return fmi2Discard with a log
message; the state is left untouched. So does a <code>currentCommunicationPoint</code> that is
not the FMU's time (the start time, the end of the last successful step or the time of a
restored FMU state, within 16 units in the last place of |t| + h): the message names both
times (the native FMU answers fmi2Error; pythonfmu's C layer cannot). Step sizes that differ
from a cached one by a few units in the last place of t (masters that difference their
communication times) reuse its maps.</p>
<p>FMU state get/set and serialisation (canGetAndSetFMUstate, canSerializeFMUstate) include
the internal state vector and the outputs as the instance reads them at that moment. Bytes
that are not a serialised state make fmi2DeSerializeFMUstate return fmi2Error; a state that
cannot be applied whole makes fmi2SetFMUstate return fmi2Error; in both cases the instance is
left exactly as it was and the log says why.</p>

"""


def _use_from_fmpy_html() -> str:
    """What the FMU needs, and its use from fmpy."""
    return f"""<h2>Requirements</h2>
<p>Python 3.10+ with numpy and scipy in the process that loads the FMU. The model code travels
in <code>resources/</code> under module names unique to each build; fmu_carbody itself need
not be installed.</p>

<h2>Use from fmpy</h2>
{fmpy_example_html(_PYTHONFMU_FILE)}
<p>fmpy interpolates an input table linearly between rows; for chord slopes pass the slope of
the interval that <em>starts</em> at each row, as above, or drive
<code>fmpy.fmi2.FMU2Slave</code> step by step.</p>

"""


def _use_from_hosts_html() -> str:
    """Its use from libcosim and from a C/C++ host."""
    return f"""<h2>Use from libcosim (libcosimpy)</h2>
<pre>from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave
h = 1e-3
ex = CosimExecution.from_step_size(step_size=round(h * 1e9))   # nanoseconds
car = ex.add_local_slave(CosimLocalSlave(fmu_path="{_PYTHONFMU_FILE}", instance_name="car"))
inputs = CosimManipulator.create_override(); ex.add_manipulator(inputs)
outputs = CosimObserver.create_last_value(); ex.add_observer(outputs)
for k in range(1000):
    inputs.slave_real_values(car, vr_track, z_and_dz_at_step_k)   # value references
    ex.step(1)
    acc = outputs.last_real_values(car, vr_acc)</pre>
<p>Value references are those of modelDescription.xml. libcosim loads the FMU in the
Python process that runs libcosimpy, so numpy and scipy must be importable there.</p>

<h2>Use from a C/C++ host</h2>
<p>The binary <code>binaries/linux64/CarbodyVertical.so</code> is a small native wrapper that
adds the FMI statuses and input derivatives above and loads pythonfmu's library beside it
(<code>CarbodyVertical_pythonfmu.so</code>), which embeds a Python interpreter but is <b>not
linked against libpython</b>. A non-Python host
must make libpython loadable before it dlopens the FMU, with global symbol visibility, e.g.</p>
<pre>PYLIB=$(python3 -c "import sysconfig as s, os; print(os.path.join(
    s.get_config_var('LIBDIR'), s.get_config_var('LDLIBRARY')))")
LD_PRELOAD=$PYLIB ./host</pre>
<p>or <code>dlopen("libpython3.X.so", RTLD_NOW | RTLD_GLOBAL)</code> before loading the FMU.
Use the same Python whose numpy and scipy should be used (set <code>PYTHONHOME</code> /
<code>PYTHONPATH</code> if it is a virtual environment). Then call the FMI 2.0 functions as
usual: fmi2Instantiate with the resource location <code>file:///path/to/resources</code>,
fmi2SetupExperiment, fmi2EnterInitializationMode, fmi2ExitInitializationMode, per step
fmi2SetReal / fmi2DoStep / fmi2GetReal, then fmi2Terminate and fmi2FreeInstance.</p>
<p>pythonfmu does not implement fmi2GetStatus: a host learns that an instance is terminated
from the fmi2Error of exitInitializationMode, the fmi2Discard of doStep, the logged message,
and the Boolean local variable <code>status.terminated</code> (fmi2GetBoolean), which stays
true until fmi2Reset.</p>
</body></html>
"""
