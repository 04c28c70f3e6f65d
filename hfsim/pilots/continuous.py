"""What the two continuous families share: their settings and the per-step pilot.

The pilot of a continuous family acts every JSBSim step (a lean per-step Python pilot: chosen by
measurement over a JSBSim Pade filter, see docs/pilots.md). Each step it

1. perceives the pitch attitude (with its observation error e_theta) and, once per scan cycle of
   ``scan_cycle_dwells`` dwells t_d, the altitude and climb rate (altimeter, with e_h); between
   two altimeter readings it extrapolates the altitude with the perceived climb rate;
2. forms the pitch command of the outer loop,
   ``theta_c = theta_exp + K_h dz(h_pec - h_exp; PCT_h) + K_hdot (hdot_pec - hdot_exp)``,
   the dead zone ``dz`` of width PCT_h acting on the altitude term only
   (``altitude_gate = "outer_loop"``; ``"action"`` freezes the whole hand inside the threshold,
   Eq 6 read as the discrete pilot reads it);
3. delays the pitch error ``theta_pec - theta_c`` by its processing delay tau = T_RT (exact, by
   linear interpolation between the samples of a ring buffer),
4. shapes it: ``K`` (crossover) or ``K (T_L s + 1)/(T_I s + 1)`` (precision), adds the elevator
   motor error e_de (before the neuromuscular dynamics by default, ``motor_error_through_nm``), and
   passes it through the neuromuscular dynamics H_nm (second order
   ``w_nm^2/(s^2 + 2 zeta w_nm s + w_nm^2)``, or a first-order lag for known-pilot tests), all
   discretised by Tustin's rule at the JSBSim step;
5. limits the hand (``hand_limit_deg``, ``hand_rate_limit_deg_s``; off by default) and writes it.

The hand output goes to the aircraft through the interface's after-lag input (the command that
carries the discrete pilot's elevator motor error), with the lagged command held at the take-over value:
the aircraft files are the same for every family.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from types import SimpleNamespace

import numpy as np

from ..errors import check_number, must_be, unknown_name
from ..factors import pilot_factors
from ..seeds import child
from ..units import DEG_PER_RAD, RAD_PER_DEG
from .gains import effective_settings
from .plant import F16_PITCH_PLANT, PitchPlant

__all__ = ["ContinuousSettings", "ContinuousPilot", "SHARED_SETTING_NAMES", "from_mapping"]

_ERROR_MODES = ("bias", "noise")
_GATES = ("outer_loop", "action")
_GAIN_RULES = ("fixed", "phase_margin")
_NM_MODELS = ("second_order", "first_order")


@dataclass(frozen=True)
class ContinuousSettings:
    """Settings of a continuous pilot (crossover or precision). Defaults: docs/pilots.md."""

    model: str = "crossover"
    """``crossover`` or ``precision``."""
    gain_rule: str = "fixed"
    """``fixed``: K is ``pitch_gain_deg_per_deg``; ``phase_margin``: K gives the pitch loop
    ``target_phase_margin_deg`` on the airframe's identified pitch plant."""
    target_phase_margin_deg: float = 45.0
    """Phase margin the ``phase_margin`` rule aims at. [deg]"""
    pitch_gain_deg_per_deg: float = 2.4
    """K: hand elevator per degree of pitch error (positive: nose high -> nose down). [deg/deg]"""
    lead_time_constant_s: float = 0.0
    """T_L of the precision model's lead-lag (precision only). [s]"""
    lag_time_constant_s: float = 0.0
    """T_I of the precision model's lead-lag (precision only). [s]"""
    neuromuscular_model: str = "second_order"
    """``second_order`` (H_nm) or ``first_order`` (a lag of ``neuromuscular_time_constant_s``)."""
    neuromuscular_frequency_rad_s: float = 10.0
    """w_nm of H_nm. [rad/s]"""
    neuromuscular_damping: float = 0.3
    """zeta of H_nm. [-]"""
    neuromuscular_time_constant_s: float = 0.1
    """The lag's time constant with ``neuromuscular_model = "first_order"``. [s]"""
    altitude_gain_deg_per_m: float = -0.04
    """K_h: pitch command per metre of altitude error outside the dead zone; negative. [deg/m]"""
    climb_rate_gain_deg_per_m_s: float = -0.15
    """K_hdot: pitch command per m/s of climb-rate error; negative. [deg/(m/s)]"""
    max_pitch_command_offset_deg: float = 10.0
    """The commanded pitch stays within this of theta_exp. [deg]"""
    outer_loop_rate_hz: float = 20.0
    """Rate at which the pilot updates theta_c (the slow outer loop and the reference). [Hz]"""
    scan_cycle_dwells: int = 5
    """Dwells t_d per scan cycle; the altimeter is read once a cycle (the paper's scan has 5)."""
    error_mode: str = "bias"
    """``bias``: each error factor is a constant of the flight; ``noise``: the standard deviation
    of noise redrawn at each dwell (altitude: each altimeter reading)."""
    altitude_gate: str = "outer_loop"
    """``outer_loop``: PCT_h is a dead zone on the altitude term; ``action``: inside it the hand
    holds still."""
    motor_error_through_nm: bool = True
    """e_de enters before the neuromuscular dynamics (true) or after them."""
    hand_limit_deg: float = math.inf
    """Hand authority: |hand elevator| <= this. [deg]"""
    hand_rate_limit_deg_s: float = math.inf
    """Hand rate limit. [deg/s]"""
    pitch_plant: tuple | None = None
    """The airframe's identified pitch plant (its aircraft file's ``[pitch_plant]``, as
    ``(gain, zeros, poles, delay_s)``) that ``phase_margin`` uses; None: the F-16's. Not a
    ``[pilot]`` key: the aircraft sets it."""
    observation_remnant_ratio: float = 0.0
    """Observation remnant: noise on the perceived pitch error whose variance is this fraction of
    that error's (running) variance; 0 (the default) is off. [-]"""
    motor_remnant_ratio: float = 0.0
    """Motor remnant: noise on the pilot's shaped command (before H_nm) whose variance is this
    fraction of that command's (running) variance; 0 (the default) is off. [-]"""
    remnant_bandwidth_rad_s: float = 10.0
    """Bandwidth of the remnant's noise (white noise through a first-order lag). [rad/s]"""
    remnant_window_s: float = 10.0
    """Time constant of the running variances the remnant is scaled by. [s]"""

    def __post_init__(self):
        _check(self, "pilot")

    def to_dict(self) -> dict[str, object]:
        """Plain data for the manifest; with the ``phase_margin`` rule, the plant it uses too."""
        d = {k: (None if isinstance(v, float) and math.isinf(v) else v) for k, v in asdict(self).items()
             if k != "pitch_plant"}
        if self.observation_remnant_ratio == 0 and self.motor_remnant_ratio == 0:
            for name in REMNANT_SETTING_NAMES:  # off: the dict of datasets flown before it existed
                del d[name]
        if self.gain_rule == "phase_margin":
            d["pitch_plant"] = {k: [[x.real, x.imag] if isinstance(x, complex) else x for x in v]
                                if isinstance(v, tuple) else v for k, v in asdict(self.plant()).items()}
        return d

    def plant(self):
        """The pitch plant the ``phase_margin`` rule uses."""
        if self.pitch_plant is None:
            return F16_PITCH_PLANT
        gain, zeros, poles, delay_s = self.pitch_plant
        return PitchPlant(gain=gain, zeros=tuple(zeros), poles=tuple(poles), delay_s=delay_s)


