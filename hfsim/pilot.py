"""The pilot agent of Yang et al. (2014): perception, decision, action. Never imports jsbsim.

The agent is a small event-driven state machine. The flight loop asks it when its next event is
(:attr:`PilotAgent.next_event_time_s`), steps the aircraft to that time, and hands it the plant
(:meth:`PilotAgent.handle`). Between events JSBSim runs on its own; the agent only reads
instruments and writes its elevator command at events.

The cognitive loop (one channel: the pilot does one thing at a time):

1. **Perception** (Eqs 1-5): the gaze rests on indicator ``Q[i]`` for the dwell time ``t_d``; at
   the end of the dwell the pilot reads its states, each with its observation error added
   (``x_pec = x + e_x``), and moves to ``Q[i+1]``. No control change while dwelling.
2. **Decision** (Eq 6): after reading the attitude indicator or the altimeter (the airspeed
   indicator is scanned but never acted on: the autothrottle holds speed), the pilot compares the
   last perceived altitude with the altitude the reference expects now and decides to act when
   ``|h_pec - h_exp(now)| >= PCT_h``.
3. **Action** (Eqs 7-8): after the reaction time ``T_RT`` the pilot sets the elevator::

       theta_c  = theta_exp + K_ph (h_pec - h_exp) + K_ih (h_pec - h_exp) T_RT      (Eq 8)
       delta_e  = K_ptheta (theta_pec - theta_c) + K_itheta (theta_pec - theta_c) T_RT  (Eq 7)

   then resumes the scan with the next indicator. ``theta_exp`` is the pitch the reference
   trajectory asks for (trim pitch plus the reference climb angle), the pilot's mental model;
   ``delta_e`` is the deflection from the trim elevator, positive trailing edge down (nose down),
   so ``K_ph`` is negative (too high -> lower pitch). ``law = "integral"`` replaces the printed
   ``(...) T_RT`` terms by true integrals of the error over time.

The neuromuscular lag (Eq 9) and the elevator motor error (Eq 10) act in the aircraft's pilot-interface
system, every JSBSim step. The elevator motor error "occurs when the pilot tries to move the stick"
(section 2.4): it enters with the pilot's first action, not at the hand-over, and each action
sets it anew (the same bias, or a fresh draw with noise). Errors: with ``error_mode = "bias"`` (default) each error factor is a
constant bias on every reading (or action) of the flight; with ``"noise"`` it is the standard
deviation of independent per-reading (per-action) Gaussian noise drawn from the flight's seed.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, fields
from typing import NamedTuple, Protocol, TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import numpy as np

from .errors import check_number, check_table, must_be, unknown_name
from .factors import pilot_factors
from .units import DEG_PER_RAD, RAD_PER_DEG

__all__ = [
    "INDICATORS",
    "PAPER_SCAN_SEQUENCE",
    "PilotSettings",
    "Plant",
    "PilotEvent",
    "PilotAgent",
]

INDICATORS: dict[str, tuple[str, ...]] = {
    "attitude": ("pitch_rad", "roll_rad"),
    "altimeter": ("altitude_m",),
    "airspeed": ("airspeed_mps",),
    "glideslope": ("glideslope_deviation_m",),
}
"""Indicator -> the states the pilot reads from it. The glideslope indicator (a ``glideslope``
task) shows the deviation from the glide path; the pilot reads it as a height above (+) or below
the path, in metres (the needle's dots times the beam's height per dot at the present distance),
with the altitude observation error e_h added, and uses it where the altimeter's error h - h_exp
would be (Eqs 6 and 8)."""

PAPER_SCAN_SEQUENCE = ("attitude", "altimeter", "attitude", "airspeed", "attitude")
_DECISION_INDICATORS = frozenset({"attitude", "altimeter", "glideslope"})
_LAWS = ("as_printed", "integral")
_ERROR_MODES = ("bias", "noise")
_ALTITUDE_ERROR_AT = ("now", "reading")
_GATES = ("action", "outer_loop")
_OPTIONS_OFF = {"altitude_gate": "action", "motor_error_through_nm": False,
                "hand_limit_deg": math.inf, "hand_rate_limit_deg_s": math.inf}
"""The options every family has, at the discrete pilot's defaults (the paper's pilot): left out
of the manifest's settings when at these values, so datasets flown before them still resume."""


