"""The layout of an hfsim dataset: the contract between campaigns (writers) and analysis (readers).

A dataset is a folder::

    DIR/manifest.json                 MANIFEST_FORMAT, the config, its hash, versions, counts
    DIR/runs/part-*.parquet           one row per run (RUN_COLUMNS)
    DIR/trajectories/part-*.parquet   run_id + the decimated time series (TRAJECTORY_COLUMNS)

Readers open the parquet folders with ``pyarrow.dataset``; shards are written under a temporary
name and renamed, so a reader never sees half a shard. This module imports nothing heavy: the
analysis package uses it where JSBSim is not installed.
"""

from __future__ import annotations

from .factors import FACTOR_NAMES

MANIFEST_NAME = "manifest.json"
RUNS_DIR = "runs"
TRAJECTORIES_DIR = "trajectories"
SHARD_GLOB = "part-*.parquet"
LOCK_NAME = ".lock"
"""Held with flock by the one process that writes the dataset."""

MANIFEST_FORMAT = "hfsim-dataset"
MANIFEST_FORMAT_VERSION = 2
"""2: the manifest names the study (``kind``), its flight, the input hashes, study columns and
per-session versions. Datasets of format 1 are read, not resumed."""
SCHEMA_HASH_KEY = b"hfsim.config_hash"
"""Key of the parquet schema metadata that carries the config hash of the session that wrote the shard."""
SCHEMA_IDENTITY_KEY = b"hfsim.identity_hash"
"""Key of the parquet schema metadata that carries the dataset's identity (the config hash without
``runs``: the same in the shards of a campaign and of its extensions)."""
MERGED_FROM_KEY = b"hfsim.merged_from"
"""Key of the metadata of a merged shard: the JSON list of the shards it replaces (a record;
resuming trusts it only in datasets written before the merge journal)."""
MERGE_JOURNAL_NAME = ".merge-journal.json"
"""``DIR/.merge-journal.json``: the one merge in progress (its merged shard, its sources and
whether the merged shards are complete); a start completes or undoes that merge from it alone."""
MERGE_JOURNAL_KEY = "merge_journal"
"""Manifest key set by writers that keep the merge journal: without it (an older dataset) a
start checks a merged shard's rows against its sources before it trusts ``merged_from``."""

STATUS_OK = "ok"
STATUS_DEPARTED = "departed"
STATUS_FAILED = "failed"
STATUSES = (STATUS_OK, STATUS_DEPARTED, STATUS_FAILED)

# column name -> (arrow type name, unit or "", meaning). The schema tables of
# docs/reference/dataset.md are this table (tests/test_docs.py).
RUN_COLUMNS: dict[str, tuple[str, str, str]] = {
    "run_id": ("int64", "", "Index of the run in the design, 0 .. runs-1."),
    **{name: ("float64", "see glossary", "Human factor value of this run.") for name in FACTOR_NAMES},
    "fpi_m": ("float64", "m", "Flight performance index: RMSE of altitude - reference from B to D."),
    "status": ("string", "", "ok, departed (the flight left its envelope) or failed (an error)."),
    "error": ("string", "", "Departure reason or error message; null when ok."),
    "seed_entropy": ("string", "", "Entropy of the campaign's SeedSequence (decimal)."),
    "seed_spawn_key": ("int64", "", "Spawn key of the run's SeedSequence (its run_id)."),
    "n_actions": ("int32", "", "Number of elevator actions the pilot took."),
    "n_readings": ("int32", "", "Number of instrument readings the pilot made."),
    "flight_time_s": ("float64", "s", "Simulated time flown (less than the scenario on departure)."),
    "max_abs_altitude_error_m": ("float64", "m", "Largest |altitude - reference| from B to D."),
    "nz_min_g": ("float64", "g", "Smallest normal load factor at the CG from B to D (+1 in level flight)."),
    "nz_max_g": ("float64", "g", "Largest normal load factor at the CG from B to D."),
    "alpha_min_rad": ("float64", "rad", "Smallest angle of attack at the envelope's samples (A to the end)."),
    "alpha_max_rad": ("float64", "rad", "Largest angle of attack at the envelope's samples."),
    "max_abs_pitch_rad": ("float64", "rad", "Largest |pitch| at the envelope's samples."),
    "max_abs_roll_rad": ("float64", "rad", "Largest |roll| at the envelope's samples."),
    "airspeed_min_mps": ("float64", "m/s", "Smallest true airspeed at the envelope's samples."),
    "altitude_min_m": ("float64", "m", "Lowest altitude at the envelope's samples."),
    "wall_time_s": ("float64", "s", "Wall-clock time of the flight in its worker."),
    "attempt": ("int32", "", "1, or 2 when the run was retried after its worker died."),
    "scan_spectral_radius": ("float64", "", "The discrete pilot's per-scan-cycle spectral radius at the run's t_d and T_RT (computed without flying; > 1: its sampled pitch loop grows); null for a continuous pilot, law = integral, or an airframe with no identified plant, and in datasets flown before it existed."),
}

