"""Spatial track profiles and their sampling by the four wheelsets (docs/design.md §3.3).

A :class:`TrackProfile` is the vertical irregularity z(s) [m] along the track distance s [m],
held as a C¹ piecewise-cubic interpolant: a cubic Hermite spline when the slope dz/ds is known
(synthesised profiles carry their exact spectral derivative), a not-a-knot cubic spline
otherwise (measured profiles read by :func:`read_profile`).

:func:`wheelset_inputs` samples one profile at every wheelset. The vehicle runs towards −x
(docs/design.md §2.1), so wheelset 1 leads: at time t it is at s₁(t) = s₀ + V t and wheelset j is
d_j = x_wj − x_w1 behind it, at s_j(t) = s₁(t) − d_j. Hence z_wj(t) = z_w1(t − τ_j) with
τ_j = d_j / V exactly, and ż_wj = V dz/ds(s_j) from the same interpolant. The start s₀ puts
the trailing wheelset on the first point of the profile at t = 0.

Measured-profile processing (docs/design.md §3.6): the irregularity unit (m or mm) comes from
the file's header or an option (:func:`read_profile`); :func:`detrend` removes a mean or a line;
:func:`resample` puts a profile on a uniform grid, :func:`resample_for_run` on the grid the
host samples at (spacing V·h); :func:`band_limit` keeps a wavelength band, e.g. the EN 13848-1
bands D1 (3–25 m), D2 (25–70 m) and D3 (70–150 m, longitudinal level) of
:data:`EN13848_BANDS`.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicHermiteSpline, CubicSpline, PPoly

from ..atomic import atomic_write
from ..model.parameters import VehicleParameters, check_speed_kmh

__all__ = [
    "EN13848_BANDS",
    "PROFILE_UNITS",
    "TrackProfile",
    "WheelsetInputs",
    "WheelsetRun",
    "band_limit",
    "check_profile_length",
    "detrend",
    "read_profile",
    "required_length",
    "resample",
    "resample_for_run",
    "wavelength_band",
    "wheelset_inputs",
    "write_profile",
]

#: Wavelength bands [m] of EN 13848-1 for the longitudinal level (vertical profile):
#: D1 3 m < λ ≤ 25 m, D2 25 m < λ ≤ 70 m, D3 70 m < λ ≤ 150 m (D3 is 70–200 m for alignment,
#: which this vertical model does not use).
EN13848_BANDS = {"D1": (3.0, 25.0), "D2": (25.0, 70.0), "D3": (70.0, 150.0)}
#: Irregularity units accepted in profile files and options, as metres per unit.
PROFILE_UNITS = {"m": 1.0, "mm": 1e-3}


@dataclass(frozen=True, eq=False)
class TrackProfile:
    """Vertical track irregularity z(s) along the track.

    Parameters
    ----------
    distance : array_like, shape (n,)
        Track distance s [m], strictly increasing, n ≥ 4.
    elevation : array_like, shape (n,)
        Vertical irregularity z [m] at ``distance``, positive upward.
    slope : array_like, shape (n,), optional
        dz/ds [m/m] at ``distance`` when known exactly (then the interpolant is a cubic Hermite
        spline); otherwise a not-a-knot cubic spline through the points.
    source : str
        Where the profile came from (a file name or a synthesis description), used in errors.
    last_line : int, optional
        Line of ``source`` holding the last point (for error messages about measured files).
    band : (float, float), optional
        Wavenumber band [rad/m] of a synthesised profile (see :func:`synthesise_profile`).
    """

    distance: NDArray[np.float64]
    elevation: NDArray[np.float64]
    slope: NDArray[np.float64] | None = None
    source: str = "profile"
    last_line: int | None = None
    band: tuple[float, float] | None = None
    _spline: PPoly = field(init=False, repr=False)
    _derivative: PPoly = field(init=False, repr=False)

    def __post_init__(self) -> None:
        s = np.asarray(self.distance, dtype=float)
        z = np.asarray(self.elevation, dtype=float)
        if s.ndim != 1 or z.shape != s.shape:
            raise ValueError(
                f"{self.source}: distance and elevation must be 1-D arrays of one length, "
                f"got shapes {s.shape} and {z.shape}"
            )
        if s.size < 4:
            raise ValueError(f"{self.source}: a profile needs at least 4 points, got {s.size}")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(z))):
            raise ValueError(f"{self.source}: distance and elevation must be finite")
        steps = np.diff(s)
        if np.any(steps <= 0.0):
            k = int(np.argmax(steps <= 0.0))
            raise ValueError(
                f"{self.source}: distance must be strictly increasing, but point {k + 1} "
                f"(s = {s[k + 1]!r} m) does not exceed point {k} (s = {s[k]!r} m)"
            )
        if self.slope is None:
            spline: PPoly = CubicSpline(s, z, bc_type="not-a-knot", extrapolate=False)
        else:
            dz = np.asarray(self.slope, dtype=float)
            if dz.shape != s.shape or not np.all(np.isfinite(dz)):
                raise ValueError(f"{self.source}: slope must be finite and shaped like distance")
            spline = CubicHermiteSpline(s, z, dz, extrapolate=False)
            object.__setattr__(self, "slope", dz)
        object.__setattr__(self, "distance", s)
        object.__setattr__(self, "elevation", z)
        object.__setattr__(self, "_spline", spline)
        object.__setattr__(self, "_derivative", spline.derivative())

    @property
    def ppoly(self) -> PPoly:
        """The interpolant z(s) as a scipy ``PPoly`` (breakpoints ``x``, coefficients ``c`` of
        shape (4, n − 1)): what the TrackIrregularity FMU of a profile build evaluates
        (docs/design.md §9.1)."""
        return self._spline

    @property
    def start(self) -> float:
        """First distance s [m]."""
        return float(self.distance[0])

    @property
    def end(self) -> float:
        """Last distance s [m]."""
        return float(self.distance[-1])

    def __call__(self, s: ArrayLike) -> NDArray[np.float64]:
        """z(s) [m] at distances ``s`` [m] inside [start, end]."""
        return self._evaluate(self._spline, s)

    def gradient(self, s: ArrayLike) -> NDArray[np.float64]:
        """dz/ds [m/m] at distances ``s`` [m] inside [start, end]."""
        return self._evaluate(self._derivative, s)

    def _evaluate(self, poly: PPoly, s: ArrayLike) -> NDArray[np.float64]:
        sa = np.asarray(s, dtype=float)
        lo, hi = float(np.min(sa)), float(np.max(sa))
        # A relative slack of a few ulps lets a run end exactly on the last point.
        slack = 8 * np.finfo(float).eps * max(abs(self.start), abs(self.end), 1.0)
        if lo < self.start - slack or hi > self.end + slack:
            raise ValueError(
                f"{self.source}: distances [{lo:.6g}, {hi:.6g}] m lie outside the profile "
                f"[{self.start:.6g}, {self.end:.6g}] m"
            )
        return poly(np.clip(sa, self.start, self.end))


@dataclass(frozen=True, eq=False)
class WheelsetInputs:
    """The track input of the four wheelsets at the communication times of a run.

    Attributes
    ----------
    time : ndarray, shape (n + 1,)
        Communication times t_k [s], t_0 = 0.
    z : ndarray, shape (n + 1, 4)
        z_wj(t_k) [m], wheelset 1 (leading) first.
    velocity : ndarray, shape (n + 1, 4)
        ż_wj(t_k) = V dz/ds [m/s] of the profile (the instantaneous derivative).
    chord_slope : ndarray, shape (n + 1, 4)
        (z_{k+1} − z_k) / (t_{k+1} − t_k) [m/s]: the ``track.dz`` the host passes for the step
        from t_k, so that the FMU integrates the piecewise-linear track exactly
        (docs/design.md §6.2).
        The last row, after which no step is taken, holds ``velocity``.
    speed_kmh : float
        V [km/h].
    offsets : tuple of float
        d_j = x_wj − x_w1 [m]; τ_j = d_j / V.
    start : float
        s₁(0) [m], the distance of wheelset 1 at t = 0.
    source : str
        Description of the profile.
    """

    time: NDArray[np.float64]
    z: NDArray[np.float64]
    velocity: NDArray[np.float64]
    chord_slope: NDArray[np.float64]
    speed_kmh: float
    offsets: tuple[float, float, float, float]
    start: float
    source: str

    @property
    def delays(self) -> tuple[float, ...]:
        """τ_j = d_j / V [s]."""
        V = self.speed_kmh / 3.6
        return tuple(d / V for d in self.offsets)


def _offsets(params: VehicleParameters) -> tuple[float, float, float, float]:
    x = params.wheelset_positions
    return tuple(xj - x[0] for xj in x)  # type: ignore[return-value]


@dataclass(frozen=True)
class WheelsetRun:
    """The four wheelsets of a vehicle running at a speed: the speed checked once, here.

    :func:`required_length`, :func:`check_profile_length` and :func:`wheelset_inputs` are
    this object's methods for one call; a caller that makes several (the host's run) builds
    it once at its entry, so that its speed is checked once (docs/design.md §1.3).

    Parameters
    ----------
    params : VehicleParameters
        Vehicle (wheelset positions, docs/design.md §2.1).
    speed_kmh : float
        V [km/h], positive and finite (ValueError naming it otherwise).

    Attributes
    ----------
    offsets : tuple of float
        d_j = x_wj − x_w1 [m], wheelset 1 (leading) first.
    """

    params: VehicleParameters
    speed_kmh: float
    offsets: tuple[float, float, float, float] = field(init=False)
    _speed_m_s: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_speed_m_s", check_speed_kmh(self.speed_kmh))
        object.__setattr__(self, "offsets", _offsets(self.params))

    @property
    def metres_per_second(self) -> float:
        """V [m/s]."""
        return self._speed_m_s

    def required_length(self, duration_s: float) -> float:
        """Profile length [m] a run of ``duration_s`` [s] needs: V T for the leading wheelset
        plus d₄ behind it."""
        duration = float(duration_s)
        if not (math.isfinite(duration) and duration > 0.0):
            raise ValueError(f"duration_s = {duration_s!r}: must be a positive finite time in s")
        return self._speed_m_s * duration + self.offsets[-1]

    def check_covers(self, profile: TrackProfile, duration_s: float) -> None:
        """Check that ``profile`` is long enough for a run of ``duration_s`` [s].

        Raises
        ------
        ValueError
            If it is shorter than :meth:`required_length`, naming its source and last line.
        """
        duration = float(duration_s)
        d4 = self.offsets[-1]
        needed = profile.start + d4 + self._speed_m_s * duration
        if needed > profile.end * (1 + 1e-12) + 1e-9:
            where = f", line {profile.last_line}" if profile.last_line is not None else ""
            raise ValueError(
                f"{profile.source}{where}: profile shorter than the run: it ends at "
                f"s = {profile.end:.6g} m but {duration:.6g} s at {float(self.speed_kmh):.6g} "
                f"km/h from s = {profile.start:.6g} m need s up to {needed:.6g} m "
                f"(V T + wheelset spacing {d4:.6g} m)"
            )

    def inputs(self, profile: TrackProfile, time_s: ArrayLike) -> WheelsetInputs:
        """Sample ``profile`` at the four wheelsets at the times ``time_s`` (exact delays).

        Parameters
        ----------
        profile : TrackProfile
            The track.
        time_s : array_like, shape (n + 1,)
            Strictly increasing communication times t_k [s] starting at 0.

        Returns
        -------
        WheelsetInputs

        Raises
        ------
        ValueError
            If the profile is shorter than the run, naming its source and last line.
        """
        V = self._speed_m_s
        t = np.asarray(time_s, dtype=float)
        if t.ndim != 1 or t.size < 2 or t[0] != 0.0 or np.any(np.diff(t) <= 0.0):
            raise ValueError(
                "time_s must be a strictly increasing 1-D array of ≥ 2 times from t = 0"
            )
        self.check_covers(profile, float(t[-1]))
        d = np.asarray(self.offsets)
        s1_0 = profile.start + d[-1]
        s = s1_0 + V * t[:, None] - d[None, :]
        z = profile(s)
        vel = V * profile.gradient(s)
        chord = np.empty_like(z)
        chord[:-1] = np.diff(z, axis=0) / np.diff(t)[:, None]
        chord[-1] = vel[-1]
        return WheelsetInputs(
            time=t,
            z=z,
            velocity=vel,
            chord_slope=chord,
            speed_kmh=float(self.speed_kmh),
            offsets=tuple(float(x) for x in d),  # type: ignore[arg-type]
            start=float(s1_0),
            source=profile.source,
        )


def required_length(params: VehicleParameters, speed_kmh: float, duration_s: float) -> float:
    """Profile length [m] a run needs: V T for the leading wheelset plus d₄ behind it.

    Parameters
    ----------
    params : VehicleParameters
        Vehicle (wheelset positions).
    speed_kmh : float
        V [km/h].
    duration_s : float
        T [s].
    """
    return WheelsetRun(params, speed_kmh).required_length(duration_s)


def check_profile_length(
    params: VehicleParameters, speed_kmh: float, profile: TrackProfile, duration_s: float
) -> None:
    """Check that ``profile`` is long enough for a run of ``duration_s`` [s] at ``speed_kmh``
    [km/h].

    Raises
    ------
    ValueError
        If it is shorter than :func:`required_length`, naming its source and last line.
    """
    WheelsetRun(params, speed_kmh).check_covers(profile, duration_s)


def wheelset_inputs(
    params: VehicleParameters,
    speed_kmh: float,
    profile: TrackProfile,
    time_s: ArrayLike,
) -> WheelsetInputs:
    """Sample ``profile`` at the four wheelsets running at ``speed_kmh`` (exact delays):
    :meth:`WheelsetRun.inputs` of ``WheelsetRun(params, speed_kmh)``.

    Parameters
    ----------
    params : VehicleParameters
        Vehicle (wheelset positions, docs/design.md §2.1).
    speed_kmh : float
        V [km/h].
    profile : TrackProfile
        The track.
    time_s : array_like, shape (n + 1,)
        Strictly increasing communication times t_k [s] starting at 0.

    Returns
    -------
    WheelsetInputs
        Raises ValueError if the profile is shorter than the run, as the method does.
    """
    return WheelsetRun(params, speed_kmh).inputs(profile, time_s)


def _number(cell: str) -> float | None:
    try:
        value = float(cell)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


# A unit in a header cell: "z_mm", "z [mm]", "z (mm)", "z in mm", "z/mm", "mm".
_UNIT_IN_CELL = re.compile(
    r"(?:^|[\s_/])([a-zµμ]+)\s*$|[\[\(]\s*([a-zµμ]+)\s*[\]\)]\s*$", re.IGNORECASE
)
# Length units a header may name: m and mm are read, the others refused (not guessed).
_LENGTH_UNITS = frozenset(
    {"m", "mm", "cm", "dm", "km", "um", "µm", "μm", "in", "inch", "inches", "ft", "foot", "feet"}
)
# A unit in a comment line: "# units: mm", "# irregularity unit = mm".
_UNIT_IN_COMMENT = re.compile(r"units?\s*[:=]\s*(mm|m)\b", re.IGNORECASE)


def _header_unit(cell: str) -> str | None:
    """The length unit a header cell names (lower case), or None when it names none."""
    m = _UNIT_IN_CELL.search(cell)
    unit = None if m is None else (m.group(1) or m.group(2)).lower()
    return unit if unit in _LENGTH_UNITS else None


def _check_units(units: str | None, what: str) -> float | None:
    if units is None:
        return None
    if units not in PROFILE_UNITS:
        raise ValueError(
            f"{what} = {units!r}: unknown irregularity unit; choose one of "
            f"{', '.join(PROFILE_UNITS)}"
        )
    return PROFILE_UNITS[units]


def read_profile(path: str | Path, *, units: str | None = None) -> TrackProfile:
    """Read a measured profile: CSV of distance [m] and vertical irregularity [m or mm].

    The file has two comma-separated columns per line; further columns are ignored. The first
    non-blank line may be a header (a line with no number in its first two cells).
    Blank lines and lines starting with ``#`` are skipped.

    The irregularity unit is declared by the header's second cell (``z_mm``, ``z [mm]``,
    ``irregularity (m)``), by a comment line before the data (``# units: mm``), or by
    ``units``; without any declaration it is metres. A declaration that contradicts
    ``units`` is an error. Distances are always metres (a header declaring another distance
    unit is an error).

    Parameters
    ----------
    path : str or Path
        The CSV file.
    units : {"m", "mm"}, optional
        Unit of the irregularity column.

    Returns
    -------
    TrackProfile
        Elevation in metres, with ``source`` = the path and ``last_line`` = the line of the
        last point.

    Raises
    ------
    ValueError
        Naming the file, the line and the problem: a missing column, a non-numeric (or
        non-finite) cell, a distance that does not increase, or fewer than 4 points; an
        empty file, or one with a header and no data rows; an unknown or contradictory unit.
    OSError
        If the file cannot be read.
    """
    path = Path(path)
    option = _check_units(units, "units")
    reader = _ProfileReader(path)
    with path.open(newline="", encoding="utf-8") as fh:
        for lineno, row in _rows(path, fh):
            reader.line(lineno, [c.strip() for c in row])
    return reader.profile(option, units)


@dataclass
class _ProfileReader:
    """The state of :func:`read_profile` over the lines of one file: the points so far, the
    header's line and the unit declared in the file (unit, line)."""

    path: Path
    s: list[float] = field(default_factory=list)
    z: list[float] = field(default_factory=list)
    last: int = 0
    header: int | None = None
    header_allowed: bool = True
    declared: tuple[str, int] | None = None

    def line(self, lineno: int, cells: list[str]) -> None:
        """One CSV line: a comment (perhaps declaring the unit), the header, or a point."""
        path = self.path
        if len(cells) == 1 and any(sep in cells[0] for sep in ";\t"):
            sep = "';'" if ";" in cells[0] else "tab"
            raise ValueError(
                f"{path}, line {lineno}: one column {cells[0]!r}: the file looks "
                f"{sep}-separated; a profile is comma-separated (distance [m], irregularity)"
            )
        if not any(cells) or cells[0].startswith("#"):
            m = _UNIT_IN_COMMENT.search(",".join(cells)) if self.header_allowed else None
            if m and self.declared is None:
                self.declared = (m.group(1).lower(), lineno)
            return
        values = [_number(c) for c in cells[:2]]
        # A header is a first line without any number in its first two cells.
        is_header = self.header_allowed and all(v is None for v in values)
        self.header_allowed = False
        if is_header:
            self._header(lineno, cells)
        else:
            self._point(lineno, cells, values)

    def _header(self, lineno: int, cells: list[str]) -> None:
        path = self.path
        self.header = lineno
        dist_unit = _header_unit(cells[0]) if cells else None
        if dist_unit is not None and dist_unit != "m":
            raise ValueError(
                f"{path}, line {lineno}: distance column {cells[0]!r} is in "
                f"{dist_unit}: distances must be in metres"
            )
        z_unit = _header_unit(cells[1]) if len(cells) > 1 else None
        if z_unit is not None and z_unit not in PROFILE_UNITS:
            raise ValueError(
                f"{path}, line {lineno}: irregularity column {cells[1]!r} is in "
                f"{z_unit}: the irregularity must be in {' or '.join(PROFILE_UNITS)} "
                "(convert the column, or name its unit so)"
            )
        if z_unit is not None and self.declared is None:
            self.declared = (z_unit, lineno)

    def _point(self, lineno: int, cells: list[str], values: list[float | None]) -> None:
        path, s = self.path, self.s
        if len(cells) < 2 or cells[1] == "":  # (values has 2 entries from here on)
            raise ValueError(
                f"{path}, line {lineno}: missing column: expected 2 values "
                f"(distance [m], irregularity [m]), got {len([c for c in cells if c])}"
            )
        for name, cell, value in zip(("distance", "irregularity"), cells[:2], values, strict=True):
            if value is None:
                raise ValueError(f"{path}, line {lineno}: {name} {cell!r} is not a finite number")
        if s and values[0] <= s[-1]:  # type: ignore[operator]
            raise ValueError(
                f"{path}, line {lineno}: distance {values[0]!r} m does not increase "
                f"(previous point is at {s[-1]!r} m)"
            )
        s.append(values[0])  # type: ignore[arg-type]
        self.z.append(values[1])  # type: ignore[arg-type]
        self.last = lineno

    def profile(self, option: float | None, units: str | None) -> TrackProfile:
        """The profile read, in metres: at least 4 points, one unit (file or ``units``)."""
        path, s, last, declared = self.path, self.s, self.last, self.declared
        if not s:
            if self.header is not None:
                problem = f"no data rows after the header (line {self.header})"
            else:  # nothing but blank lines and comments, if anything
                problem = "file is empty"
            raise ValueError(f"{path}: {problem}: a profile needs at least 4 points")
        if len(s) < 4:
            raise ValueError(
                f"{path}, line {last}: a profile needs at least 4 points, got {len(s)}"
            )
        scale = 1.0
        if declared is not None:
            scale = PROFILE_UNITS[declared[0]]
            if option is not None and option != scale:
                raise ValueError(
                    f"{path}, line {declared[1]}: the file declares the irregularity in "
                    f"{declared[0]}, but units = {units!r} was given"
                )
        elif option is not None:
            scale = option
        return TrackProfile(np.array(s), scale * np.array(self.z), source=str(path), last_line=last)


def _rows(path: Path, fh) -> Iterator[tuple[int, list[str]]]:
    """Numbered CSV rows; a file that is not UTF-8 text is an error naming it."""
    try:
        yield from enumerate(csv.reader(fh), start=1)
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"{path}: not a UTF-8 text file ({exc.reason}: byte {exc.object[exc.start]:#04x}); "
            "a profile is a CSV text file"
        ) from None


