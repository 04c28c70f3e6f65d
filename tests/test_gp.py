"""hfsim.gp: the one Gaussian process. Known answers against scipy's LAPACK, and the promise of
its module doc: predictions bit-identical across processes, BLAS thread counts and memory
offsets; and no Gaussian-process code anywhere else in hfsim."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import cho_solve, cholesky as lapack_cholesky, solve_triangular

from hfsim.gp import GaussianProcess, cholesky, matern52, solve_lower, solve_upper

HFSIM = Path(__file__).resolve().parent.parent / "hfsim"


def _problem(n: int = 60, d: int = 4, seed: int = 0):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, d))
    y = np.sin(u).sum(axis=1) - 0.3
    labels = (u[:, 0] + 0.5 * u[:, 1] > 0.7).astype(float)
    x = rng.standard_normal((700, d))
    return u, y, labels, x


def test_the_linear_algebra_agrees_with_lapack():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((40, 40))
    a = a @ a.T + 40 * np.eye(40)
    b = rng.standard_normal((40, 3))
    low = cholesky(a)
    np.testing.assert_allclose(low, lapack_cholesky(a, lower=True), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(solve_upper(low, solve_lower(low, b)), cho_solve((low, True), b), rtol=1e-10)
    np.testing.assert_allclose(solve_lower(low, b), solve_triangular(low, b, lower=True), rtol=1e-10)
    with pytest.raises(np.linalg.LinAlgError):
        cholesky(-np.eye(3))


def test_a_regression_interpolates_and_falls_back_to_its_prior_far_away():
    u, y, _, _ = _problem()
    gp = GaussianProcess.fixed("regression", u, y, 1.0, np.full(4, 1.5), noise=1e-8, mean=0.25)
    mu, sd = gp.latent(u)
    np.testing.assert_allclose(mu, y, atol=1e-3)
    assert sd.max() < 1e-2
    mu_far, sd_far = gp.latent(np.full((1, 4), 50.0))
    assert mu_far[0] == pytest.approx(0.25) and sd_far[0] == pytest.approx(gp.prior_sd)
    assert np.array_equal(gp.latent_mean(u), mu)
    # the posterior covariance through whitened() is the one latent() reports
    w = gp.whitened(u[:5])
    var = np.diag(gp.covariance(u[:5], u[:5]) - w.T @ w)
    np.testing.assert_allclose(np.sqrt(np.maximum(var, 0)) * gp.scale, gp.latent(u[:5])[1], atol=1e-7)


def test_a_classifier_separates_its_labels():
    u, _, labels, _ = _problem()
    gp = GaussianProcess.fixed("classification", u, labels, 4.0, np.full(4, 1.0), bias=0.5)
    mu, _ = gp.latent(u)
    assert np.mean((mu > 0) == (labels == 1)) > 0.9


_PREDICT = """
import hashlib, json, sys
import numpy as np
from hfsim.gp import GaussianProcess
data = json.loads(sys.stdin.read())
u, y, labels, x = (np.asarray(data[k]) for k in ("u", "y", "labels", "x"))
reg = GaussianProcess.fixed("regression", u, y, 1.3, [1.7, 0.9, 2.5, 1.1], noise=1e-4)
cls = GaussianProcess.fixed("classification", u, labels, 2.0, [1.2, 1.2, 3.0, 3.0], bias=0.5)
print(hashlib.sha256(np.concatenate([*reg.latent(x), *cls.latent(x)]).tobytes()).hexdigest())
"""


def _digest_in_a_process(threads: int, payload: str) -> str:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads),
           "MKL_NUM_THREADS": str(threads)}
    proc = subprocess.run([sys.executable, "-c", _PREDICT], input=payload, capture_output=True, text=True,
                          env=env, timeout=300, check=True)
    return proc.stdout.strip()


@pytest.mark.slow
def test_predictions_are_bit_identical_across_processes_and_blas_thread_counts():
    """OpenBLAS's triangular solve with many right-hand sides and its matrix product sum in a
    thread-dependent order; the GP uses neither, so 1 and 2 threads give the same bits (before
    the GP moved off BLAS, 5 % of a boundary study's P(good) differed at 1e-9)."""
    u, y, labels, x = _problem(n=150)
    payload = json.dumps({"u": u.tolist(), "y": y.tolist(), "labels": labels.tolist(), "x": x.tolist()})
    digests = {_digest_in_a_process(threads, payload) for threads in (1, 2)}
    assert len(digests) == 1, digests


def _at_offset(a: np.ndarray, offset: int) -> np.ndarray:
    """A copy of `a` starting `offset` float64s into a fresh buffer (another alignment)."""
    buf = np.empty(a.size + 8)
    out = buf[offset:offset + a.size].reshape(a.shape)
    out[...] = a
    return out


def test_predictions_do_not_depend_on_memory_offsets_nor_on_the_other_points():
    u, y, labels, x = _problem(n=90)
    expected = None
    for offset in range(8):
        reg = GaussianProcess.fixed("regression", _at_offset(u, offset), _at_offset(y, 7 - offset), 1.3,
                                    np.full(4, 1.4), noise=1e-4)
        cls = GaussianProcess.fixed("classification", _at_offset(u, 7 - offset), _at_offset(labels, offset), 2.0,
                                    np.full(4, 1.1), bias=0.5)
        got = np.concatenate([*reg.latent(_at_offset(x, offset)), *cls.latent(_at_offset(x, offset))])
        if expected is None:
            expected = got
        assert np.array_equal(got, expected), offset
    # a point's prediction is the same alone, in a block, or in another block position
    mu, sd = reg.latent(x)
    for rows in (slice(3, 4), slice(1, 300), slice(350, 700)):
        part_mu, part_sd = reg.latent(x[rows])
        assert np.array_equal(part_mu, mu[rows]) and np.array_equal(part_sd, sd[rows])


def test_the_kernel_is_matern_five_halves():
    a = np.array([[0.0, 0.0]])
    b = np.array([[0.3, 0.4], [0.0, 0.0]])
    s = np.sqrt(5.0) * 0.5
    np.testing.assert_allclose(matern52(a, b), [[(1 + s + s * s / 3) * np.exp(-s), 1.0]], rtol=1e-15)


# What only a Gaussian process does: its kernels, its factorizations, its fits.
_GP_NAMES = {"cholesky", "cho_solve", "cho_factor", "solve_triangular", "GaussianProcessRegressor",
             "GaussianProcessClassifier", "Matern", "WhiteKernel", "RBF", "matern52", "laplace_mode"}


def test_no_gaussian_process_code_outside_hfsim_gp():
    """hfsim/gp.py is the one Gaussian process: no other module imports sklearn's
    gaussian_process, a Cholesky factorization or a triangular solve, or defines a kernel."""
    offenders = []
    for path in sorted(HFSIM.rglob("*.py")):
        if path == HFSIM / "gp.py":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                if (node.module or "").startswith("sklearn.gaussian_process"):
                    offenders.append(f"{path.relative_to(HFSIM)}: imports {node.module}")
                offenders += [f"{path.relative_to(HFSIM)}: imports {a.name}" for a in node.names
                              if a.name in _GP_NAMES and not (node.module or "").endswith("gp")]
            elif isinstance(node, ast.Attribute) and node.attr in _GP_NAMES:
                offenders.append(f"{path.relative_to(HFSIM)}:{node.lineno}: uses .{node.attr}")
            elif isinstance(node, (ast.FunctionDef, ast.ClassDef)) and (
                    node.name in _GP_NAMES or "matern" in node.name.lower() or "laplace" in node.name.lower()):
                offenders.append(f"{path.relative_to(HFSIM)}:{node.lineno}: defines {node.name}")
    assert offenders == []


def test_a_region_file_written_before_hfsim_gp_still_loads_and_predicts(tmp_path):
    """tests/golden/region_good_e67aba8.json: a region_good.json (with its surrogate) written by
    commit e67aba8, whose GP summed with BLAS, and the P(good) that commit's predictor gave at 300
    points (regenerate: run the tests' small boundary study at e67aba8 and evaluate its region's
    predictor at FactorSpace(table1_population()).sample(300, default_rng(5))). Only the order
    of the sums changed, so the values agree to rounding and every point keeps its side."""
    from hfsim.analysis.regions import read_region

    golden = json.loads((Path(__file__).parent / "golden" / "region_good_e67aba8.json").read_text())
    (tmp_path / "region_good.json").write_text(json.dumps(golden["region"]))
    region = read_region(tmp_path / "region_good.json")
    x, before = np.asarray(golden["x"]), np.asarray(golden["p_good"])
    p = region.predictor.probability_good(x)
    np.testing.assert_allclose(p, before, rtol=1e-6, atol=1e-9)  # measured: 6e-8 relative, 2.5e-10 absolute
    assert np.array_equal(region.contains(x), before >= region.predictor.level)