@dataclass(frozen=True)
class PilotSettings:
    """Settings of the pilot model that are not human factors.

    The default gains let an ideal pilot (no errors, 0.1 s dwell and reaction, 0.5 m threshold)
    track the paper scenario's climb with an FPI of 1.9 m (peak error 4 m at C), and make a slow
    pilot's sampled loop oscillate; see ``tests/test_flight.py`` and docs/model.md.
    """

    scan_sequence: tuple[str, ...] = PAPER_SCAN_SEQUENCE
    """Indicator scanning sequence Q (Eq 1), repeated."""
    pitch_kp_deg_per_deg: float = 2.0
    """K_ptheta: elevator per degree of pitch error. [deg/deg]"""
    pitch_ki_deg_per_deg_s: float = 1.0
    """K_itheta: multiplies the pitch error times T_RT (or its integral). [deg/(deg s)]"""
    altitude_kp_deg_per_m: float = -0.04
    """K_ph: pitch command per metre of altitude error; negative. [deg/m]"""
    altitude_ki_deg_per_m_s: float = -0.04
    """K_ih: multiplies the altitude error times T_RT (or its integral). [deg/(m s)]"""
    max_pitch_command_offset_deg: float = 10.0
    """The commanded pitch stays within this of theta_exp. [deg]"""
    law: str = "as_printed"
    """``as_printed`` (Eqs 7-8 as printed: the error times T_RT) or ``integral``."""
    error_mode: str = "bias"
    """``bias``: each error factor is a constant of the flight; ``noise``: it is the standard
    deviation of per-reading (per-action) noise."""
    neuromuscular_time_constant_s: float = 0.2
    """tau_NS of the neuromuscular lag (Eq 9). [s]"""
    altitude_error_at: str = "now"
    """Where the expected altitude h_exp of Eq 6 is taken: ``now`` (the reference at the moment
    of the decision or action, against the last altimeter reading, which is then up to one scan
    cycle old) or ``reading`` (the reference at the moment of that reading: the error the pilot
    saw, not what it has become since)."""
    altitude_gate: str = "action"
    """What Eq 6's threshold PCT_h gates: ``action`` (the paper's reading: inside it the pilot
    does not act at all) or ``outer_loop`` (the pilot acts at every attitude and altimeter
    decision, and PCT_h is a dead zone on the altitude error of Eq 8 only, as the continuous
    families read it)."""
    motor_error_through_nm: bool = False
    """``false`` (Eq 10): e_de is added to the elevator after the neuromuscular lag; ``true``:
    it is added to the command, before the lag."""
    hand_limit_deg: float = math.inf
    """Hand authority: each command is clipped so that the hand (the command, with the elevator
    motor error) stays within +- this; off by default. [deg]"""
    hand_rate_limit_deg_s: float = math.inf
    """Hand rate limit: each command is clipped to within ``rate tau_NS`` of where the lagged
    hand is at the action, so the first-order lag's output never moves faster than this; off by
    default. [deg/s]"""

    def __post_init__(self):
        _check_settings(asdict(self), "pilot")

    @classmethod
    def from_mapping(cls, table: Mapping[str, object] | None, field: str = "pilot") -> PilotSettings:
        """Build from a TOML table; every key is checked and named in errors."""
        if not table:
            return cls()
        if not isinstance(table, Mapping):
            raise must_be(field, "a table", table)
        known = {f.name: f for f in fields(cls)}
        kwargs: dict[str, object] = {}
        for key, value in table.items():
            if key not in known:
                raise unknown_name(f"setting in {field}", key, known)
            if key == "scan_sequence":
                if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
                    raise must_be(f"{field}.{key}", "a list of indicator names", value)
                value = tuple(value)
            elif key in ("law", "error_mode", "altitude_error_at", "altitude_gate"):
                if not isinstance(value, str):
                    raise must_be(f"{field}.{key}", "a string", value)
            elif key == "motor_error_through_nm":
                if not isinstance(value, bool):
                    raise must_be(f"{field}.{key}", "true or false", value)
            else:
                value = check_number(f"{field}.{key}", value, finite=key not in ("hand_limit_deg", "hand_rate_limit_deg_s"))
            kwargs[key] = value
        _check_settings({**asdict(cls()), **kwargs}, field)  # named with the caller's prefix
        return cls(**kwargs)

    @classmethod
    def checked_table(cls, table: object, field: str = "pilot") -> dict[str, object] | None:
        """A config file's ``[pilot]`` table, validated, as a copy to keep (None stays None)."""
        if table is None:
            return None
        table = check_table(field, table)
        cls.from_mapping(table, field=field)
        return copy.deepcopy(table)

    def to_dict(self) -> dict[str, object]:
        """Plain data for the manifest: the options at their paper defaults are left out (the
        dict datasets flown before they existed recorded), an infinite limit is null."""
        d = asdict(self)
        d["scan_sequence"] = list(self.scan_sequence)
        for name, off in _OPTIONS_OFF.items():
            if d[name] == off:
                del d[name]
            elif isinstance(d[name], float) and math.isinf(d[name]):
                d[name] = None
        return d


