"""Study specifications: parsing, resolution of points, and the promised errors for bad ones."""

import copy

import pytest

from fmu_carbody.analysis.ride import with_field
from fmu_carbody.model.parameters import VehicleParameters
from fmu_carbody.study import StudySpecError, load_spec, parse_spec

GOOD = {
    "study": {"kind": "analytic", "design": "grid", "positions": [0.0, 12.25]},
    "base": {"primary_damping": 30e3, "speed_kmh": 250.0},
    "factors": {
        "bending_frequency": {"range": [6.0, 12.0], "count": 4},
        "bending_damping": {"values": [0.01, 0.03]},
        "secondary_stiffness": {"values": [3e5, 5e5]},
        "track": {"values": ["german_high", "german_low"]},
    },
}


def _with(path, value):
    data = copy.deepcopy(GOOD)
    *head, last = path
    node = data
    for k in head:
        node = node.setdefault(k, {})
    if value is _DELETE:
        del node[last]
    else:
        node[last] = value
    return data


_DELETE = object()


def test_good_spec_and_point_resolution():
    spec = parse_spec(GOOD)
    assert len(spec.points) == 4 * 2 * 2 * 2
    point = spec.points[13]
    inputs = spec.resolve(point)
    expect = with_field(
        with_field(
            VehicleParameters(
                primary_damping=30e3, secondary_stiffness=point["secondary_stiffness"]
            ),
            "bending_frequency",
            point["bending_frequency"],
        ),
        "bending_damping",
        point["bending_damping"],
    )
    assert inputs["params"] == expect
    assert inputs["speed_kmh"] == 250.0 and inputs["track"] == point["track"]
    assert spec.fingerprint() == parse_spec(copy.deepcopy(GOOD)).fingerprint()
    assert spec.fingerprint() != parse_spec(_with(("study", "positions"), [0.0])).fingerprint()
    # Run settings are not part of the study's identity.
    assert spec.fingerprint() == parse_spec(_with(("study", "chunk_size"), 7)).fingerprint()


def test_load_spec_reads_toml(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        '[study]\ndesign = "lhs"\nsamples = 8\npositions = [12.25]\n'
        "[factors.speed_kmh]\nrange = [100.0, 300.0]\n",
        encoding="utf-8",
    )
    spec = load_spec(path)
    assert spec.name == "s" and len(spec.points) == 8
    path.write_text("[study\n", encoding="utf-8")
    with pytest.raises(StudySpecError, match="not valid TOML"):
        load_spec(path)


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        # unknown keys and fields
        (("studdy",), {}, r"studdy: unknown key; valid keys are base, cosim, factors, study"),
        (("study", "desing"), "grid", r"study\.desing: unknown key"),
        (
            ("factors", "bending_stifness"),
            {"values": [1.0]},
            r"factors\.bending_stifness: unknown factor",
        ),
        (
            ("factors", "bending_frequencies"),
            {"values": [1.0]},
            r"bending_frequency/bending_damping",
        ),
        (("factors", "speed_kmh"), {"valuez": [1.0]}, r"factors\.speed_kmh\.valuez: unknown key"),
        (("base", "carbody_mas"), 3e4, r"base\.carbody_mas: unknown key"),
        # empty ranges and lists
        (
            ("factors", "bending_frequency"),
            {"range": [8.0, 8.0], "count": 3},
            r"\[8, 8\] is empty: need low < high",
        ),
        (("factors", "bending_frequency"), {"range": [9.0, 8.0], "count": 3}, r"is empty"),
        (
            ("factors", "bending_damping"),
            {"values": []},
            r"factors\.bending_damping\.values: must be a non-empty list",
        ),
        # wrong types
        (
            ("factors", "bending_frequency"),
            {"range": [6.0, "12"], "count": 3},
            r"'12' must be a finite number",
        ),
        (
            ("factors", "bending_frequency"),
            {"range": [6.0, 12.0], "count": 2.5},
            r"count: 2\.5 must be an integer",
        ),
        (("factors", "bending_damping"), {"values": [0.01, True]}, r"True must be a finite number"),
        (("study", "positions"), "12.25", r"study\.positions: needs a non-empty list"),
        (
            ("study", "kind"),
            "montecarlo",
            r"study\.kind: 'montecarlo': choose one of analytic, cosim",
        ),
        (("study", "design"), "random", r"study\.design: 'random'"),
        (
            ("study", "indices"),
            ["sperling", "wz_iso"],
            r"'wz_iso': not an index of a analytic study",
        ),
        (
            ("factors", "track"),
            {"values": ["german_high", "fra6"]},
            r"'fra6': unknown track spectrum",
        ),
        (("base", "primary_damping"), "lots", r"primary_damping.*must be a number"),
        # impossible vehicles, anywhere in the design
        (
            ("factors", "bending_damping"),
            {"values": [0.01, 1.2]},
            r"design point 4 \(bending_frequency=6, bending_damping=1\.2, .*\): impossible "
            r"vehicle: bending_damping_ratios\[0\] = 1\.2: damping ratio must lie in \[0, 1\)",
        ),
        (
            ("factors", "secondary_stiffness"),
            {"values": [3e5, -1.0]},
            r"impossible vehicle: secondary_stiffness = -1\.0: must be positive",
        ),
        (
            ("base", "half_wheelbase"),
            9.0,
            r"half_wheelbase = 9\.0: must be smaller than bogie_half_spacing",
        ),
        (
            ("study", "positions"),
            [0.0, 30.0],
            r"x = 30 m lies outside the carbody of design point 0",
        ),
        (("base", "speed_kmh"), -5.0, r"speed_kmh = -5\.0: must be positive"),
        # designs
        (("factors", "bending_frequency"), {"range": [6.0, 12.0]}, r"a grid range needs count"),
        (
            ("factors", "bending_frequency"),
            {"distribution": "normal", "mean": 8.0, "std": 1.0},
            r"a grid needs values or a range with a count",
        ),
        (("study", "samples"), 10, r"study\.samples: a grid has no samples"),
        (
            ("factors", "speed_kmh"),
            {"values": [200.0]},
            r"factors\.speed_kmh: is also set in \[base\]",
        ),
        # analytic vs cosim
        (("factors", "seed"), {"values": [1, 2]}, r"the track seed belongs to cosim studies"),
        (("cosim",), {"duration_s": 30.0}, r"cosim: the \[cosim\] table belongs to kind = 'cosim'"),
    ],
)
def test_bad_specs_are_refused_with_key_and_reason(path, value, match):
    with pytest.raises(StudySpecError, match=match):
        parse_spec(_with(path, value), source="s.toml")


