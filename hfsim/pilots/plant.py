"""The identified pitch plant of an airframe: hand elevator to pitch attitude."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PitchPlant", "F16_PITCH_PLANT", "plant_of"]


@dataclass(frozen=True)
class PitchPlant:
    """theta/delta_hand = gain prod(s - z)/prod(s - p) e^(-delay s). [deg/deg]"""

    gain: float
    zeros: tuple[float, ...]
    poles: tuple[float, ...]
    delay_s: float = 0.0

    def response(self, w_rad_s):
        s = 1j * np.asarray(w_rad_s, dtype=float)
        num = self.gain * np.prod([s - z for z in self.zeros], axis=0) if self.zeros else self.gain
        den = np.prod([s - p for p in self.poles], axis=0)
        return num / den * np.exp(-self.delay_s * s)

    def state_space(self):
        """(A, B, C) of the rational part, controllable canonical form."""
        den = np.real(np.poly(self.poles))
        num = self.gain * np.real(np.poly(self.zeros)) if self.zeros else np.array([self.gain])
        n = len(den) - 1
        A = np.zeros((n, n))
        A[:-1, 1:] = np.eye(n - 1)
        A[-1, :] = -den[1:][::-1]
        B = np.zeros((n, 1))
        B[-1, 0] = 1.0
        C = np.zeros((1, n))
        C[0, :len(num)] = num[::-1]
        return A, B, C


F16_PITCH_PLANT = PitchPlant(gain=-25.4, zeros=(-1.355,), poles=(0.0, -5.23, -12.3), delay_s=0.010)
"""The SAS F-16's hand-elevator-to-pitch plant at the paper's trim point (3000 m, 263 m/s),
fitted over 0.16-14 rad/s (docs/pilots.md); tests/studies/test_identify.py checks it against flights (T3)."""



def plant_of(aircraft) -> PitchPlant:
    """An airframe's identified pitch plant (its aircraft file's ``[pitch_plant]``); the F-16's
    where the file has none."""
    table = getattr(aircraft, "pitch_plant", None)
    if table is None:
        return F16_PITCH_PLANT
    return PitchPlant(gain=table["gain"], zeros=tuple(table["zeros"]), poles=tuple(table["poles"]),
                      delay_s=table["delay_s"])


def identified_pitch_plant(aircraft, tunables=None) -> PitchPlant | None:
    """The identified pitch plant of an airframe (an :class:`~hfsim.aircraft.AircraftSpec` or a
    shipped name) at its own settings: its aircraft file's ``[pitch_plant]``, the F-16's for the
    F-16, else None (another airframe without one, or tunables that change its control laws: no
    plant was identified for them)."""
    if tunables:
        return None
    if getattr(aircraft, "pitch_plant", None) is not None:
        return plant_of(aircraft)
    return F16_PITCH_PLANT if getattr(aircraft, "name", aircraft) == "f16" else None
