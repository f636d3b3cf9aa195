"""Garments: catalogue, templates, mesh and label arrays, geometry table, OBJ round trip."""

import numpy as np

import drape


def test_catalogue_lists_the_paper_garments_first():
    cat = drape.catalogue()
    assert [c["name"] for c in cat] == ["sweater", "jeans", "shorts", "tshirt", "towel"]
    assert cat[0]["paper_max_label_distance_cm"] == 70.0


def test_template_arrays(towel):
    v, f = towel.vertices, towel.faces
    assert v.dtype == np.float32 and v.ndim == 2 and v.shape[1] == 3
    assert f.dtype == np.uint32 and f.shape[1] == 3 and f.max() < len(v)
    n_labels = next(c["labels"] for c in drape.catalogue() if c["name"] == "towel")
    np.testing.assert_array_equal(towel.label_ids, np.arange(1, n_labels + 1))
    vl = towel.vertex_labels
    assert (vl[towel.label_vertices] == towel.label_ids).all()
    assert (vl != 0).sum() == n_labels
    assert towel.category == "towel" and towel.size == "S"
    assert towel.material["density"] > 0


def test_geometry_table_is_the_distance_between_label_positions(towel):
    g = towel.geometry
    flat, eu, geo = g["flat"], g["euclidean_cm"], g["geodesic_cm"]
    # Independent oracle: pairwise distances of the labels' flat positions, in cm.
    expect = 100 * np.linalg.norm(flat[:, None, :] - flat[None, :, :], axis=-1)
    np.testing.assert_allclose(eu, expect, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(flat, towel.vertices[towel.label_vertices], atol=1e-6)
    assert (geo >= eu - 1e-6).all()  # a path on the surface is never shorter than the chord
    assert abs(towel.max_label_distance_cm - eu.max()) < 1e-9


def test_export_and_load_round_trip(towel, tmp_path):
    obj, labels = towel.export(str(tmp_path))
    g = drape.load_garment(obj, labels)
    np.testing.assert_allclose(g.vertices, towel.vertices, atol=1e-6)
    np.testing.assert_array_equal(g.faces, towel.faces)
    np.testing.assert_array_equal(g.label_vertices, towel.label_vertices)


def test_results_have_the_keys_their_types_describe(towel):
    from drape import types

    def keys(t):
        return set(t.__annotations__) - set(getattr(t, "__optional_keys__", ()))

    assert all(keys(types.CatalogueEntry) == set(c) for c in drape.catalogue())
    assert keys(types.Material) == set(towel.material)
    assert keys(types.GarmentLabel) == set(towel.labels[0])
    assert keys(types.Geometry) == set(towel.geometry)
    assert keys(types.Views) == set(drape.dome())
    out = drape.drape(towel, 1, max_steps=5, substeps=2, self_collision=False)
    assert keys(types.DrapeResult) == set(out)