REMNANT_SETTING_NAMES = ("observation_remnant_ratio", "motor_remnant_ratio", "remnant_bandwidth_rad_s",
                         "remnant_window_s")

SHARED_SETTING_NAMES = tuple(f.name for f in fields(ContinuousSettings)
                             if f.name not in ("model", "lead_time_constant_s", "lag_time_constant_s",
                                               "pitch_plant"))


def _check(s: ContinuousSettings, field: str) -> None:
    if s.gain_rule not in _GAIN_RULES:
        raise unknown_name(f"gain rule in {field}.gain_rule", s.gain_rule, _GAIN_RULES)
    check_number(f"{field}.target_phase_margin_deg", s.target_phase_margin_deg, low=0, high=90,
                 low_open=True, high_open=True, unit="deg")
    check_number(f"{field}.pitch_gain_deg_per_deg", s.pitch_gain_deg_per_deg, low=0, low_open=True)
    for name in ("lead_time_constant_s", "lag_time_constant_s", "neuromuscular_time_constant_s"):
        check_number(f"{field}.{name}", getattr(s, name), low=0, unit="s")
    if s.neuromuscular_model not in _NM_MODELS:
        raise unknown_name(f"choice in {field}.neuromuscular_model", s.neuromuscular_model, _NM_MODELS)
    check_number(f"{field}.neuromuscular_frequency_rad_s", s.neuromuscular_frequency_rad_s, low=0, low_open=True)
    check_number(f"{field}.neuromuscular_damping", s.neuromuscular_damping, low=0, low_open=True)
    check_number(f"{field}.altitude_gain_deg_per_m", s.altitude_gain_deg_per_m, high=0)
    check_number(f"{field}.climb_rate_gain_deg_per_m_s", s.climb_rate_gain_deg_per_m_s, high=0)
    check_number(f"{field}.max_pitch_command_offset_deg", s.max_pitch_command_offset_deg,
                 low=0, low_open=True, finite=False)
    check_number(f"{field}.outer_loop_rate_hz", s.outer_loop_rate_hz, low=0, low_open=True)
    check_number(f"{field}.scan_cycle_dwells", s.scan_cycle_dwells, low=1, integer=True)
    if s.error_mode not in _ERROR_MODES:
        raise unknown_name(f"error mode in {field}.error_mode", s.error_mode, _ERROR_MODES)
    if s.altitude_gate not in _GATES:
        raise unknown_name(f"choice in {field}.altitude_gate", s.altitude_gate, _GATES)
    if not isinstance(s.motor_error_through_nm, bool):
        raise must_be(f"{field}.motor_error_through_nm", "true or false", s.motor_error_through_nm)
    check_number(f"{field}.hand_limit_deg", s.hand_limit_deg, low=0, low_open=True, finite=False)
    check_number(f"{field}.hand_rate_limit_deg_s", s.hand_rate_limit_deg_s, low=0, low_open=True, finite=False)
    for name in ("observation_remnant_ratio", "motor_remnant_ratio"):
        check_number(f"{field}.{name}", getattr(s, name), low=0, high=10)
    check_number(f"{field}.remnant_bandwidth_rad_s", s.remnant_bandwidth_rad_s, low=0, low_open=True)
    check_number(f"{field}.remnant_window_s", s.remnant_window_s, low=0, low_open=True, unit="s")


