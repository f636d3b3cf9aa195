"""The external test-set harness (scripts/external) counts layer crossings and strain with its own
numpy code, independent of drape's, so that MuJoCo's drapes and drape's are measured the same
way. Here the two counters are held against each other on a real drape that has crossings, and
the harness's own self-test (constructed cases with known answers) runs."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

from test_recognize_cli import run_cli

HARNESS = Path(__file__).resolve().parents[3] / "scripts" / "external"


def meshcheck():
    spec = importlib.util.spec_from_file_location("meshcheck", HARNESS / "meshcheck.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_harness_selftest_passes():
    r = subprocess.run([sys.executable, str(HARNESS / "meshcheck.py"), "--selftest"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "selftest OK" in r.stdout


def test_the_harness_counts_the_crossings_and_strain_drape_reports(tmp_path):
    # Jeans label 21 at 3 cm ends with fold crossings (BENCHMARKS.md, the drape).
    run_cli("hang", "--garment", "jeans", "--label", "21", "--edge-length", "0.03", "--out", str(tmp_path))
    stats = json.loads((tmp_path / "jeans_021.json").read_text())
    mc = meshcheck()
    v, f = mc.read_obj(tmp_path / "jeans_021.obj")
    assert stats["crossings"] > 0
    assert mc.count_crossings(v, f) == stats["crossings"]
    run_cli("garments", "--export", str(tmp_path / "flat"), "--edge-length", "0.03")
    rest, _ = mc.read_obj(tmp_path / "flat" / "jeans.obj")
    strain = mc.edge_strain(v, rest, mc.edges(f))
    assert abs(float(strain.max()) - stats["max_strain"]) < 1e-4
