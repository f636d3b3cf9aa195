"""The Table I / Fig. 7 example runs end to end on a tiny configuration."""

import json
import pathlib
import subprocess
import sys

import numpy as np

EXAMPLE = pathlib.Path(__file__).resolve().parents[3] / "examples" / "table1.py"


def test_table1_example_tiny(tmp_path):
    out = tmp_path / "t1"
    r = subprocess.run([sys.executable, str(EXAMPLE), "--tiny", "--out", str(out)], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Height Group" in r.stdout and "shorts" in r.stdout
    res = json.loads((out / "table1.json").read_text())
    ranks = res["rank1"]
    assert "All" in ranks and set(ranks["All"]) == {"shorts"}
    import drape

    n_labels = len(drape.template("shorts", edge_length=0.05).label_ids)
    for per_garment in ranks.values():
        for v in per_garment.values():
            assert 0.0 <= v <= n_labels - 1
    errs = np.array(res["errors_cm"]["shorts"]["All"])
    assert len(errs) == 4 and (errs >= 0).all()
    assert errs.max() <= drape.template("shorts", edge_length=0.05).max_label_distance_cm + 1e-9
    png = (out / "fig7.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