def from_mapping(model: str, defaults: ContinuousSettings, names: tuple[str, ...],
                 table: Mapping[str, object], field: str) -> ContinuousSettings:
    """The family's settings: its defaults, overridden by `table` (keys other than ``model``)."""
    known = {f.name: f for f in fields(ContinuousSettings)}
    kwargs: dict[str, object] = {}
    for key, value in (table or {}).items():
        if key not in names:
            raise unknown_name(f"setting in {field} (model {model!r})", key, names)
        if key in ("gain_rule", "error_mode", "altitude_gate", "neuromuscular_model"):
            if not isinstance(value, str):
                raise must_be(f"{field}.{key}", "a string", value)
        elif key == "motor_error_through_nm":
            if not isinstance(value, bool):
                raise must_be(f"{field}.{key}", "true or false", value)
        elif key == "scan_cycle_dwells":
            value = int(check_number(f"{field}.{key}", value, low=1, integer=True))
        else:
            value = check_number(f"{field}.{key}", value, finite=False)
        kwargs[key] = value
    given = {k: kwargs[k] for k in kwargs if k in known}
    _check(SimpleNamespace(**{**asdict(defaults), **given, "model": model}), field)  # named under `field`
    return replace(defaults, **given, model=model)


class ContinuousPilot:
    """The continuous pilot of one flight (see the module's docstring).

    Parameters
    ----------
    settings
        The family's settings (the gain already chosen by the gain rule).
    factors
        The six human factors by canonical name.
    reference
        time -> (expected altitude [m], expected pitch [rad]).
    climb_rate
        time -> expected climb rate [m/s].
    start_time_s
        When the pilot takes the controls (B). [s]
    take_over_deg
        The hand command at the hand-over (held by the interface's lag). [deg]
    dt_s
        The JSBSim step. [s]
    seed
        Seed of the noise (``error_mode = "noise"``).
    """

    next_event_time_s = math.inf
    n_readings = 0
    n_actions = 0
    events: tuple = ()

    def __init__(self, settings: ContinuousSettings, factors: Mapping[str, float], reference,
                 climb_rate, start_time_s: float, take_over_deg: float, dt_s: float, seed=None):
        s = self.settings = settings
        self.reference, self.climb_rate = reference, climb_rate
        self.dt_s = dt = float(dt_s)
        self.take_over_deg = float(take_over_deg)
        (self.dwell_time_s, self._e_theta_rad, self._e_h_m, self.threshold_m, self.delay_s,
         self._e_de_deg) = pilot_factors(factors)
        self._noise = s.error_mode == "noise"
        self._rng = np.random.default_rng(seed)
        self.pitch_gain_deg_per_deg = s.pitch_gain_deg_per_deg
        # the delay line: m whole steps and a fraction f
        steps = self.delay_s / dt
        self._m = int(math.floor(steps + 1e-9))
        self._f = max(0.0, steps - self._m)
        self._buf = [0.0] * (self._m + 2)
        self._gate = [False] * (self._m + 2)
        self._i = 0
        # lead-lag (Tustin)
        c = 2.0 / dt
        if s.model == "precision":
            d0 = c * s.lag_time_constant_s + 1.0
            self._ll = ((c * s.lead_time_constant_s + 1.0) / d0, (1.0 - c * s.lead_time_constant_s) / d0,
                        (1.0 - c * s.lag_time_constant_s) / d0)
        else:
            self._ll = None
        # H_nm (Tustin)
        if s.neuromuscular_model == "second_order":
            w, z = s.neuromuscular_frequency_rad_s, s.neuromuscular_damping
            a0 = c * c + 2 * z * w * c + w * w
            self._nm = (w * w / a0, 2 * w * w / a0, w * w / a0, (2 * w * w - 2 * c * c) / a0,
                        (c * c - 2 * z * w * c + w * w) / a0)
        else:
            tc = s.neuromuscular_time_constant_s
            d0 = c * tc + 1.0
            self._nm = (1.0 / d0, 1.0 / d0, 0.0, (1.0 - c * tc) / d0, 0.0)
        self._x1 = self._x2 = self._y1 = self._y2 = 0.0  # H_nm's memory
        self._llx1 = self._lly1 = 0.0  # lead-lag's memory
        self.hand_deg = 0.0  # the pilot's output, from the take-over value [deg]
        # the scan: attention (t_d) and the altimeter once per cycle
        self._cycle_s = s.scan_cycle_dwells * self.dwell_time_s
        self._next_altimeter_s = start_time_s + min(2, s.scan_cycle_dwells) * self.dwell_time_s
        self._next_dwell_s = start_time_s + self.dwell_time_s
        self._h_s = None
        self._hdot_s = 0.0
        self._t_s = start_time_s
        self._e_theta_now = 0.0 if self._noise else self._e_theta_rad
        self._e_de_now = 0.0 if self._noise else self._e_de_deg
        self._limit = s.hand_limit_deg
        self._rate = s.hand_rate_limit_deg_s * dt
        self._max_off_rad = s.max_pitch_command_offset_deg * RAD_PER_DEG
        self._k_h = s.altitude_gain_deg_per_m * RAD_PER_DEG
        self._k_hdot = s.climb_rate_gain_deg_per_m_s * RAD_PER_DEG
        self._action_gate = s.altitude_gate == "action"
        self._outer_steps = max(1, round(1.0 / (s.outer_loop_rate_hz * dt)))
        self._next_outer_step = 0
        self._next_tick = 0
        self._theta_c_rad, self._held = reference(start_time_s)[1], self._action_gate
        self._read_pitch = self._write = None
        on = s.observation_remnant_ratio > 0 or s.motor_remnant_ratio > 0
        self._remnant = _Remnant(s, dt, seed) if on else None
        self.forcing = None
        """time -> a disturbance added to the hand after H_nm [deg] (identification)."""
        self.recorder = None
        """(time, pitch [rad], hand [deg], disturbance [deg]) -> None, every step (identification)."""

    def _draw(self, size: float) -> float:
        return float(self._rng.normal(0.0, abs(size))) if size != 0.0 else 0.0

    def _read_altimeter(self, t: float, sim) -> None:
        e_h = self._draw(self._e_h_m) if self._noise else self._e_h_m
        self._h_s = sim.read("altitude_m") + e_h
        self._hdot_s = sim.read("climb_rate_mps")
        self._t_s = t
        self._next_altimeter_s += self._cycle_s

    def _dwell(self) -> None:
        self._e_theta_now = self._draw(self._e_theta_rad)
        self._e_de_now = self._draw(self._e_de_deg)
        self._next_dwell_s += self.dwell_time_s

    def pitch_command_rad(self, t: float) -> tuple[float, bool]:
        """The outer loop's pitch command now, and whether Eq 6's gate holds the hand still."""
        h_exp, theta_exp = self.reference(t)
        if self._h_s is None:
            return theta_exp, self._action_gate
        err = self._h_s + self._hdot_s * (t - self._t_s) - h_exp
        w = self.threshold_m
        if self._action_gate:
            held = abs(err) < w
            dz = err
        else:
            held = False
            dz = err - w if err > w else (err + w if err < -w else 0.0)
        off = self._k_h * dz + self._k_hdot * (self._hdot_s - self.climb_rate(t))
        m = self._max_off_rad
        off = m if off > m else (-m if off < -m else off)
        return theta_exp + off, held

    def _tick(self, step: int, sim) -> None:
        """The slow part, at the outer loop's rate and at dwell ends: scan, noise, theta_c."""
        t = step * self.dt_s
        if t >= self._next_dwell_s - 1e-9:
            if self._noise:
                self._dwell()
            else:
                self._next_dwell_s += self.dwell_time_s
        if t >= self._next_altimeter_s - 1e-9:
            self._read_altimeter(t, sim)
        if step >= self._next_outer_step:
            self._theta_c_rad, self._held = self.pitch_command_rad(t)
            self._next_outer_step = step + self._outer_steps
        self._next_tick = min(self._next_outer_step, self._step_of(self._next_dwell_s),
                              self._step_of(self._next_altimeter_s))

    def _step_of(self, t_s: float) -> int:
        return max(0, math.ceil(t_s / self.dt_s - 1e-9))

    def run_steps(self, sim, n: int) -> bool:
        """Advance the aircraft `n` JSBSim steps, the pilot acting before each; False if JSBSim
        stopped."""
        buf, gate, size = self._buf, self._gate, len(self._buf)
        m, f, g = self._m, self._f, 1.0 - self._f
        if self._read_pitch is None:
            self._read_pitch, self._write = sim.reader("pitch_rad"), sim.writer("elevator_motor_error_deg")
        read_pitch, write, run = self._read_pitch, self._write, sim.run_steps
        b0, b1, b2, a1, a2 = self._nm
        ll = self._ll is not None
        l0, l1, l2 = self._ll or (1.0, 0.0, 0.0)
        lx, ly = self._llx1, self._lly1
        k = self.pitch_gain_deg_per_deg
        through_nm = self.settings.motor_error_through_nm
        limited = self._rate != math.inf or self._limit != math.inf
        forcing, recorder = self.forcing, self.recorder
        x1, x2, y1, y2, hand = self._x1, self._x2, self._y1, self._y2, self.hand_deg
        remnant = self._remnant
        i = self._i
        step = sim.step_count
        try:
            for _ in range(n):
                if step >= self._next_tick:
                    self._tick(step, sim)
                theta = read_pitch()
                buf[i] = (theta + self._e_theta_now - self._theta_c_rad) * DEG_PER_RAD
                if remnant is not None:
                    buf[i] = remnant.observation(buf[i])
                gate[i] = self._held
                j = i - m
                if j < 0:
                    j += size
                j1 = j - 1 if j else size - 1
                i = i + 1 if i + 1 < size else 0
                if not gate[j]:
                    x = k * (g * buf[j] + f * buf[j1])
                    if ll:
                        ly = l0 * x + l1 * lx - l2 * ly
                        lx = x
                        x = ly
                    if remnant is not None:
                        x = remnant.motor(x)
                    if through_nm:
                        x += self._e_de_now
                    y = b0 * x + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2
                    x2, x1, y2, y1 = x1, x, y1, y
                    new = y if through_nm else y + self._e_de_now
                    if limited:
                        new = self._limited(hand, new)
                    hand = new
                if forcing is None:
                    write(hand)
                else:
                    d = forcing(step * self.dt_s)
                    write(hand + d)
                    recorder(step * self.dt_s, theta, hand, d)
                if not run(1):
                    return False
                step += 1
            return True
        finally:
            self._x1, self._x2, self._y1, self._y2, self.hand_deg, self._i = x1, x2, y1, y2, hand, i
            self._llx1, self._lly1 = lx, ly

    def _limited(self, prev: float, hand: float) -> float:
        if hand - prev > self._rate:
            hand = prev + self._rate
        elif prev - hand > self._rate:
            hand = prev - self._rate
        total = self.take_over_deg + hand
        if total > self._limit:
            hand = self._limit - self.take_over_deg
        elif total < -self._limit:
            hand = -self._limit - self.take_over_deg
        return hand