def _sampled(**study):
    return {
        "study": {"design": "sobol", "positions": [12.25], "samples": 8, **study},
        "factors": {
            "bending_frequency": {"range": [6.0, 12.0]},
            "speed_kmh": {"range": [100.0, 300.0]},
        },
    }


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (_sampled(samples=12), r"12: Sobol \(Saltelli\) sampling needs a power of 2"),
        (
            {**_sampled(), "factors": {"track": {"values": ["german_high", "german_low"]}}},
            r"Sobol indices need numeric factors",
        ),
        (
            {
                **_sampled(design="lhs"),
                "factors": {"primary_damping": {"distribution": "normal", "mean": 4e4}},
            },
            r"distribution 'normal' needs std",
        ),
        (
            {
                **_sampled(design="lhs"),
                "factors": {
                    "primary_damping": {"distribution": "normal", "mean": 4e4, "std": -1.0}
                },
            },
            r"std: -1\.0 must be positive",
        ),
        (
            {
                **_sampled(design="lhs"),
                "factors": {"primary_damping": {"distribution": "gamma", "mean": 4e4}},
            },
            r"'gamma': choose one of uniform, loguniform, normal, lognormal",
        ),
        (
            {
                "study": {"design": "lhs", "positions": [1.0]},
                "factors": {"speed_kmh": {"range": [1.0, 2.0]}},
            },
            r"design 'lhs' needs the number of samples",
        ),
        ({"study": {"positions": [1.0]}}, r"factors: needs at least one factor"),
    ],
)
def test_bad_sampled_specs(data, match):
    with pytest.raises(StudySpecError, match=match):
        parse_spec(data)


def _cosim(**cosim):
    return {
        "study": {"kind": "cosim", "positions": [12.25], "indices": ["sperling", "sperling_band"]},
        "cosim": {"duration_s": 20.0, "step_s": 0.005, **cosim},
        "factors": {"seed": {"values": [0, 1]}},
    }


def test_cosim_spec(tmp_path):
    spec = parse_spec(_cosim())
    assert spec.kind == "cosim" and len(spec.points) == 2
    assert spec.resolve(spec.points[1])["seed"] == 1


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (_cosim(duration_s=5.0), r"cosim\.duration_s: 5 s is too short .* need at least 15\.4 s"),
        (_cosim(step_s=0.003, duration_s=20.0), r"whole number of steps"),
        (_cosim(controller="pid"), r"cosim\.controller: 'pid': choose none or skyhook"),
        (_cosim(loop="fast"), r"cosim\.loop: 'fast': choose native or python"),
        (_cosim(gain=1e3), r"cosim\.gain: sets the skyhook controller"),
        (_cosim(controller="skyhook", gain=-1.0), r"skyhook gain must be finite and ≥ 0"),
        (
            {**_cosim(), "study": {"kind": "cosim", "positions": [0.0, 5.0, 10.0, 12.0]}},
            r"at most 3",
        ),
        (
            {**_cosim(), "factors": {"profile": {"values": ["missing.csv"]}}},
            r"'missing\.csv': no such profile file",
        ),
        (
            {**_cosim(), "study": {"kind": "cosim", "positions": [1.0], "method": "covariance"}},
            r"a cosim study has none",
        ),
    ],
)
def test_bad_cosim_specs(data, match):
    with pytest.raises(StudySpecError, match=match):
        parse_spec(data)


def test_profile_too_short_for_the_run(tmp_path):
    (tmp_path / "short.csv").write_text("0,0\n1,0.001\n2,0\n3,0.001\n4,0\n", encoding="utf-8")
    data = {**_cosim(), "factors": {"profile": {"values": ["short.csv"]}}}
    with pytest.raises(StudySpecError, match=r"design point 0 \(profile=.*short\.csv\)"):
        parse_spec(data, root=tmp_path)


@pytest.mark.slow
def test_profile_contents_are_part_of_the_fingerprint(tmp_path):
    rows = "\n".join(f"{0.25 * i},{1e-3 * ((i * 7) % 5 - 2)}" for i in range(40_000))
    (tmp_path / "track.csv").write_text(rows + "\n", encoding="utf-8")
    data = {**_cosim(), "factors": {"profile": {"values": ["track.csv"]}}}
    first = parse_spec(data, root=tmp_path).fingerprint()
    assert parse_spec(data, root=tmp_path).fingerprint() == first
    (tmp_path / "track.csv").write_text(rows.replace("0.002", "0.003") + "\n", encoding="utf-8")
    assert parse_spec(data, root=tmp_path).fingerprint() != first
