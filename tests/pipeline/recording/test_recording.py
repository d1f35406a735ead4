"""The recording holds what the solver produced: series, curves, contact set, obstacles, properties."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.tables.metrics import CONTACT_ONLY
from pipeline.recording.recording import OBSTACLE_COLOR, RunRecording
from pipeline.recording.replay import dataset, final_curve, metrics_table, properties
from pipeline.recording.writer import contact_radii
from stemsolver import (Box, Capsule, Clinging, ConfigError, Disc, HalfPlane, Model, Scene, SolverOptions,
                        StepBlock, StraightStem, Union, simulate)
from stemsolver.shapes.capsule import outline, quaternion_from_z

from tests.pipeline.recording.recording_runs import FREE, TWO_DISCS, write_recording

T_RESOLUTION = 1e-9  # the t timeline is a duration in integer nanoseconds


def solver_table(run) -> pd.DataFrame:
    return pd.DataFrame([r.scalars() for r in run.records])


def assert_table_holds(table: pd.DataFrame, run) -> None:
    """The recorded series equal the solver's ``StepRecord.scalars()``, value for value."""
    expected = solver_table(run)
    assert table["step"].tolist() == expected["step"].tolist()
    assert np.abs(table["t"] - expected["t"]).max() <= T_RESOLUTION
    for name in table.columns.drop(["step", "t"]):
        np.testing.assert_array_equal(table[name].to_numpy(dtype=float), expected[name].to_numpy(dtype=float),
                                      err_msg=name)


def stem_steps(path) -> list[int]:
    """The steps at which the recording drew the stem."""
    with dataset(path) as data:
        raw = data.filter_contents(["/world/stem"]).reader(index="step").to_pandas()
    return sorted(raw["step"].tolist())


def entity_paths(path) -> set[str]:
    with dataset(path) as data:
        return set(data.schema().entity_paths())


def test_round_trip_of_the_metrics(contact_rrd, contact_run):
    table = metrics_table(contact_rrd)
    assert_table_holds(table, contact_run)
    assert list(table.columns) == list(solver_table(contact_run).columns)  # every column, in order


def test_round_trip_of_the_final_curve(contact_rrd, contact_run):
    # line strips are stored as 32-bit floats
    np.testing.assert_array_equal(final_curve(contact_rrd), contact_run.records[-1].P.astype(np.float32))


def test_contact_set_is_on_the_curve_and_sized_by_mu(contact_rrd, contact_run):
    with dataset(contact_rrd) as data:
        raw = data.filter_contents(["/world/contact"]).reader(index="step").to_pandas().set_index("step")
    for record in contact_run.records:
        positions = raw.loc[record.step, "/world/contact:Points2D:positions"]
        np.testing.assert_array_equal(np.stack(positions) if len(positions) else np.zeros((0, 2)),
                                      record.P[record.chi].astype(np.float32))
        radii = raw.loc[record.step, "/world/contact:Points2D:radii"]
        np.testing.assert_allclose(radii, contact_radii(record.mu), rtol=1e-6)


def test_contact_radii_grow_with_mu():
    mu = np.array([0.0, 1e-4, 0.01, 0.5, 3.0])
    assert np.all(np.diff(contact_radii(mu)) > 0)


@pytest.mark.parametrize("level, every", [("full", 1), ("full", 7), ("series", 1)])
def test_level_decides_when_the_curve_is_drawn(tmp_path, contact_run, level, every):
    path = write_recording(tmp_path / "r.rrd", TWO_DISCS, contact_run, level=level, every=every)
    last = contact_run.records[-1].step
    drawn = sorted(set(range(0, last + 1, every)) | {last}) if level == "full" else [last]
    assert stem_steps(path) == drawn
    assert_table_holds(metrics_table(path), contact_run)  # the series at every step, whatever the level


def test_free_stem_has_no_contact_or_mu_streams(free_rrd, free_run):
    assert free_run.summary.effects == ("gravity",)
    paths = entity_paths(free_rrd)
    assert "/world/stem" in paths
    assert not {"/world/contact", "/mu"} & paths
    table = metrics_table(free_rrd)
    assert not CONTACT_ONLY & set(table.columns)
    assert_table_holds(table, free_run)


def test_config_version_and_summary_are_properties(contact_rrd, contact_run):
    props = properties(contact_rrd)
    assert props["version"] == {"version": "0.1.0"}
    config = props["config"]  # nested keys flattened (Rerun writes the dots as underscores)
    assert config["experiment"] == "two_obstacles"
    assert config["model_gamma"] == 7.0 and config["model_clinging"] is True
    assert json.loads(config["scene_obstacles_0_center"]) == [0.1, 1.5]
    assert "solver_dt" not in config  # None is not a value
    assert props["summary"]["status"] == contact_run.summary.status
    assert props["summary"]["steps"] == contact_run.summary.steps