REMNANT_STREAM = 7
"""The key of the remnant's stream of the run's seed (``hfsim.seeds.child(seed, 7)``): its noise
is the run's alone, and drawing it leaves the other noise (``error_mode = "noise"``) unchanged."""


class _Remnant:
    """The remnant of a continuous pilot: white noise through a first-order lag of bandwidth
    ``remnant_bandwidth_rad_s`` (unit stationary variance, exactly, at any step), scaled at each
    step to ``sqrt(ratio)`` times the running standard deviation of the signal it is added to
    (an exponentially weighted variance with time constant ``remnant_window_s``)."""

    _BLOCK = 4096

    def __init__(self, s: ContinuousSettings, dt_s: float, seed):

        self._rng = np.random.default_rng(child(0 if seed is None else seed, REMNANT_STREAM))
        self._a = math.exp(-s.remnant_bandwidth_rad_s * dt_s)
        self._b = math.sqrt(1.0 - self._a * self._a)
        self._alpha = 1.0 - math.exp(-dt_s / s.remnant_window_s)
        self._ratio = {"observation": math.sqrt(s.observation_remnant_ratio), "motor": math.sqrt(s.motor_remnant_ratio)}
        self._state = {"observation": [0.0, 0.0, 0.0], "motor": [0.0, 0.0, 0.0]}  # mean, variance, noise
        self._draws, self._k = self._rng.standard_normal(self._BLOCK), 0

    def _add(self, channel: str, x: float) -> float:
        r = self._ratio[channel]
        if r == 0.0:
            return x
        st = self._state[channel]
        diff = x - st[0]
        st[0] += self._alpha * diff
        st[1] = (1.0 - self._alpha) * (st[1] + self._alpha * diff * diff)
        if self._k == self._BLOCK:
            self._draws, self._k = self._rng.standard_normal(self._BLOCK), 0
        st[2] = self._a * st[2] + self._b * float(self._draws[self._k])
        self._k += 1
        return x + r * math.sqrt(st[1]) * st[2]

    def observation(self, x: float) -> float:
        return self._add("observation", x)

    def motor(self, x: float) -> float:
        return self._add("motor", x)


def family(model: str, defaults: ContinuousSettings, names: tuple[str, ...]):
    """A continuous family's two functions of the :mod:`hfsim.pilots` interface."""

    def settings_from_mapping(table, field):
        return from_mapping(model, defaults, names, table, field)

    def make_agent(settings, factors, reference, start_time_s, take_over_deg, seed, *, scenario, dt_s):
        return ContinuousPilot(effective_settings(settings, factors), factors, reference,
                               scenario.reference_climb_rate_mps, start_time_s, take_over_deg, dt_s, seed)

    return settings_from_mapping, make_agent