METRIC_DIRECTIONS = {"fpi_m": "higher", "max_abs_altitude_error_m": "higher", "nz_max_g": "higher",
                     "nz_min_g": "lower"}
"""The run columns good and poor can be labelled on, by which way is worse; a scenario's extra
metrics (``[metrics]``) add theirs in the manifest's ``metrics``."""
MARGIN_COLUMNS = ("alpha_min_rad", "alpha_max_rad", "max_abs_pitch_rad", "max_abs_roll_rad", "airspeed_min_mps",
                  "altitude_min_m")
"""The run columns of the departure margins (besides ``nz_min_g`` and ``nz_max_g``): datasets flown
before them lack them (:func:`hfsim.analysis.margin.margin_score` says so)."""

TRAJECTORY_COLUMNS: dict[str, tuple[str, str, str]] = {
    "run_id": ("int64", "", "Run the sample belongs to."),
    "time_s": ("float64", "s", "Time since A."),
    "altitude_m": ("float64", "m", "Altitude above mean sea level."),
    "reference_altitude_m": ("float64", "m", "Reference trajectory (the altitude hold target before B)."),
    "pitch_rad": ("float64", "rad", "Pitch attitude."),
    "elevator_deg": ("float64", "deg", "Elevator deflection, positive trailing edge down."),
    "pilot_elevator_command_deg": ("float64", "deg", "The pilot's (or, before B, the autopilot's) elevator command."),
    "throttle_norm": ("float64", "1", "Throttle command, 0 to 1."),
    "airspeed_mps": ("float64", "m/s", "True airspeed."),
}


def trajectory_columns(signals: tuple[str, ...] | None = None) -> dict[str, tuple[str, str, str]]:
    """The trajectory table's columns: run_id, time_s, reference_altitude_m, then `signals`
    (default: the standard ones of :data:`TRAJECTORY_COLUMNS`), each float64 with its unit from
    its name's suffix."""
    if signals is None:
        return dict(TRAJECTORY_COLUMNS)
    out = {k: TRAJECTORY_COLUMNS[k] for k in ("run_id", "time_s", "reference_altitude_m")}
    for name in signals:
        out[name] = TRAJECTORY_COLUMNS.get(name) or ("float64", unit_of(name), "Aircraft signal (see the aircraft file).")
    return out


_SUFFIX_UNITS = {"_dots": "dots", "_m": "m", "_s": "s", "_rad": "rad", "_deg": "deg", "_mps": "m/s", "_g": "g", "_db": "dB",
                 "_rad_s": "rad/s", "_deg_s": "deg/s", "_norm": "1", "_n": "N"}


def metric_direction(manifest, column: str) -> str | None:
    """``higher`` or ``lower`` (which way `column` is worse) for a metric column of a dataset with
    `manifest`, None where the column is no metric."""
    recorded = (manifest or {}).get("metrics") or {}
    if isinstance(recorded, dict) and isinstance(recorded.get(column), dict):
        return str(recorded[column].get("worse", "higher"))
    return METRIC_DIRECTIONS.get(column)


def metric_columns(manifest) -> tuple[str, ...]:
    """Every metric column a dataset with `manifest` can be labelled on."""
    recorded = (manifest or {}).get("metrics") or {}
    return (*METRIC_DIRECTIONS, *(recorded if isinstance(recorded, dict) else ()))


def unit_of(name: str) -> str:
    """The unit a canonical name carries in its suffix (``pitch_rate_rad_s`` -> ``rad/s``)."""
    for suffix in sorted(_SUFFIX_UNITS, key=len, reverse=True):
        if name.endswith(suffix):
            return _SUFFIX_UNITS[suffix]
    return ""
