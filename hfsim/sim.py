"""Sim: the JSBSim session of one flight. The only module that imports jsbsim at run time.

It loads the composed model of an :class:`~hfsim.aircraft.AircraftSpec`, trims it, steps it, and
reads and writes its properties through the aircraft's signal map, so that the rest of hfsim
speaks SI names (``altitude_m``, ``pitch_rad``) and never a property string.

An ``FGFDMExec`` cannot be pickled: build a Sim inside the process that flies it.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from .aircraft import TRIM_MODES, AircraftSpec, ComposedModel, compose
from .atmosphere import air_path_angle_rad
from .errors import ConfigError, TrimError, unknown_name
from .units import FT_PER_M

__all__ = ["Sim", "TrimPoint"]


@dataclass(frozen=True)
class TrimPoint:
    """The trimmed state at A."""

    altitude_m: float
    airspeed_mps: float
    pitch_rad: float
    alpha_rad: float
    throttle_norm: float
    elevator_deg: float


def _new_exec(root_dir: str, verbose: bool):
    # on use: JSBSim loads only where a flight is built
    import jsbsim

    # JSBSim prints its banner while the executive is built unless JSBSIM_DEBUG is 0; set it for
    # that moment only, so that the user's environment (and child processes) stay as they were.
    old = os.environ.get("JSBSIM_DEBUG")
    os.environ["JSBSIM_DEBUG"] = "1" if verbose else "0"
    try:
        fdm = jsbsim.FGFDMExec(root_dir, None)
    finally:
        if old is None:
            del os.environ["JSBSIM_DEBUG"]
        else:
            os.environ["JSBSIM_DEBUG"] = old
    fdm.set_debug_level(1 if verbose else 0)
    return fdm


class Sim:
    """One JSBSim flight of one aircraft.

    Parameters
    ----------
    aircraft
        The aircraft definition; its model is composed (or found in the cache) here.
    tunables
        Model settings to change, by the aircraft's tunable names (e.g. ``sas_alpha_gain_deg_per_deg``).
    model
        The composed model, where the caller has it already (composing parses the stock XML).
    verbose
        Let JSBSim's console messages through.
    """

    def __init__(
        self,
        aircraft: AircraftSpec,
        tunables=None,
        *,
        model: ComposedModel | None = None,
        verbose: bool = False,
    ):
        self.aircraft = aircraft
        model = model or compose(aircraft)
        self._fdm = fdm = _new_exec(str(model.root_dir), verbose)
        if not fdm.load_model(model.model):
            raise TrimError(f"JSBSim could not load the aircraft model {model.model!r}")
        fdm.set_dt(aircraft.dt_s)
        self.dt_s = aircraft.dt_s
        pm = fdm.get_property_manager()

        def node(prop: str):
            n = pm.get_node(prop, False)
            if n is None:
                raise TrimError(f"aircraft {aircraft.name!r}: JSBSim has no property {prop!r}")
            return n

        for prop, _ in aircraft.properties:
            if pm.get_node(prop, False) is None:
                raise ConfigError(f"aircraft {aircraft.name!r}: aircraft.properties {prop!r} is not a property "
                                  f"of JSBSim model {aircraft.jsbsim_model!r} (remove it from {aircraft.source.name})")
        self._read = {k: (node(s.property).get_double_value, s.scale) for k, s in aircraft.signals.items()}
        self._write = {k: (node(s.property).set_double_value, s.scale) for k, s in aircraft.commands.items()}
        # the airframe's values of hfsim's system settings, then the study's tunables: JSBSim's
        # reset puts every declared property back to its system file's value, so reset() sets them again
        self._fixed = [(node(prop).set_double_value, value) for prop, value in aircraft.settings]
        for name, value in (tunables or {}).items():
            if name not in aircraft.tunables:
                raise unknown_name("tunable", name, aircraft.tunables)
            self._fixed.append((node(aircraft.tunables[name]).set_double_value, float(value)))
        for put, value in self._fixed:
            put(value)
        self._run = fdm.run
        self.step_count = 0
        self._initial_commands = {name: self.read_command(name) for name in self._write}

    def reset(self) -> None:
        """Back to before the trim, for the next flight: JSBSim's initial conditions, and every
        command at the value its system file declares. A reset executive flies bit for bit as a
        new one (tested), without loading the model again."""
        self._fdm.reset_to_initial_conditions(0)
        for put, value in self._fixed:
            put(value)
        for name, value in self._initial_commands.items():
            put, _ = self._write[name]
            put(value)
        self.step_count = 0

    def read_command(self, name: str) -> float:
        """The current value of a command's property, in JSBSim's unit (for :meth:`reset`)."""
        return self._fdm[self.aircraft.commands[name].property]

    # --- properties in SI --------------------------------------------------------------------
    def read(self, name: str) -> float:
        """The value of a signal, in the unit its name carries."""
        get, scale = self._read[name]
        return get() * scale

    def write(self, name: str, value: float) -> None:
        """Set a command, given in the unit its name carries."""
        put, scale = self._write[name]
        put(value * scale)

    def reader(self, name: str):
        """A zero-argument function that reads one signal (for hot loops)."""
        get, scale = self._read[name]
        if scale == 1.0:
            return get
        return lambda: get() * scale

    def writer(self, name: str):
        """A one-argument function that sets one command (for hot loops)."""
        put, scale = self._write[name]
        if scale == 1.0:
            return put
        return lambda value: put(value * scale)

    @property
    def time_s(self) -> float:
        return self.step_count * self.dt_s

    # --- trim and stepping --------------------------------------------------------------------
    def trim(self, altitude_m: float, airspeed_mps: float, heading_deg: float = 0.0, *,
             flight_path_deg: float = 0.0, terrain_elevation_m: float | None = None,
             head_wind_mps: float = 0.0) -> TrimPoint:
        """Trim in straight flight, level or on a flight path of `flight_path_deg` (negative: a
        descent), over terrain at `terrain_elevation_m` (default JSBSim's 0), at a true airspeed
        of `airspeed_mps` in a steady head wind of `head_wind_mps` (negative: a tail wind); raise
        TrimError if JSBSim cannot. `flight_path_deg` is the path over the ground (a glide path):
        in a wind the air-mass path differs (:func:`hfsim.atmosphere.air_path_angle_rad`). Level
        flight is JSBSim's full trim; a descent its longitudinal trim (wings level: the full trim
        fails on the lateral axes in a descent on some headings), the wing leveler then holding
        the wings."""
        fdm = self._fdm
        if terrain_elevation_m is not None:
            fdm["ic/terrain-elevation-ft"] = terrain_elevation_m * FT_PER_M
        fdm["ic/h-sl-ft"] = altitude_m * FT_PER_M
        if head_wind_mps or self._ic_wind:
            self._wind_ic(airspeed_mps, heading_deg, flight_path_deg, head_wind_mps)
        else:  # still air, as always (the paper's flights, bit for bit)
            fdm["ic/vt-fps"] = airspeed_mps * FT_PER_M
            fdm["ic/gamma-deg"] = flight_path_deg
            fdm["ic/psi-true-deg"] = heading_deg
        for prop, value in self.aircraft.properties:
            fdm[prop] = value
        if not fdm.run_ic():
            raise TrimError(f"JSBSim could not initialise {self.aircraft.name!r} at A")
        for prop, value in self.aircraft.properties:  # run_ic may reset some of them
            fdm[prop] = value
        try:
            # a descent trims longitudinally (wings level): the full trim fails on the lateral axes
            # in a descent on some headings
            mode = TRIM_MODES[self.aircraft.trim_mode] if flight_path_deg == 0.0 else TRIM_MODES["longitudinal"]
            fdm.do_trim(mode)  # success is raising nothing
        except Exception as exc:  # jsbsim.TrimFailureError, or a generic RuntimeError
            reason = " ".join(str(exc).split()) or type(exc).__name__
            raise TrimError(
                f"JSBSim could not trim {self.aircraft.name!r} at {altitude_m:g} m, {airspeed_mps:g} m/s "
                f"({self.aircraft.trim_mode} trim): {reason}; hint: choose a trim point inside "
                f"the airframe's envelope (the scenario's [trim]), or set [trim] mode in {self.aircraft.source.name}"
            ) from None
        point = TrimPoint(
            altitude_m=self.read("altitude_m"),
            airspeed_mps=self.read("airspeed_mps"),
            pitch_rad=self.read("pitch_rad"),
            alpha_rad=self.read("alpha_rad"),
            throttle_norm=self.read("throttle_norm"),
            elevator_deg=self.read("elevator_deg"),
        )
        if not all(math.isfinite(v) for v in vars(point).values()):
            raise TrimError(f"JSBSim's trim of {self.aircraft.name!r} gave a non-finite state")
        return point

    _ic_wind = False
    """True once an initial condition has held a wind (the next still-air trim clears it)."""

    def _wind_ic(self, airspeed_mps: float, heading_deg: float, ground_path_deg: float, head_wind_mps: float) -> None:
        """JSBSim's initial conditions for a steady head wind: the air velocity at `airspeed_mps`
        on the air-mass path that flies `ground_path_deg` over the ground, and the wind.

        JSBSim's FGInitialCondition takes its wind as the initial airspeed vector minus the ground
        velocity (``ic/vw-*``), while FGWinds and FGAuxiliary, which fly, take the air mass's
        velocity, the ground velocity minus the airspeed vector: the two differ in sign, so the
        aircraft flies at the initial airspeed vector minus twice the wind. The initial airspeed
        vector asked for is therefore the wanted one plus twice the wind (docs/model.md, "Wind"):
        FGWinds then holds the wind as given and the aircraft flies at `airspeed_mps` on its
        air-mass path, which JSBSim's trim keeps (it varies the pitch and the angle of attack
        about the initial velocity)."""
        fdm = self._fdm
        gamma_air = air_path_angle_rad(math.radians(ground_path_deg), airspeed_mps, head_wind_mps)
        # the heading first (turning the initial body moves the ground velocity, not the wind),
        # then no wind, so that the airspeed vector points along the heading whatever came before
        fdm["ic/psi-true-deg"] = heading_deg
        fdm["ic/vw-mag-fps"] = 0.0
        fdm["ic/vt-fps"] = airspeed_mps * FT_PER_M
        fdm["ic/gamma-deg"] = math.degrees(gamma_air)
        self._ic_wind = bool(head_wind_mps)
        if not head_wind_mps:
            return
        # JSBSim's initial wind vector: the air mass's velocity, from ahead for a head wind
        fdm["ic/vw-mag-fps"] = abs(head_wind_mps) * FT_PER_M
        fdm["ic/vw-dir-deg"] = heading_deg + (180.0 if head_wind_mps > 0 else 0.0)
        along_mps = airspeed_mps * math.cos(gamma_air) - 2.0 * head_wind_mps
        up_mps = airspeed_mps * math.sin(gamma_air)
        fdm["ic/vt-fps"] = math.hypot(along_mps, up_mps) * FT_PER_M  # keeps the wind, scales the airspeed vector
        fdm["ic/gamma-deg"] = math.degrees(math.atan2(up_mps, along_mps))

    def ground_velocity_mps(self) -> tuple[float, float]:
        """The ground speed and the climb rate over the ground, now. [m/s]"""
        fdm = self._fdm
        return fdm["velocities/vg-fps"] / FT_PER_M, fdm["velocities/h-dot-fps"] / FT_PER_M

    # --- the atmosphere (hfsim.atmosphere) -----------------------------------------------------
    _TURBULENCE_TYPES = {"none": 0, "milspec": 3, "tustin": 4}  # JSBSim's FGWinds tType
    _CALM = ("atmosphere/turbulence/milspec/severity", "atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps",
             "atmosphere/turb-type", "atmosphere/turb-north-fps", "atmosphere/turb-east-fps",
             "atmosphere/turb-down-fps", "atmosphere/cosine-gust/magnitude-ft_sec")

    def calm(self) -> None:
        """No turbulence and no gust, as a new executive has them (before a trim)."""
        if not hasattr(self, "_calm_values"):
            self._calm_values = {p: self._fdm[p] for p in self._CALM}
        for prop, value in self._calm_values.items():
            self._fdm[prop] = value

    def set_turbulence(self, model: str, severity_index: int, wind_at_20ft_mps: float, seed: int) -> None:
        """Turn on JSBSim's turbulence `model` (after the trim), its generator seeded by `seed`."""
        fdm = self._fdm
        fdm["simulation/randomseed"] = int(seed)
        fdm["atmosphere/turb-type"] = self._TURBULENCE_TYPES[model]
        fdm["atmosphere/turbulence/milspec/severity"] = int(severity_index)
        fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = wind_at_20ft_mps * FT_PER_M

    def start_gust(self, up_mps: float, ramp_s: float, hold_s: float) -> None:
        """Start JSBSim's one-minus-cosine gust, vertical (positive up), now."""
        fdm = self._fdm
        fdm["atmosphere/cosine-gust/frame"] = 3  # the local (north-east-down) frame
        fdm["atmosphere/cosine-gust/X-velocity-ft_sec"] = 0.0
        fdm["atmosphere/cosine-gust/Y-velocity-ft_sec"] = 0.0
        fdm["atmosphere/cosine-gust/Z-velocity-ft_sec"] = -1.0 if up_mps >= 0 else 1.0
        fdm["atmosphere/cosine-gust/magnitude-ft_sec"] = abs(up_mps) * FT_PER_M
        fdm["atmosphere/cosine-gust/startup-duration-sec"] = ramp_s
        fdm["atmosphere/cosine-gust/steady-duration-sec"] = hold_s
        fdm["atmosphere/cosine-gust/end-duration-sec"] = ramp_s
        fdm["atmosphere/cosine-gust/start"] = 1

    def along_track_reader(self, heading_deg: float):
        """A zero-argument function: the distance flown from the trim point along `heading_deg`. [m]"""
        psi = math.radians(heading_deg)
        north = self._fdm.get_property_manager().get_node("position/distance-from-start-lat-mt", False)
        east = self._fdm.get_property_manager().get_node("position/distance-from-start-lon-mt", False)
        c, s = math.cos(psi), math.sin(psi)
        get_n, get_e = north.get_double_value, east.get_double_value
        return lambda: get_n() * c + get_e() * s

    def density_ratio_reader(self):
        """A zero-argument function: the air density over its sea-level value, rho/rho_0. [1]"""
        return self._fdm.get_property_manager().get_node("atmosphere/sigma", False).get_double_value

    def run_steps(self, n: int) -> bool:
        """Advance `n` JSBSim steps; False if JSBSim stopped (its run() returned False)."""
        run = self._run
        for _ in range(n):
            if not run():
                self.step_count += 1
                return False
        self.step_count += n
        return True