# ---------------------------------------------------------------------------- processing
def _uniform(profile: TrackProfile) -> bool:
    d = np.diff(profile.distance)
    return bool(np.all(np.abs(d - d.mean()) <= 1e-9 * d.mean()))


def resample(profile: TrackProfile, spacing_m: float) -> TrackProfile:
    """``profile`` on the uniform grid s_0 + k·Δs inside it, by its own interpolant
    (the cubic spline through the points, or the Hermite spline of a synthesised profile)."""
    ds = float(spacing_m)
    if not (math.isfinite(ds) and ds > 0.0):
        raise ValueError(f"spacing_m = {spacing_m!r}: must be positive and finite (m)")
    n = math.floor((profile.end - profile.start) / ds * (1 + 1e-12)) + 1
    if n < 4:
        raise ValueError(
            f"{profile.source}: spacing {ds:g} m leaves fewer than 4 points in "
            f"{profile.end - profile.start:g} m"
        )
    s = profile.start + np.arange(n) * ds
    slope = None if profile.slope is None else profile.gradient(s)
    return TrackProfile(
        s,
        profile(s),
        slope,
        source=f"{profile.source}, resampled at {ds:g} m",
        band=profile.band,
    )


def resample_for_run(profile: TrackProfile, speed_kmh: float, step_s: float) -> TrackProfile:
    """``profile`` resampled at the host's grid spacing V·h for ``speed_kmh`` [km/h] and the
    communication step ``step_s`` [s] (the host itself samples the interpolant at s = V t_k)."""
    V = check_speed_kmh(speed_kmh)
    h = float(step_s)
    if not (math.isfinite(h) and h > 0.0):
        raise ValueError(f"step_s = {step_s!r}: must be a positive finite time in s")
    return resample(profile, V * h)


