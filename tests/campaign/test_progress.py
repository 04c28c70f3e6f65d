"""The progress bar: drawn only on a terminal, one line per stage in a log, cleared before an error."""

from __future__ import annotations

import io
from contextlib import redirect_stderr

import pytest
from cli_helpers import run_hfsim

from hfsim.campaign.progress import CampaignProgress
from hfsim.campaign.worker import RunOutcome


class Terminal(io.StringIO):
    """A stderr that says it is a terminal, so that tqdm draws its bar into it."""

    def isatty(self) -> bool:
        return True


def _visible_lines(text: str) -> list[str]:
    """What a terminal shows: each line as left by its last carriage return (tqdm redraws a line
    with '\\r'; clearing it writes '\\r', blanks, '\\r')."""
    return [line.split("\r")[-1] for line in text.split("\n") if line.split("\r")[-1].strip()]


def _outcome(run_id: int, status: str = "ok") -> RunOutcome:
    return RunOutcome(row={"run_id": run_id, "status": status})


def test_in_a_log_there_is_no_bar_and_one_line_per_stage():
    log = io.StringIO()
    with redirect_stderr(log):
        with CampaignProgress("paper", 3, quiet=False) as bar:
            bar.advance(1)
            bar.update(_outcome(1))
            bar.update(_outcome(2, "departed"))
    assert "\r" not in log.getvalue()
    lines = log.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith("paper: 3/3 runs (departed 1, ok 1) in "), lines


def test_quiet_writes_nothing_and_an_error_leaves_the_error_alone():
    log = io.StringIO()
    with redirect_stderr(log):
        with CampaignProgress("paper", 3, quiet=True) as bar:
            bar.update(_outcome(0))
        with pytest.raises(RuntimeError), CampaignProgress("paper", 3, quiet=False) as bar:
            bar.update(_outcome(0))
            raise RuntimeError("stopped")
    assert log.getvalue() == ""  # after an error, the error's line is the one line


def test_a_refusal_after_the_bar_started_is_one_line_of_its_own(monkeypatch):
    """The bar is drawn (a terminal), then the verb refuses: the bar is cleared first, and the
    terminal shows the error alone on one line (it was glued to the bar)."""
    import hfsim.campaign.cli as campaign_cli
    from hfsim.cli import main
    from hfsim.errors import ConfigError

    def refuse_mid_flight(args):
        bar = CampaignProgress("paper", 40, quiet=False)
        bar.__enter__()
        for run_id in range(7):
            bar.update(_outcome(run_id))
        raise ConfigError("scenario.reference.altitude_m must be a finite number; got nan\n(second line)")

    monkeypatch.setattr(campaign_cli, "_run", refuse_mid_flight)
    terminal = Terminal()
    with redirect_stderr(terminal):
        code = main(["campaign", "run", "paper", "--out", "unused"])
    assert code == 2
    assert "/40 [" in terminal.getvalue()  # the bar was drawn
    assert _visible_lines(terminal.getvalue()) == [
        "hfsim campaign run: error: scenario.reference.altitude_m must be a finite number; got nan (second line)"]


@pytest.mark.slow
@pytest.mark.jsbsim
def test_a_campaign_logged_to_a_file_writes_no_carriage_return(tmp_path):
    """``hfsim campaign run ... 2> log``: one line for the campaign, no bar redrawn into the file."""
    proc = run_hfsim("campaign", "run", "paper", "--runs", "2", "--workers", "1", "--out", tmp_path / "d")
    assert proc.returncode == 0, proc.stderr
    assert "\r" not in proc.stderr
    assert proc.stderr.splitlines() == [proc.stderr.strip()] and proc.stderr.startswith("paper: 2/2 runs (ok 2) in ")