def test_runs_in_one_process_do_not_mix(tmp_path, contact_run, free_run):
    recordings = [RunRecording(tmp_path / f"{name}.rrd", scene=scene, effects=run.summary.effects, config={},
                               version="0.1.0") for name, scene, run in
                  (("contact", TWO_DISCS, contact_run), ("free", FREE, free_run))]
    for a, b in zip(contact_run.records, free_run.records):  # interleaved, step by step
        recordings[0].on_block(StepBlock.of([a]))
        recordings[1].on_block(StepBlock.of([b]))
    for record in contact_run.records[len(free_run.records):]:
        recordings[0].on_block(StepBlock.of([record]))
    recordings[0].on_close(contact_run.summary)
    recordings[1].on_close(free_run.summary)
    assert_table_holds(metrics_table(tmp_path / "contact.rrd"), contact_run)
    assert_table_holds(metrics_table(tmp_path / "free.rrd"), free_run)


def test_close_is_idempotent_and_ends_logging(tmp_path, free_run):
    recording = RunRecording(tmp_path / "r.rrd", scene=FREE, effects=free_run.summary.effects, config={},
                             version="0.1.0")
    recording.on_block(StepBlock.of(free_run.records[:1]))
    recording.on_close(free_run.summary)
    size = (tmp_path / "r.rrd").stat().st_size
    recording.on_close(free_run.summary)
    assert (tmp_path / "r.rrd").stat().st_size == size
    with pytest.raises(RuntimeError, match="closed"):
        recording.on_block(StepBlock.of(free_run.records[1:2]))
    assert stem_steps(tmp_path / "r.rrd") == [0]


@pytest.mark.parametrize("options, field", [({"level": "everything"}, "recording.level"),
                                            ({"every": 0}, "recording.every")])
def test_bad_options_name_the_field(tmp_path, options, field):
    with pytest.raises(ConfigError, match=field):
        RunRecording(tmp_path / "r.rrd", scene=FREE, effects=(), config={}, version="0.1.0", **options)


SPATIAL = Scene(StraightStem(0.1, (0.0, 0.0, 1.0)), (
    Disc((0.0, 0.6, 1.5), 0.5),
    Capsule((-1.0, -0.6, 2.0), (1.0, -0.6, 2.2), 0.2),
    Union((Box((0.8, 0.8, 1.0), (0.2, 0.2, 0.2)), Disc((-0.8, 0.8, 1.0), 0.2))),
    HalfPlane((0.0, 0.0, -0.1), (0.0, 0.0, 1.0)),
))


def test_spatial_scene(tmp_path):
    run = simulate(SPATIAL, Model(beta=2.0, kappa=1.0, clinging=Clinging(4.0, 0.05)), SolverOptions(ds=0.05, T=1.5))
    path = write_recording(tmp_path / "r.rrd", SPATIAL, run, every=5)
    np.testing.assert_array_equal(final_curve(path), run.records[-1].P.astype(np.float32))
    assert_table_holds(metrics_table(path), run)
    with dataset(path) as data:
        schema = data.schema()
        kinds = {entity: {a.rsplit(".", 1)[-1] for a in schema.archetypes()
                          if schema.columns_for(entity_path=entity, archetype=a)}
                 for entity in schema.entity_paths() if entity.startswith("/world/obstacles")}
    assert {"Ellipsoids3D"} <= kinds["/world/obstacles/0"]
    assert {"Capsules3D"} <= kinds["/world/obstacles/1"]
    assert {"Boxes3D"} <= kinds["/world/obstacles/2/0"] and {"Ellipsoids3D"} <= kinds["/world/obstacles/2/1"]
    assert {"Mesh3D"} <= kinds["/world/obstacles/3"]


unit_vectors = st.lists(st.floats(-1, 1), min_size=3, max_size=3).map(np.array).filter(
    lambda v: np.linalg.norm(v) > 1e-3).map(lambda v: v / np.linalg.norm(v))


def rotate(q, v):
    """Rotate v by the unit quaternion q = (x, y, z, w)."""
    u, w = np.asarray(q[:3]), q[3]
    return v + 2 * w * np.cross(u, v) + 2 * np.cross(u, np.cross(u, v))


@settings(max_examples=50, deadline=None)
@given(unit_vectors)
def test_capsule_axis_quaternion_turns_e3_onto_the_axis(u):
    q = quaternion_from_z(u)
    assert np.isclose(np.linalg.norm(q), 1.0)
    np.testing.assert_allclose(rotate(q, np.array([0.0, 0.0, 1.0])), u, atol=1e-12)


@pytest.mark.parametrize("u", [(0.0, 0.0, 1.0), (0.0, 0.0, -1.0)])
def test_capsule_axis_quaternion_along_the_pole(u):
    np.testing.assert_allclose(rotate(quaternion_from_z(np.array(u)), np.array([0.0, 0.0, 1.0])), u, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=4, max_size=4), st.floats(0.05, 1.0))
