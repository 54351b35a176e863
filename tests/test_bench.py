"""``algcl bench`` on a tiny size: the structure of what it reports, not how fast anything is."""

import json
import subprocess
import sys

import pytest

from algcl import bench
from algcl.errors import AlgclError


@pytest.fixture(scope="module")
def result():
    return bench.bench(["sphere", "kummer"], size=16, runs=2, precisions=["float", "double"],
                       threads=(1,), degree_sweep=False)


def test_rows_cover_every_surface_and_precision(result):
    rows = result["rows"]
    assert {(r["surface"], r["precision"]) for r in rows} == {
        (s, p) for s in ("sphere", "kummer") for p in ("float", "double")}
    for r in rows:
        assert r["runs"] == 2 and r["threads"] == 1
        assert 0 < r["min_s"] <= r["median_s"] <= r["max_s"]
        assert r["mrays_s_min"] <= r["mrays_s"] <= r["mrays_s_max"]
        assert r["build_cold_s"] > 0 and r["build_warm_s"] > 0 and r["coefficient_ops"] > 0
        assert r["solver_ops"] > 0 and 0 < r["solved_share"] <= 1  # this machine has a C++ compiler
    assert result["facts"]["compute_units"] >= 1 and result["facts"]["driver"]
    assert result["peak_gflops"]["float"] > 0


def test_report_is_a_markdown_table(result):
    text = bench.report(result)
    assert "| surface | deg | solver |" in text
    assert text.count("| sphere |") == 2 and "measured peak" in text
    assert "ops/solved ray (coeff + solver)" in text and "% reached" in text


def test_chebyshev_family_has_the_right_degree():
    import algcl

    for k in (2, 5, 8):
        assert algcl.parse(bench.chebyshev_surface(k)).surface.degree == k


def test_cli_bench_writes_json(tmp_path):
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, "-m", "algcl.cli", "bench", "sphere", "--size", "8", "--runs", "1",
                        "--precisions", "float", "--json", str(out)], capture_output=True, text=True,
                       timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert data["rows"][0]["surface"] == "sphere" and "Mrays/s" in r.stdout


@pytest.mark.parametrize("args, words", [
    (["--threads", "0"], "whole numbers"), (["--solvers", "newton"], "unknown solver"),
    (["--precisions", "half"], "unknown precision"), (["--json", "/no/such/dir/x.json"], "does not exist"),
    (["--size", "0"], "--runs and --size must be at least 1"),
])
def test_cli_bench_mistakes(args, words, tmp_path):
    r = subprocess.run([sys.executable, "-m", "algcl.cli", "bench", "sphere", "--size", "8", *args],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 1 and words in r.stderr and "Traceback" not in r.stderr


def test_a_solver_for_none_of_the_surfaces_is_refused_before_the_work():
    with pytest.raises(AlgclError, match="the closed solver handles degree <= 4; none of these surfaces"):
        bench.check_suite(["barth-sextic"], ["closed"])
    bench.check_suite(["barth-sextic", "sphere"], ["closed"])  # the sextic is skipped, the sphere run
