"""Pilot models as a choice: one module per family behind one interface.

``[pilot] model = "discrete" | "crossover" | "precision"`` picks the family (default
``discrete``, the paper's pilot of :mod:`hfsim.pilot`, unchanged bit for bit).

The interface every family offers the flight loop (:class:`hfsim.flight.Flyer`):

* ``settings_from_mapping(table, field)``: the family's frozen settings from a ``[pilot]`` table
  (every key checked; a key of another family refused in one line);
* ``make_agent(settings, factors, reference, start_time_s, take_over_deg, seed, *, scenario,
  dt_s)``: the pilot of one flight, with ``next_event_time_s``, ``handle(now_s, plant)``,
  ``events``, ``n_readings`` and ``n_actions``. A continuous pilot acts every JSBSim step: it has
  no events (``next_event_time_s`` is infinite, ``n_readings = n_actions = 0``) and it advances
  the aircraft itself through ``run_steps(sim, n)``.

Settings that only one family has are refused under another, naming the field and the model.
"""

from __future__ import annotations

from collections.abc import Mapping

from ..errors import check_table, must_be, unknown_name

__all__ = ["MODELS", "DEFAULT_MODEL", "model_of", "settings_from_mapping", "checked_table",
           "settings_dict", "setting_names", "make_agent", "is_continuous", "settings_for"]

MODELS = ("discrete", "crossover", "precision")
DEFAULT_MODEL = "discrete"


def model_of(table: Mapping[str, object] | None, field: str = "pilot") -> str:
    """The ``model`` of a ``[pilot]`` table (``discrete`` when absent), checked."""
    if not table:
        return DEFAULT_MODEL
    if not isinstance(table, Mapping):
        raise must_be(field, "a table", table)
    model = table.get("model", DEFAULT_MODEL)
    if not isinstance(model, str):
        raise must_be(f"{field}.model", "a string", model)
    if model not in MODELS:
        raise unknown_name(f"pilot model in {field}.model", model, MODELS)
    return model


def _module(model: str):
    if model == "discrete":
        from . import discrete as module
    elif model == "crossover":
        from . import crossover as module
    else:
        from . import precision as module
    return module


def setting_names(model: str) -> tuple[str, ...]:
    """The settings a ``[pilot]`` table may give under `model` (``model`` itself included)."""
    return ("model", *_module(model).SETTING_NAMES)


def settings_from_mapping(table: Mapping[str, object] | None, field: str = "pilot"):
    """The settings object of the table's family (``PilotSettings`` for ``discrete``)."""
    model = model_of(table, field)
    rest = {k: v for k, v in (table or {}).items() if k != "model"}
    module = _module(model)
    own = set(module.SETTING_NAMES)
    for key in rest:
        if key in own:
            continue
        for other in MODELS:
            if other != model and key in _module(other).SETTING_NAMES:
                raise must_be(f"{field}.{key}", f"absent under {field}.model = {model!r} "
                              f"(a setting of the {other!r} pilot)", rest[key])
    return module.settings_from_mapping(rest, field)


def settings_for(aircraft, table: Mapping[str, object] | None, field: str = "pilot"):
    """The effective settings of a flight on `aircraft` (an :class:`~hfsim.aircraft.AircraftSpec`):
    the family's defaults, overridden by the aircraft file's ``[pilot.<model>]``, overridden by
    `table` (a campaign's or variant's ``[pilot]``). A continuous family gets the aircraft's
    identified ``[pitch_plant]`` for its ``phase_margin`` rule."""
    from dataclasses import replace

    model = model_of(table, field)
    base = dict((getattr(aircraft, "pilot_defaults", None) or {}).get(model, {}))
    merged = {**base, **{k: v for k, v in (table or {}).items() if k != "model"}}
    if merged or model != DEFAULT_MODEL:
        merged["model"] = model
    settings = settings_from_mapping(merged or None, field)
    plant = getattr(aircraft, "pitch_plant", None)
    if plant is not None and model != DEFAULT_MODEL:
        settings = replace(settings, pitch_plant=(plant["gain"], tuple(plant["zeros"]), tuple(plant["poles"]),
                                                  plant["delay_s"]))
    return settings


def checked_table(table: object, field: str = "pilot") -> dict[str, object] | None:
    """A config file's ``[pilot]`` table, validated, as a copy to keep (None stays None)."""
    import copy

    if table is None:
        return None
    table = check_table(field, table)
    settings_from_mapping(table, field)
    return copy.deepcopy(table)


def settings_dict(settings) -> dict[str, object]:
    """The effective settings as plain data for the manifest. The discrete pilot's dict is the
    one datasets flown before pilot models existed recorded, so they still resume."""
    return settings.to_dict()


def is_continuous(settings) -> bool:
    return getattr(settings, "model", DEFAULT_MODEL) != "discrete"


def make_agent(settings, factors, reference, start_time_s, take_over_deg, seed, *, scenario, dt_s):
    """The pilot of one flight, of the settings' family."""
    return _module(getattr(settings, "model", DEFAULT_MODEL)).make_agent(
        settings, factors, reference, start_time_s, take_over_deg, seed, scenario=scenario, dt_s=dt_s)
