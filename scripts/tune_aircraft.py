"""Tune an airframe by hfsim's stated rule, and print the TOML tables it gives.

    python scripts/tune_aircraft.py AIRCRAFT [--scenario S]

The rule (docs/guide/aircraft.md), applied in this order and never toward a campaign target:

1. **SAS.** A statically stable airframe (its bare short period, K_alpha = K_q = 0, has a real
   frequency) keeps K_alpha = 0; K_q is found by bisection so that the short-period damping ratio
   of ``hfsim aircraft check``'s elevator steps is 0.70 (+- 0.005). Where the bare airframe is
   damped 0.70 or more, K_q = 0.
2. **Pitch plant.** ``hfsim aircraft check`` with that SAS fits ``[pitch_plant]``.
3. **Discrete pilot.** K_ptheta and K_itheta of the paper (2.0 and 1.0) are scaled by one factor c
   so that the describing-function loop of the discrete pilot at the Table 1 medians has a phase
   margin of 45 deg on the fitted plant (the paper's gains give 44.9 deg on the F-16's).
4. **Continuous pilots.** ``gain_rule = "phase_margin"`` at 45 deg on the fitted plant.
5. **Outer (altitude) loop.** Every family's altitude and climb-rate gains are the F-16's times
   263 m/s / V (the trim airspeed): the same climb rate commanded per metre of altitude error.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math

F16_AIRSPEED_MPS = 263.0
TARGET_DAMPING = 0.70
TARGET_PHASE_MARGIN_DEG = 45.0


def _damping(spec, scenario, k_q: float) -> tuple[float, float]:
    from hfsim.studies.aircraft_check.check import check_aircraft

    out, _ = check_aircraft(spec, scenario, tunables={"sas_alpha_gain_deg_per_deg": 0.0,
                                                      "sas_pitch_rate_gain_deg_per_deg_s": k_q})
    return out["short_period_frequency_rad_s"], out["short_period_damping_ratio"]


def tune_sas(spec, scenario) -> float:
    w0, z0 = _damping(spec, scenario, 0.0)
    print(f"bare airframe: short period {w0:.3f} rad/s, damping {z0:.3f}")
    if z0 >= TARGET_DAMPING:
        return 0.0
    low, high = 0.0, 0.05
    while _damping(spec, scenario, high)[1] < TARGET_DAMPING:
        low, high = high, 2.0 * high
        if high > 20.0:
            raise SystemExit("no K_q up to 20 deg/(deg/s) damps the short period to 0.70")
    for _ in range(30):
        mid = 0.5 * (low + high)
        w, z = _damping(spec, scenario, mid)
        if abs(z - TARGET_DAMPING) < 0.005:
            return round(mid, 4)
        low, high = (mid, high) if z < TARGET_DAMPING else (low, mid)
    return round(0.5 * (low + high), 4)


def discrete_scale(plant) -> float:
    """c giving the discrete pilot's describing-function loop 45 deg of phase margin."""
    from scipy.optimize import brentq

    from hfsim.pilot import PilotSettings
    from hfsim.studies.identify.analytic import describing_function_margins
    from hfsim.studies.identify.run import median_factors

    m = median_factors()
    base = PilotSettings()

    def margin(c: float) -> float:
        s = dataclasses.replace(base, pitch_kp_deg_per_deg=base.pitch_kp_deg_per_deg * c,
                                pitch_ki_deg_per_deg_s=base.pitch_ki_deg_per_deg_s * c)
        pm = describing_function_margins(m["dwell_time_s"], m["reaction_time_s"], settings=s, plant=plant)
        return (pm["phase_margin_deg"] if pm["phase_margin_deg"] is not None else 90.0) - TARGET_PHASE_MARGIN_DEG

    grid = [0.05 * 1.25 ** k for k in range(40)]
    for a, b in zip(grid, grid[1:]):
        if margin(a) > 0 >= margin(b):
            return brentq(margin, a, b, xtol=1e-4)
    raise SystemExit("no scale of the discrete gains gives 45 deg of phase margin")


def main() -> None:
    from hfsim.aircraft import load_aircraft
    from hfsim.pilots.plant import PitchPlant
    from hfsim.scenario import load_scenario
    from hfsim.studies.aircraft_check.check import check_aircraft

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("aircraft")
    parser.add_argument("--scenario", default=None)
    args = parser.parse_args()
    spec = load_aircraft(args.aircraft)
    scenario = args.scenario or spec.default_scenario
    sc = load_scenario(scenario)
    k_q = tune_sas(spec, scenario)
    settings = [(p, v) for p, v in spec.settings if p not in ("hfsim/sas/alpha-gain-deg_deg",
                                                               "hfsim/sas/pitch-rate-gain-deg_degps")]
    tuned = dataclasses.replace(spec, settings=(*settings, ("hfsim/sas/alpha-gain-deg_deg", 0.0),
                                                ("hfsim/sas/pitch-rate-gain-deg_degps", k_q)))
    out, _ = check_aircraft(tuned, scenario)
    plant = out["pitch_plant"]
    poles = []
    for p in plant["poles"]:
        poles += [complex(*p), complex(p[0], -p[1])] if isinstance(p, list) else [p]
    c = discrete_scale(PitchPlant(plant["gain"], tuple(plant["zeros"]), tuple(poles), plant["delay_s"]))
    v = F16_AIRSPEED_MPS / sc.airspeed_mps
    print(json.dumps({k: out[k] for k in ("short_period_frequency_rad_s", "short_period_damping_ratio",
                                           "pitch_bandwidth_rad_s", "nz_per_hand_g_per_deg")}, indent=1))
    print(f"\n[sas]\nalpha_gain_deg_per_deg = 0.0\npitch_rate_gain_deg_per_deg_s = {k_q:g}")
    print(f"\n[pitch_plant]   # fit error <= {plant['fit_max_error_db']:.1f} dB, {plant['fit_max_error_deg']:.1f} deg")
    print(f"gain = {plant['gain']:.4f}\nzeros = {[round(z, 4) for z in plant['zeros']]}")
    print("poles = [" + ", ".join(f"[{p[0]:.4f}, {p[1]:.4f}]" if isinstance(p, list) else f"{p:.4f}"
                                  for p in plant["poles"]) + "]")
    print(f"delay_s = {plant['delay_s']:.4f}")
    print(f"\n[pilot.discrete]\npitch_kp_deg_per_deg = {2.0 * c:.4f}\npitch_ki_deg_per_deg_s = {1.0 * c:.4f}")
    print(f"altitude_kp_deg_per_m = {-0.04 * v:.4f}\naltitude_ki_deg_per_m_s = {-0.04 * v:.4f}")
    for family in ("crossover", "precision"):
        print(f"\n[pilot.{family}]\ngain_rule = \"phase_margin\"\ntarget_phase_margin_deg = {TARGET_PHASE_MARGIN_DEG:g}")
        print(f"altitude_gain_deg_per_m = {-0.04 * v:.4f}\nclimb_rate_gain_deg_per_m_s = {-0.15 * v:.4f}")
    if not math.isfinite(k_q):
        raise SystemExit(1)


if __name__ == "__main__":
    main()