def detrend(profile: TrackProfile, kind: str = "linear") -> TrackProfile:
    """``profile`` with its mean (``"mean"``) or least-squares line (``"linear"``) removed;
    ``"none"`` returns it unchanged. Trapezoid-weighted, so uneven spacing counts by length."""
    if kind == "none":
        return profile
    if kind not in ("mean", "linear"):
        raise ValueError(f"detrend = {kind!r}: choose 'none', 'mean' or 'linear'")
    s, z = profile.distance, profile.elevation
    w = np.gradient(s)  # trapezoid weights (up to the ends' halves)
    basis = np.ones((1, s.size)) if kind == "mean" else np.vstack([np.ones(s.size), s - s.mean()])
    coef = np.linalg.solve((basis * w) @ basis.T, (basis * w) @ z)
    trend = coef @ basis
    slope = None if profile.slope is None else profile.slope - (coef[1] if kind == "linear" else 0)
    return TrackProfile(
        s, z - trend, slope, source=f"{profile.source}, {kind} trend removed", band=profile.band
    )


def wavelength_band(text: str) -> tuple[float, float]:
    """Parse a band option: ``"D1"``, ``"D2"``, ``"D3"`` (:data:`EN13848_BANDS`) or
    ``"MIN,MAX"`` wavelengths in m."""
    key = text.strip().upper()
    if key in EN13848_BANDS:
        return EN13848_BANDS[key]
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(
            f"band = {text!r}: give D1, D2, D3 (EN 13848-1) or MIN,MAX wavelengths in m"
        ) from None
    if not (math.isfinite(hi) and 0.0 < lo < hi):
        raise ValueError(f"band = {text!r}: need 0 < MIN < MAX wavelengths (m)")
    return lo, hi


