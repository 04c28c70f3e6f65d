"""hfsim.analysis imports and runs where JSBSim cannot be imported."""

import subprocess
import sys
import textwrap

import pytest


@pytest.mark.slow  # tens of seconds (CI runs it; `-m "not slow"` skips it)
def test_analysis_runs_with_jsbsim_unimportable(tmp_path):
    code = textwrap.dedent(
        f"""
        import sys
        sys.modules["jsbsim"] = None  # `import jsbsim` now raises ImportError
        import hfsim.analysis as A
        from hfsim.analysis import plots
        from hfsim.analysis.cli import cmd_analyze
        from hfsim.analysis.synthetic import write_synthetic_dataset
        ds = write_synthetic_dataset({str(tmp_path / 'd')!r}, 600, seed=5)
        result = A.analyze(ds, fpm_m=2.0, n_bootstrap=10, n_permutations=10)
        A.write_report(result, {str(tmp_path / 'r')!r})
        try:
            import jsbsim
        except ImportError:
            pass
        else:
            raise SystemExit("jsbsim was importable")
        loaded = [m for m in sys.modules if m.split(".")[0] == "hfsim" and m.split(".")[1:2] and
                  m.split(".")[1] in ("sim", "flight", "aircraft", "pilot", "scenario", "campaign")]
        assert not loaded, loaded
        print("ok", result.ranking.ranked_factors[0])
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "ok pitch_observation_error_rad"
    assert (tmp_path / "r" / "ranking.csv").is_file()