def _check_settings(values: Mapping[str, object], field: str) -> None:
    """The checks of a PilotSettings' values that go beyond their types, errors named under `field`."""
    for name in values["scan_sequence"]:
        if name not in INDICATORS:
            raise unknown_name(f"indicator in {field}.scan_sequence", name, INDICATORS)
    if not values["scan_sequence"]:
        raise must_be(f"{field}.scan_sequence", "a non-empty list of indicators", [])
    if values["law"] not in _LAWS:
        raise unknown_name(f"law in {field}.law", values["law"], _LAWS)
    if values["error_mode"] not in _ERROR_MODES:
        raise unknown_name(f"error mode in {field}.error_mode", values["error_mode"], _ERROR_MODES)
    if values["altitude_error_at"] not in _ALTITUDE_ERROR_AT:
        raise unknown_name(f"choice in {field}.altitude_error_at", values["altitude_error_at"], _ALTITUDE_ERROR_AT)
    check_number(f"{field}.neuromuscular_time_constant_s", values["neuromuscular_time_constant_s"], low=0, low_open=True)
    check_number(f"{field}.max_pitch_command_offset_deg", values["max_pitch_command_offset_deg"],
                 low=0, low_open=True, finite=False)
    if values["altitude_gate"] not in _GATES:
        raise unknown_name(f"choice in {field}.altitude_gate", values["altitude_gate"], _GATES)
    if not isinstance(values["motor_error_through_nm"], bool):
        raise must_be(f"{field}.motor_error_through_nm", "true or false", values["motor_error_through_nm"])
    check_number(f"{field}.hand_limit_deg", values["hand_limit_deg"], low=0, low_open=True, finite=False, unit="deg")
    check_number(f"{field}.hand_rate_limit_deg_s", values["hand_rate_limit_deg_s"], low=0, low_open=True,
                 finite=False, unit="deg/s")


class Plant(Protocol):
    """What the pilot sees and moves: the aircraft's instruments and the elevator."""

    def read(self, name: str) -> float:
        """A state by canonical SI name (``altitude_m``, ``pitch_rad``, ...), displayed without delay."""

    def write(self, name: str, value: float) -> None:
        """Set a command: ``pilot_elevator_command_deg`` or ``elevator_motor_error_deg``."""


class PilotEvent(NamedTuple):
    """One thing the pilot did, for the trajectory record."""

    time_s: float
    kind: str
    """``reading``, ``decision`` or ``action``."""
    indicator: str
    """The indicator read (for readings and decisions), ``elevator`` for actions."""
    value: float
    """The perceived altitude (altimeter) or pitch (attitude) [m or rad]; the commanded
    elevator for actions [deg]; the perceived altitude error for decisions [m]."""


ReferenceFn = Callable[[float], tuple[float, float]]
"""time_s -> (expected altitude [m], expected pitch [rad])"""


