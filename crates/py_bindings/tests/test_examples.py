"""The Table I / Fig. 7 example runs end to end on a tiny configuration (two garments, four
labels each, a coarse drape), training its model with `drape.train` (the code of `drape train`)."""

import json
import pathlib
import subprocess
import sys

import numpy as np

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "table1.py"


def test_table1_example_tiny(tmp_path):
    out = tmp_path / "t1"
    r = subprocess.run([sys.executable, str(EXAMPLE), "--tiny", "--out", str(out)], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Height Group" in r.stdout and "shorts" in r.stdout and "towel" in r.stdout
    res = json.loads((out / "table1.json").read_text())
    assert res["features"] == 21 * 16 + 3, "the tiny model's k = 16 atoms over the 1 + 4 + 16 pyramid cells, and the metric extent"
    ranks = res["rank1"]
    assert "All" in ranks and set(ranks["All"]) == {"shorts", "towel"}
    import drape

    # The model file the example wrote is `drape train`'s format.
    model = drape.load_model(out / "model.drape")
    assert [g["name"] for g in model.garments] == ["shorts", "towel"] and model.n_atoms == 16
    for name in ("shorts", "towel"):
        g = drape.template(name, edge_length=0.05)
        n_labels = len(g.label_ids)
        for per_garment in ranks.values():
            if name in per_garment:
                assert 0.0 <= per_garment[name] <= n_labels - 1
        errs = np.array(res["errors_cm"][name]["All"])
        assert len(errs) == 4 and (errs >= 0).all()
        assert errs.max() <= g.max_label_distance_cm + 1e-9
    png = (out / "fig7.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
