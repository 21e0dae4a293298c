"""Optional model hooks (docs/design.md §7.4): a native model defines only the hooks it uses,
its spec lists them, and every other hook takes the default of common/model_defaults.c. The
empty benchmark FMU defines model_do_step alone and still behaves as an FMU."""

from __future__ import annotations

import re
from pathlib import Path

import fmpy
import pytest
from fmpy.fmi1 import FMICallException

from fmu_carbody.fmu.native import CARBODY, package
from fmu_carbody.fmu.native.controller import SKYHOOK
from fmu_carbody.fmu.native.track import TRACK

from .fmu_driver import Slave, status
from .native_support import Slave3

ROOT = Path(__file__).resolve().parent.parent
EMPTY_C = ROOT / "benchmarks" / "native_empty.c"
INPUTS = [f"u{i}" for i in range(1, 9)]
OUTPUTS = ["y1", "y2", "y3"]
#: Every hook of common/fmu_base.h: the optional ones and model_do_step.
ALL_HOOKS = {*package.OPTIONAL_HOOKS, "model_do_step"}
STATE_HOOKS = {"model_snapshot_size", "model_save", "model_check", "model_load"}


def _empty_variables():
    inputs = [package.NativeVariable(n, "Real", "input", start=0.0) for n in INPUTS]
    return inputs + [package.NativeVariable(n, "Real", "output") for n in OUTPUTS]


#: The empty FMU of benchmarks/bench_fmu.py (EMPTY_NATIVE), under a test's own identifier.
EMPTY = package.NativeFmuSpec(
    model_identifier="HooksEmpty",
    model_sources=(EMPTY_C.name,),
    model_headers=(),
    variables=_empty_variables,
    description="an FMU whose hooks are the defaults but model_do_step",
    documentation=lambda v: "<html><body>empty</body></html>",
    shaping=(EMPTY_C,),
    model_dir=EMPTY_C.parent,
    can_interpolate_inputs=False,
)


def defined_hooks(c_files) -> set[str]:
    """The model hooks the C files define (function definitions at file scope), as spec names:
    the four FMU-state hooks as ``model_state``."""
    found = set()
    for path in c_files:
        text = Path(path).read_text(encoding="utf-8")
        found |= set(
            re.findall(r"^[a-z_][\w ]*?\*?\b(model_\w+)\([^;]*?\)\s*\{", text, re.M | re.S)
        )
    if found & STATE_HOOKS:
        assert found >= STATE_HOOKS, f"state hooks go together: {sorted(found & STATE_HOOKS)}"
        found = (found - STATE_HOOKS) | {"model_state"}
    return found


@pytest.mark.parametrize("spec", [CARBODY, TRACK, SKYHOOK], ids=lambda s: s.model_identifier)
def test_each_spec_lists_exactly_the_hooks_its_c_defines(spec):
    own = [spec.path(n) for n in spec.model_sources if spec.path(n).parent == spec.model_dir]
    defined = defined_hooks(own)
    assert defined <= ALL_HOOKS and "model_do_step" in defined
    assert defined - {"model_do_step"} == set(spec.hooks)
    header = package.variables_header(spec)
    selected = set(re.findall(r"#define FMU_HAS_(MODEL_\w+) 1", header))
    assert selected == {h.upper() for h in spec.hooks}
    # The defaults exist for every optional hook, each behind its own FMU_HAS_ guard.
    defaults = (package.COMMON_DIR / "model_defaults.c").read_text(encoding="utf-8")
    guards = set(re.findall(r"#ifndef FMU_HAS_(MODEL_\w+)", defaults))
    assert guards == {h.upper() for h in package.OPTIONAL_HOOKS}


def test_the_empty_fmu_defines_model_do_step_alone():
    assert defined_hooks([EMPTY_C]) == {"model_do_step"}


@pytest.fixture(scope="module", params=[2, 3])
def empty_fmu(request, fmu_cache):
    v = request.param
    platform = fmpy.platform if v == 2 else fmpy.platform_tuple
    return v, package.ensure(EMPTY, v, fmu_cache, platform_names=[platform])


def test_a_model_of_default_hooks_runs_as_an_fmu(empty_fmu):
    """Defaults: exit-initialisation accepts, doStep is the model's, every variable reads its
    stored value, the FMU state (values, time) round-trips through its serialisation, and
    input and output derivatives answer Error with the rule."""
    v, path = empty_fmu
    s = (Slave if v == 2 else Slave3)(path, name="empty")
    try:
        values = [0.5 * i - 1.0 for i in range(len(INPUTS))]
        s.set(dict(zip(INPUTS, values, strict=True)))
        assert s.get(INPUTS) == values and s.get(OUTPUTS) == [0.0, 0.0, 0.0]
        f = s.fmu
        get, put, free = (
            (f.getFMUstate, f.setFMUstate, f.freeFMUstate)
            if v == 2
            else (f.getFMUState, f.setFMUState, f.freeFMUState)
        )
        state = get()
        blob = f.serializeFMUstate(state) if v == 2 else f.serializeFMUState(state)
        f.doStep(0.0, 0.25)
        s.set(dict.fromkeys(INPUTS, 7.0))
        restored = f.deSerializeFMUstate(blob) if v == 2 else f.deserializeFMUState(blob)
        put(restored)
        assert s.get(INPUTS) == values
        assert status(s.fmu.doStep, 0.0, 0.25) == 0  # the time is the state's, 0
        if v == 2:
            got = status(s.fmu.setRealInputDerivatives, [0], [1], [1.0])
            assert got == 3 and "input derivatives are not used" in s.errors()[-1]
            got = status(s.fmu.getRealOutputDerivatives, [8], [1])
        else:
            got = status(s.fmu.getOutputDerivatives, [8], [1])
        assert got == 3 and "not provided" in s.errors()[-1], s.errors()
        for st in (state, restored):
            free(st)
    finally:
        try:
            s.close()
        except FMICallException:
            pass


def test_a_spec_refuses_unknown_hooks_and_capabilities_without_their_hook():
    base = dict(
        model_identifier="X",
        model_sources=(),
        model_headers=(),
        variables=list,
        description="",
        documentation=str,
    )
    with pytest.raises(ValueError, match=r"hooks \['model_step'\]: not optional model hooks"):
        package.NativeFmuSpec(**base, hooks=("model_step",), can_interpolate_inputs=False)
    with pytest.raises(ValueError, match="can_interpolate_inputs needs the hook model_set_input"):
        package.NativeFmuSpec(**base)
    with pytest.raises(ValueError, match="max_output_derivative_order = 1 needs the hook"):
        package.NativeFmuSpec(**base, can_interpolate_inputs=False, max_output_derivative_order=1)
    ok = package.NativeFmuSpec(**base, can_interpolate_inputs=False)
    assert package.guid(ok) != package.guid(
        package.NativeFmuSpec(**base, can_interpolate_inputs=False, hooks=("model_get",))
    ), "the hooks are part of the instantiation token"