def test_planar_capsule_outline_is_its_boundary(ends, radius):
    a, b = np.array(ends[:2]), np.array(ends[2:])
    if np.linalg.norm(b - a) < 1e-3:
        return
    strip = outline(a, b, radius)
    capsule = Capsule(tuple(a), tuple(b), radius)
    phi, _ = capsule.sdist(strip)
    np.testing.assert_allclose(phi, 0.0, atol=1e-12)
    np.testing.assert_array_equal(strip[0], strip[-1])  # closed
    chords = capsule.sdist((strip[:-1] + strip[1:]) / 2)[0]  # no chord cuts across: the caps are sampled whole
    assert chords.min() > -0.005 * radius


def test_half_plane_line_lies_on_its_boundary_line():
    """A planar half-plane is drawn as one strip of its boundary line, of half-length ``extent`` about its
    point, in the colour given."""
    wall = HalfPlane((0.5, -0.2), (3.0, 4.0))
    [(path, archetype, fields)] = wall.drawing(2.0, OBSTACLE_COLOR)
    assert (path, archetype) == ("", "LineStrips2D") and fields["colors"] == OBSTACLE_COLOR
    [strip] = fields["strips"]
    strip = np.array(strip)
    assert strip.shape == (2, 2)
    np.testing.assert_allclose((strip - wall.point) @ (np.array(wall.normal) / 5.0), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(strip - wall.point, axis=1), 2.0, rtol=1e-12)
    np.testing.assert_allclose(strip.mean(axis=0), wall.point, atol=1e-12)


@pytest.mark.parametrize("normal", [(1.0, 2.0, 2.0), (1.0, 0.1, 0.2), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)],
                         ids=["oblique", "nearly-x", "along-x", "along-y"])
def test_half_space_quad_is_a_square_of_its_boundary_plane(normal):
    """A half-space is drawn as a square of its boundary plane about its point, of half-side ``extent``, as
    two triangles that cover it with one orientation, in the colour given; whatever the normal's direction
    (the square's sides are taken off a coordinate axis not along it)."""
    ground = HalfPlane((0.3, -0.2, 0.5), normal)
    [(path, archetype, fields)] = ground.drawing(3.0, OBSTACLE_COLOR)
    assert (path, archetype) == ("", "Mesh3D") and fields["albedo_factor"] == OBSTACLE_COLOR
    vertices = np.asarray(fields["vertex_positions"])
    n = np.array(normal) / np.linalg.norm(normal)
    np.testing.assert_allclose((vertices - ground.point) @ n, 0.0, atol=1e-12)
    np.testing.assert_allclose(vertices.mean(axis=0), ground.point, atol=1e-12)
    sides = np.linalg.norm(np.roll(vertices, -1, axis=0) - vertices, axis=1)
    np.testing.assert_allclose(sides, 6.0, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(vertices[2:] - vertices[:2], axis=1), 6.0 * np.sqrt(2), rtol=1e-12)
    assert sorted(map(tuple, fields["triangle_indices"])) == [(0, 1, 2), (0, 2, 3)]
    twice = np.array([np.cross(vertices[j] - vertices[i], vertices[k] - vertices[i]) @ n
                      for i, j, k in fields["triangle_indices"]])  # twice each triangle's signed area
    np.testing.assert_allclose(twice * np.sign(twice[0]), [36.0, 36.0], rtol=1e-12)  # half the square each, one way


def test_tensor_column_is_rerun_s_own_conversion_of_each_tensor():
    import pyarrow as pa
    import rerun as rr

    from pipeline.recording.writer import tensor_column

    vectors = [np.array([0.0, 1.5, 0.0]), np.zeros(2), np.array([0.0, 2.0, 3e-9, 0.0])]
    theirs = pa.concat_arrays([rr.components.TensorDataBatch(v).as_arrow_array() for v in vectors])
    assert tensor_column(vectors).as_arrow_array().equals(theirs)


def test_mu_bars_round_trip(contact_rrd, contact_run):
    with dataset(contact_rrd) as data:
        raw = data.filter_contents(["/mu"]).reader(index="step").to_arrow_table().to_pylist()
    bars = {row["step"]: row for row in raw}
    for record in contact_run.records:
        s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(record.P.astype(np.float32), axis=0), axis=1))))
        values = bars[record.step]["/mu:BarChart:values"][0]["buffer"]
        abscissa = bars[record.step]["/mu:BarChart:abscissa"][0]["buffer"]
        np.testing.assert_array_equal(values, np.concatenate(([0.0], record.mu, [0.0])))
        np.testing.assert_allclose(abscissa, np.concatenate(([0.0], s[record.chi], [s[-1]])), rtol=1e-6)