def band_limit(
    profile: TrackProfile,
    wavelength_min_m: float,
    wavelength_max_m: float,
    spacing_m: float | None = None,
) -> TrackProfile:
    """The part of ``profile`` with wavelengths λ_min < λ ≤ λ_max [m] (ideal zero-phase band-pass).

    On a uniform grid of N points (the profile's own if uniform, else ``spacing_m`` or the mean
    spacing Δs), the profile minus its mean is extended by its mirror image (the even,
    jump-free extension of length 2N of the DCT-II), transformed by a real FFT, every harmonic
    outside 2π/λ_max ≤ Ω < 2π/λ_min set to zero, and transformed back; the first half is the
    result. The components cos(Ω_k (s − s_0 + Δs/2)) with Ω_k = πk/(NΔs) pass exactly when
    inside the band and are removed exactly when outside; other components leak only by the
    finite length.
    E.g. :data:`EN13848_BANDS` ``["D1"]`` = (3, 25) for EN 13848-1's D1.

    Returns
    -------
    TrackProfile
        On the uniform grid, without a slope array (a not-a-knot spline interpolates it), and
        ``band`` = the wavenumber band [rad/m] kept.
    """
    lam_lo, lam_hi = float(wavelength_min_m), float(wavelength_max_m)
    if not (math.isfinite(lam_hi) and 0.0 < lam_lo < lam_hi):
        raise ValueError(f"band ({wavelength_min_m!r}, {wavelength_max_m!r}) m: need 0 < min < max")
    if spacing_m is not None or not _uniform(profile):
        spacing = float(np.mean(np.diff(profile.distance))) if spacing_m is None else spacing_m
        profile = resample(profile, spacing)
    s, z = profile.distance, profile.elevation
    ds = float(s[1] - s[0])
    if lam_lo < 2.0 * ds:
        raise ValueError(
            f"{profile.source}: wavelength {lam_lo:g} m is shorter than two grid spacings "
            f"({2 * ds:g} m)"
        )
    x = np.concatenate([z - z.mean(), (z - z.mean())[::-1]])
    X = np.fft.rfft(x)
    omega = 2.0 * math.pi * np.fft.rfftfreq(x.size, ds)
    keep = (omega >= 2.0 * math.pi / lam_hi * (1 - 1e-12)) & (
        omega < 2.0 * math.pi / lam_lo * (1 - 1e-12)
    )
    y = np.fft.irfft(np.where(keep, X, 0.0), n=x.size)[: z.size]
    band = (2.0 * math.pi / lam_hi, 2.0 * math.pi / lam_lo)
    return TrackProfile(
        s.copy(),
        y,
        source=f"{profile.source}, band {lam_lo:g}–{lam_hi:g} m",
        band=band,
    )


def write_profile(profile: TrackProfile, path: str | Path) -> Path:
    """Write ``profile`` as a CSV readable by :func:`read_profile` (atomically).

    Values are written with 17 significant digits, so reading the file back gives the same
    points bit for bit.
    """
    path = Path(path)
    data = np.column_stack([profile.distance, profile.elevation])
    with atomic_write(path) as fh:
        fh.write("distance_m,irregularity_m\n")
        np.savetxt(fh, data, fmt="%.17g", delimiter=",")
    return path