class PilotAgent:
    """The pilot of one flight.

    Parameters
    ----------
    settings
        Gains, law, error mode.
    factors
        The six human factors by canonical name (validated by the caller).
    reference
        The pilot's expectation: time -> (altitude [m], pitch [rad]).
    start_time_s
        When the pilot takes the controls (point B); the first dwell starts then. [s]
    initial_elevator_deg
        The elevator command the pilot takes over (the autopilot's last one). [deg]
    seed
        Seed of the per-reading noise (used only with ``error_mode = "noise"``).
    """

    def __init__(
        self,
        settings: PilotSettings,
        factors: Mapping[str, float],
        reference: ReferenceFn,
        start_time_s: float,
        initial_elevator_deg: float = 0.0,
        seed: int | np.random.SeedSequence | None = None,
    ):
        self.settings = settings
        self.reference = reference
        (self.dwell_time_s, self._pitch_error_rad, self._altitude_error_m, self.threshold_m, self.reaction_time_s,
         self._motor_error_deg) = pilot_factors(factors)
        self._noise = settings.error_mode == "noise"

        self._rng = np.random.default_rng(seed)

        self.scan_index = 0
        self.next_event_time_s = start_time_s + self.dwell_time_s
        self._pending_action = False
        self.perceived: dict[str, float] = {}
        self._altimeter_time_s = start_time_s
        self._error_at_reading = settings.altitude_error_at == "reading"
        self._glideslope = "glideslope" in settings.scan_sequence
        self._every_decision = settings.altitude_gate == "outer_loop"
        self._limited = settings.hand_limit_deg != math.inf or settings.hand_rate_limit_deg_s != math.inf
        self._hand_deg = self._hand_command_deg = float(initial_elevator_deg)  # the lag's model (limits)
        self.elevator_command_deg = float(initial_elevator_deg)
        self._last_action_time_s = start_time_s
        self._pitch_integral_deg_s = 0.0
        self._altitude_integral_m_s = 0.0
        self.events: list[PilotEvent] = []
        self.n_readings = 0
        self.n_actions = 0

    # --- errors ------------------------------------------------------------------------------
    def _observation_error(self, state: str) -> float:
        size = {"pitch_rad": self._pitch_error_rad, "altitude_m": self._altitude_error_m,
                "glideslope_deviation_m": self._altitude_error_m}.get(state, 0.0)
        if self._noise and size != 0.0:
            return float(self._rng.normal(0.0, abs(size)))
        return size

    def motor_error_deg(self) -> float:
        """The elevator motor error of the next action (the constant bias, or a fresh noise draw)."""
        if self._noise and self._motor_error_deg != 0.0:
            return float(self._rng.normal(0.0, abs(self._motor_error_deg)))
        return self._motor_error_deg

    def _write_hand(self, now_s: float, plant: Plant, motor_deg: float) -> None:
        """The command with the options: the elevator motor error before the lag, the hand limits."""
        s = self.settings
        through = s.motor_error_through_nm
        command = self.elevator_command_deg + (motor_deg if through else 0.0)
        if self._limited:
            tau = s.neuromuscular_time_constant_s
            # where the lagged hand is now: the lag's exact response to the commands held so far
            self._hand_deg = self._hand_command_deg + (self._hand_deg - self._hand_command_deg) * math.exp(
                -(now_s - self._last_action_time_s) / tau)
            step = s.hand_rate_limit_deg_s * tau
            command = min(max(command, self._hand_deg - step), self._hand_deg + step)
            after = 0.0 if through else motor_deg  # the hand is the lagged command plus this
            command = min(max(command, -s.hand_limit_deg - after), s.hand_limit_deg - after)
            self._hand_command_deg = command
            if not through:
                self.elevator_command_deg = command
        if through:
            self.elevator_command_deg = command
        plant.write("pilot_elevator_command_deg", command)
        plant.write("elevator_motor_error_deg", 0.0 if through else motor_deg)

    # --- the cognitive loop ------------------------------------------------------------------
    @property
    def current_indicator(self) -> str:
        return self.settings.scan_sequence[self.scan_index % len(self.settings.scan_sequence)]

    def handle(self, now_s: float, plant: Plant) -> None:
        """Carry out the event due at `now_s` (the flight loop calls this at next_event_time_s)."""
        if self._pending_action:
            self._act(now_s, plant)
            self._pending_action = False
            self._next_indicator(now_s)
            return
        indicator = self.current_indicator
        self._read(now_s, indicator, plant)
        if indicator in _DECISION_INDICATORS and self._decide(now_s, indicator):
            self._pending_action = True
            self.next_event_time_s = now_s + self.reaction_time_s
            return
        self._next_indicator(now_s)

    def _next_indicator(self, now_s: float) -> None:
        self.scan_index += 1
        self.next_event_time_s = now_s + self.dwell_time_s

    def _read(self, now_s: float, indicator: str, plant: Plant) -> None:
        for state in INDICATORS[indicator]:
            self.perceived[state] = plant.read(state) + self._observation_error(state)
        if indicator == "altimeter":
            self._altimeter_time_s = now_s
        self.n_readings += 1
        shown = "altitude_m" if indicator == "altimeter" else INDICATORS[indicator][0]
        self.events.append(PilotEvent(now_s, "reading", indicator, self.perceived[shown]))

    def altitude_error_m(self, now_s: float) -> float | None:
        """Last perceived altitude minus the expected altitude (None before a reading): the
        reference now, or at the time of that reading (``altitude_error_at``)."""
        if self._glideslope:
            return self.perceived.get("glideslope_deviation_m")
        if "altitude_m" not in self.perceived:
            return None
        expected_m, _ = self.reference(self._altimeter_time_s if self._error_at_reading else now_s)
        return self.perceived["altitude_m"] - expected_m

    def _decide(self, now_s: float, indicator: str) -> bool:
        """Eq 6: act when the perceived altitude error reaches the threshold."""
        error_m = self.altitude_error_m(now_s)
        if error_m is None or "pitch_rad" not in self.perceived:
            return False
        act = self._every_decision or abs(error_m) >= self.threshold_m
        if act:
            self.events.append(PilotEvent(now_s, "decision", indicator, error_m))
        return act

    def _act(self, now_s: float, plant: Plant) -> None:
        """Eqs 7-8, then write the command (and, with noise, this action's elevator motor error)."""
        s = self.settings
        error_m = self.altitude_error_m(now_s)
        if self._every_decision:  # PCT_h a dead zone on the altitude term only
            w = self.threshold_m
            error_m = error_m - w if error_m > w else (error_m + w if error_m < -w else 0.0)
        _, pitch_expected_rad = self.reference(now_s)
        if s.law == "integral":
            elapsed_s = now_s - self._last_action_time_s
            self._altitude_integral_m_s += error_m * elapsed_s
            altitude_term_m = self._altitude_integral_m_s
        else:
            altitude_term_m = error_m * self.reaction_time_s
        offset_deg = s.altitude_kp_deg_per_m * error_m + s.altitude_ki_deg_per_m_s * altitude_term_m
        limit = s.max_pitch_command_offset_deg
        offset_deg = min(max(offset_deg, -limit), limit)
        pitch_command_rad = pitch_expected_rad + offset_deg * RAD_PER_DEG

        pitch_error_deg = (self.perceived["pitch_rad"] - pitch_command_rad) * DEG_PER_RAD
        if s.law == "integral":
            self._pitch_integral_deg_s += pitch_error_deg * (now_s - self._last_action_time_s)
            pitch_term = self._pitch_integral_deg_s
        else:
            pitch_term = pitch_error_deg * self.reaction_time_s
        self.elevator_command_deg = s.pitch_kp_deg_per_deg * pitch_error_deg + s.pitch_ki_deg_per_deg_s * pitch_term
        motor_deg = self.motor_error_deg()
        if s.motor_error_through_nm or self._limited:
            self._write_hand(now_s, plant, motor_deg)
        else:
            plant.write("pilot_elevator_command_deg", self.elevator_command_deg)
            plant.write("elevator_motor_error_deg", motor_deg)
        self._last_action_time_s = now_s
        self.n_actions += 1
        self.events.append(PilotEvent(now_s, "action", "elevator", self.elevator_command_deg))
