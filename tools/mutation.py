"""Mutation testing one module at a time, each against the tests that exercise it.

    python tools/mutation.py run [MODULE ...]      # mutmut on each module (default: MODULES, in order)
    python tools/mutation.py sample [MODULE ...]   # the same on every fifth mutant of each function
    python tools/mutation.py results [MODULE ...]  # per module: killed / survived / equivalent / timeout
    python tools/mutation.py show MODULE [MUTANT ...]  # the diffs of these mutants (default: those not killed)
    python tools/mutation.py why MODULE [MUTANT ...]   # the failure that killed each (default: every killed one)

mutmut 3.10 reads a single configuration (``[tool.mutmut]`` in pyproject.toml),
whose test selection would be the whole fast tier for every module: a mutant
that survives then costs every test that reaches its function, minutes each.
Here each module gets its own selection (:data:`MODULES`) and its own mutants
directory ``mutants/<module>/``, so that results are cached per module and a
change of one selection does not invalidate the others.  Everything else
(timeouts, pytest arguments, copied files) comes from ``[tool.mutmut]``.  Each
module runs in a child process with one mutmut worker and single-threaded BLAS,
which leaves the other core of a 2-core machine free.

The compiled kernels (functions decorated ``@kernel``, numba's njit with a disk
cache: :mod:`stemsolver.compiled.jit`) need two things.  mutmut 3 leaves every decorated
function unmutated, so their bodies would never be scored: :func:`mutate_kernels`
lets it mutate a function whose only decorator is ``@kernel`` (the trampoline goes
beneath the decorator, and each mutant copy keeps it; a bare ``mutmut run`` still
skips them).  And a trampoline is a Python function that dispatches on the active
mutant, which numba cannot compile: with the JIT on, every mutant of a kernel would
fail to compile in the first test that calls it and count as killed.  So a module
that defines kernels runs with ``NUMBA_DISABLE_JIT=1`` (:func:`compiled`): every
kernel, the mutated ones and those they call, runs as plain Python, the
trampolines dispatch as everywhere else and no cached machine code can hide a
mutant.  The price is time (the kernels' tests run several times slower), which
the focused selections keep to seconds per mutant; a module without kernels runs
with the JIT on.  Plain Python also checks what compiled code does not (an index
past the end of an array raises instead of reading memory).  ``why MODULE`` runs
the module's selection, as the tests stand, with each mutant and prints the first
failure and its error, to check that kills are failed assertions and not errors
of the harness, and that a test written for a survivor kills it.

``sample`` runs mutmut on the mutants numbered 5, 10, 15, ... of each function only
(:data:`SAMPLE`), a fifth of them spread over the whole module, for an estimate of
the score when a full run would take hours; the mutants it leaves are counted as
not run and left out of the score.

Tests that start the command line in a subprocess (``tests/pipeline/run/test_cli.py``,
``test_faults.py``, the recording tests) are left out of every selection: the
subprocess imports the unmutated package, so they can never kill a mutant.

A surviving mutant that no test can tell from the original is listed in
:data:`EQUIVALENT` with the reason; ``results`` counts it apart and says when a
listed one is no longer a survivor (the list is then stale: a renumbering after
an edit of the module).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_KKT = "tests/stemsolver/pushout/test_kkt.py::"
_BREAKDOWN = "tests/hard/test_near_breakdown.py::"
_CATALOGUE = "tests/hard/test_catalogue.py::"
_PROPERTIES = "tests/hard/test_properties.py::"
_DEPTH = "tests/stemsolver/pushout/test_pushout_depth.py::test_no_node_deeper_than_the_tolerance_after_any_push_out["
_DRAWING = "tests/pipeline/recording/test_recording.py::"  # the recording's geometry of the shapes, without a run

#: module: the test files whose tests exercise it (the rest of the fast tier adds minutes per survivor)
MODULES = {
    "pipeline/tables/compare.py": ["tests/pipeline/tables/test_compare_report.py", "tests/pipeline/tables/test_compare_columns.py",
                            "tests/pipeline/tables/test_tables.py"],
    "pipeline/tables/io.py": ["tests/pipeline/tables/test_growing_table.py", "tests/pipeline/tables/test_tables.py",
                           "tests/pipeline/run/test_output_order.py", "tests/pipeline/run/test_app.py"],
    "pipeline/run/summary.py": ["tests/pipeline/run/test_summary.py"],
    "stemsolver/problem/stem.py": ["tests/stemsolver/problem/test_stem.py", "tests/stemsolver/problem/test_stem_invariants.py",
                           "tests/stemsolver/regular/test_free_growth.py", "tests/stemsolver/problem/test_tip_tangent.py"],
    "stemsolver/run/outcomes.py": ["tests/stemsolver/run/test_outcome_definitions.py", "tests/stemsolver/run/test_outcomes.py",
                               "tests/stemsolver/run/test_section7.py"],
    "stemsolver/regular/schemes.py": ["tests/stemsolver/regular/test_scheme_quadrature.py", "tests/stemsolver/regular/test_scheme_order.py",
                              "tests/stemsolver/regular/test_free_growth.py", "tests/stemsolver/problem/test_stem_invariants.py",
                              "tests/stemsolver/regular/test_regular_3d.py", "tests/stemsolver/regular/test_regular_advance.py"],
    "stemsolver/regular/forces.py": ["tests/stemsolver/regular/test_growth_field.py", "tests/stemsolver/regular/test_clinging_law.py",
                             "tests/stemsolver/regular/test_psi_effects.py",
                             "tests/stemsolver/run/test_effects.py", "tests/stemsolver/regular/test_free_growth.py",
                             "tests/stemsolver/regular/test_regular_3d.py", "tests/stemsolver/regular/test_regular_advance.py"],
    "stemsolver/geometry/vectors.py": ["tests/stemsolver/geometry/test_geometry.py", "tests/stemsolver/regular/test_scheme_quadrature.py",
                               "tests/stemsolver/problem/test_stem.py"],
    **{f"stemsolver/shapes/{module}.py": ["tests/stemsolver/shapes/test_obstacle_validation.py",
                                          "tests/stemsolver/shapes/test_distances.py",
                                          "tests/stemsolver/problem/test_validation.py",
                                          "tests/stemsolver/shapes/test_polygon.py",
                                          *(_DRAWING + name for name in (
                                              "test_capsule_axis_quaternion_turns_e3_onto_the_axis",
                                              "test_capsule_axis_quaternion_along_the_pole",
                                              "test_planar_capsule_outline_is_its_boundary",
                                              "test_half_space_quad_is_a_square_of_its_boundary_plane",
                                              "test_half_plane_line_lies_on_its_boundary_line"))]
       for module in ("base", "kernels", "box", "capsule", "disc", "half_plane", "polygon", "union")},
    "stemsolver/shapes/field.py": ["tests/stemsolver/shapes/test_distances.py", "tests/stemsolver/regular/test_growth_field.py"],
    "stemsolver/run/solver.py": ["tests/stemsolver/run/test_record_figures.py", "tests/stemsolver/run/test_api.py",
                                 "tests/stemsolver/run/test_simulation.py",
                                 "tests/stemsolver/run/test_prepare.py::test_prepare_leaves_the_run_as_it_was",
                                 "tests/stemsolver/run/test_prepare.py::test_prepare_steps_one_copy_and_none_after_the_last_step",
                                 "tests/stemsolver/run/test_effects.py", "tests/hard/test_bad_input.py",
                                 "tests/stemsolver/problem/test_tip_tangent.py::"
                                 "test_a_run_starts_growing_along_the_initial_stem_s_tip_tangent"],
    "stemsolver/pushout/dual.py": ["tests/stemsolver/pushout/test_energy.py", "tests/stemsolver/pushout/test_linearisation.py",
                           "tests/stemsolver/pushout/test_least_distance.py", "tests/stemsolver/pushout/test_dual_kernels.py",
                           _KKT + "test_one_linearised_round_squares_the_depth_ol3"],
    # the push-out's runs at the coarser resolutions of these tests: with the JIT off a finer one costs minutes
    "stemsolver/pushout/sqp.py": [_KKT + "test_push_out_is_the_exact_minimiser_in_the_plane",
                              _KKT + "test_one_linearised_round_squares_the_depth_ol3",
                              _BREAKDOWN + "test_catalogue_offsets[0.01]",
                              _BREAKDOWN + "test_threshold_is_the_same_at_every_ds[0.02-contact-at-a-node]",
                              _BREAKDOWN + "test_threshold_is_the_same_at_every_ds[0.02-contact-between-nodes]",
                              _BREAKDOWN + "test_rotation_per_depth_is_the_first_order_push_out[0.01-1.5]",
                              # the parts of a round; in space; the breakdowns (B) of the catalogue, with the KKT spy
                              "tests/stemsolver/pushout/test_pushout_rounds.py", "tests/stemsolver/pushout/test_pushout_3d.py",
                              *(_DEPTH + name for name in ("simulation1]", "wall]", "corner_and_branch]", "union]")),
                              _CATALOGUE + "test_breakdown_on_the_axis_stops_at_the_contact_before_any_rotation[0.02]",
                              _CATALOGUE + "test_breakdown_already_at_the_initial_time_stops_at_the_first_step",
                              _CATALOGUE + "test_grazing_overlap_is_pushed_out_in_proportion_to_its_depth",
                              _CATALOGUE + "test_two_contacts_at_once_in_a_narrow_gap[0.02]",
                              _CATALOGUE + "test_square_corner_with_a_discontinuous_normal[0.02]",
                              _CATALOGUE + "test_stiff_weights_solve_every_dual_to_tolerance",
                              _PROPERTIES + "test_a_stem_wedged_into_a_corner_is_a_certified_breakdown",
                              _PROPERTIES + "test_concave_corner_between_overlapping_discs_completes"],
}

_TO_STRING = "DataFrame.to_string ignores the display options width, max_colwidth and max_rows"
_CASE = "pandas option names are case-insensitive"
_FLOAT64 = "astype(None) is astype(float64): numpy's default dtype"
_PATH = "read_table makes a Path of its argument itself"
_HELP = "text wrapped around an argument's help; the help still names the formats and the default"
_INDEX_NONE = "to_csv(index=None) writes no index, as index=False does"
_NO_NAN_LEFT = "strict() has already replaced every non-finite float, so allow_nan never applies"
_DTYPE = "numbers given as integers only enter float arithmetic (nothing is written into the array in place)"
_NAN = 'float("NAN") is NaN'
_PLANE_COLUMNS = "in 2D the kernel writes column 0 only, and weighted() reads column 0 only"
_ANGLES = "the rotation vectors only enter cos, sin, sqrt and products with floats: integers give the same floats"
_MEDIAL = ("a point inside a box exactly as deep below two faces (on its medial axis, where n is undefined) "
           "takes the other face's normal")
_CENTRE = ("a point exactly at a disc's centre or on a capsule's axis (deep inside, where n is undefined) gets "
           "a NaN normal instead of 0; no run gets there")
_TRUTH = "the array is only tested for truth: ones as floats are true"
_SHORTCUT = ("with no points or no obstacles the kernel gives the same empty or infinite answer: the test is "
             "a shortcut")
_ROUNDING = "a column enters the NNLS with a gradient of 10 m eps |A_jj|^(1/2) or below: rounding"
_NO_CLINGING = "without clinging phi is empty (phi.size is 0): normal, gamma and delta0 are never read"
_AT_THE_MARGIN = ("harmless: a block or pair whose bound is exactly the margin (or the reach) is evaluated too; "
                  "its pairs are kept only below the margin (no test or run meets the equality)")
_LOOSER = ("harmless: a looser lower bound of the block's Phi (the move over more middles, or the box bound of "
           "a last block the last query had whole): more distances evaluated, the same Phi below the margin")
_PIVOT = "another pivot order of the active-set method; the NNLS solution it reaches is the same"
_NNLS_STOP = ("the outer loop stops only at a solve of the passive set (w = z > 0 there) with no gradient above "
              "the tolerance off it, the NNLS optimum, which fixes u: another path, within the cap of 3m + 10 "
              "iterations")
_EXACT_ZERO = ("a passive z of exactly 0.0: the entering variable's z is positive (its gradient is), and no "
               "program met gives another an exact zero")
_SEED = ("the working set's seed (the constraints it starts from, the passive set each least-distance program "
         "starts from): from any seed it grows to the same QP solution on all constraints "
         "(tests/stemsolver/pushout/test_linearisation.py), at the cost of more programs")
_DEPENDENT = ("the singular branch takes a column whose gradient is rounding-sized (one dependent on the passive "
              "ones has none left once they are solved), so what enters after it is rounding too; "
              "tests/stemsolver/pushout/test_dual_kernels.py reaches the branch on programs with rows dependent to "
              "rounding, with the NNLS solution either way")

#: mutant: why it cannot or need not be killed (equivalent: no result changes; harmless: only a
#: detail no caller relies on)
EQUIVALENT: dict[str, str] = {
    # pipeline/tables/compare.py
    "pipeline.tables.compare.xǁComparisonǁreport__mutmut_14": _TO_STRING,
    "pipeline.tables.compare.xǁComparisonǁreport__mutmut_16": _TO_STRING,
    "pipeline.tables.compare.xǁComparisonǁreport__mutmut_18": _TO_STRING,
    "pipeline.tables.compare.xǁComparisonǁreport__mutmut_31": _TO_STRING,
    "pipeline.tables.compare.xǁComparisonǁreport__mutmut_34": _TO_STRING,
    "pipeline.tables.compare.xǁComparisonǁreport__mutmut_37": _TO_STRING,
    "pipeline.tables.compare.xǁComparisonǁreport__mutmut_30": _CASE,
    "pipeline.tables.compare.xǁComparisonǁreport__mutmut_33": _CASE,
    "pipeline.tables.compare.xǁComparisonǁreport__mutmut_36": _CASE,
    "pipeline.tables.compare.xǁComparisonǁreport__mutmut_39": _CASE,
    "pipeline.tables.compare.xǁComparisonǁreport__mutmut_40": "harmless: the drift table printed to 11 decimals instead of 10",
    "pipeline.tables.compare.x_keyed__mutmut_12": "harmless: the message names 9 of the present columns instead of 8",
    "pipeline.tables.compare.x_keyed__mutmut_17": "a boolean key is labelled 1.0 / 0.0 instead of True / False, in both tables alike",
    "pipeline.tables.compare.x_keyed__mutmut_20": "with no numeric key the NaN check selects no column and finds no row either way",
    "pipeline.tables.compare.x_keyed__mutmut_48": "harmless: numeric key labels stay floats; the same rows match, listed in numeric order",
    "pipeline.tables.compare.x_keyed__mutmut_49": _FLOAT64,
    "pipeline.tables.compare.x_column_drift__mutmut_6": _FLOAT64,
    "pipeline.tables.compare.x_column_drift__mutmut_7": _FLOAT64,
    "pipeline.tables.compare.x_column_drift__mutmut_67": "the frame of two label Series takes their index, ref.index[bad]",
    "pipeline.tables.compare.x_column_drift__mutmut_69": "the frame of two label Series takes their index, ref.index[bad]",
    "pipeline.tables.compare.x_main__mutmut_10": _PATH,
    "pipeline.tables.compare.x_main__mutmut_13": _PATH,
    "pipeline.tables.compare.x_main__mutmut_20": _PATH,
    "pipeline.tables.compare.x_main__mutmut_23": _PATH,
    "pipeline.tables.compare.x_main__mutmut_17": "harmless: " + _HELP,
    "pipeline.tables.compare.x_main__mutmut_27": "harmless: " + _HELP,
    "pipeline.tables.compare.x_main__mutmut_39": "harmless: " + _HELP,
    # pipeline/tables/io.py
    "pipeline.tables.io.x_write_table__mutmut_14": _INDEX_NONE,
    "pipeline.tables.io.x_write_json__mutmut_12": _NO_NAN_LEFT,
    "pipeline.tables.io.x_write_json__mutmut_16": _NO_NAN_LEFT,
    "pipeline.tables.io.x_write_json__mutmut_19": _NO_NAN_LEFT,
    "pipeline.tables.io.xǁGrowingTableǁ__init____mutmut_13": "None is as false as False (finished is only tested for truth)",
    "pipeline.tables.io.xǁGrowingTableǁread__mutmut_12": "harmless: the dtype of a table without rows; no value is ever read from it",
    # pipeline/run/summary.py
    "pipeline.run.summary.x_extremes__mutmut_9": _NAN,
    # stemsolver/problem/stem.py
    **{f"stemsolver.problem.stem.xǁStemǁ__init____mutmut_{n}": _DTYPE for n in (3, 5, 13, 15, 27, 29)},
    # stemsolver/run/outcomes.py
    **{f"stemsolver.run.outcomes.x_center__mutmut_{n}": _DTYPE for n in (2, 4, 9, 11, 13, 15)},
    **{f"stemsolver.run.outcomes.x_winding_axis__mutmut_{n}": _DTYPE for n in (3, 5, 7, 9, 11, 13)},
    **{f"stemsolver.run.outcomes.x_outcome_measures__mutmut_{n}": _DTYPE for n in (3, 5, 109, 111)},
    "stemsolver.run.outcomes.x_signed_angles__mutmut_26": _DTYPE,
    "stemsolver.run.outcomes.x_signed_angles__mutmut_28": _DTYPE,
    "stemsolver.run.outcomes.x_outcome_measures__mutmut_41": _NAN,
    "stemsolver.run.outcomes.x_outcome_measures__mutmut_46": _NAN,
    "stemsolver.run.outcomes.x_pass_turn__mutmut_12": _NAN,
    **{f"stemsolver.run.outcomes.x_signed_angles__mutmut_{n}": "u and v are always (n, d) arrays: axis +1 is axis -1"
       for n in (1, 21, 55)},
    **{f"stemsolver.run.outcomes.x_signed_angles__mutmut_{n}": "one vector projected suffices: the other's component "
       "along the axis drops out of both (u x v) . a and u . v" for n in (31, 37)},
    "stemsolver.run.outcomes.x_unwrapped_tip_angle__mutmut_9": "a second row of zeros: only the angle of the first row "
                                                           "is read ([0])",
    "stemsolver.run.outcomes.x_unwrapped_tip_angle__mutmut_13": "the angle from (2, 0) is the angle from (1, 0)",
    "stemsolver.run.outcomes.x_unwrapped_tip_angle__mutmut_21": "the angle to a second segment is computed but never read ([0])",
    "stemsolver.run.outcomes.x_pass_side__mutmut_9": "from a node exactly at the height the interpolation from the next "
                                                 "node above lands on it (w = 0)",
    "stemsolver.run.outcomes.x_pass_side__mutmut_44": "harmless: a crossing exactly at x = c_x, which the definition "
                                                  "(x < c_x left, x > c_x right) leaves open",
    "stemsolver.run.outcomes.x_pass_turn__mutmut_23": "a slice that ends past the last node ends at the last node",
    # stemsolver/regular/schemes.py (the run of 2026-12-24, after the regular step became one kernel)
    "stemsolver.regular.schemes.x_clinging_query__mutmut_33": ("without clinging Phi is empty, so no normal is read: "
                                                               "a row of zeros is as good as none"),
    "stemsolver.regular.schemes.x_euler_turn__mutmut_53": "only the first row of the tip's rotation vector is read",
    **{f"stemsolver.regular.schemes.xǁForwardEulerǁapply__mutmut_{n}": _DTYPE for n in (6, 8)},
    # stemsolver/regular/forces.py
    **{f"stemsolver.regular.forces.x_psi_weighted__mutmut_{n}": _PLANE_COLUMNS for n in (4, 6)},
    **{f"stemsolver.regular.forces.x_psi_weighted__mutmut_{n}": "in the plane only b0 enters Psi: b1 and b2 are "
       "space's" for n in (21, 22)},
    "stemsolver.regular.forces.x_psi_weighted__mutmut_78": "k x e3 has no e3 component: out[i, 2] is 0 before += as before =",
    "stemsolver.regular.forces.xǁGrowthFieldǁ__init____mutmut_25": _NO_CLINGING,
    "stemsolver.regular.forces.xǁGrowthFieldǁ__init____mutmut_1": "GrowthField.model is read by no caller: beta, kappa and "
                                                          "the clinging law are taken from the model in __init__",
    # stemsolver/geometry/vectors.py
    "stemsolver.geometry.vectors.x_rotate__mutmut_6": "v is always (n, d): axis +1 is axis -1",
    **{f"stemsolver.geometry.vectors.x_cos_sin_near__mutmut_{n}": ("harmless: at exactly the end of a polynomial's "
       "range the lower degree (or the polynomial instead of the library) still truncates below 1e-17")
       for n in (5, 10, 22)},
    "stemsolver.geometry.vectors.x_turn__mutmut_1": "the rotation runs over the rows of k: the rows of I past them are "
                                                    "never read",
    "stemsolver.geometry.vectors.x_turn__mutmut_23": "the extension is one vector: the second angle is never read",
    **{f"stemsolver.geometry.vectors.x_rotate__mutmut_{n}": _ANGLES for n in (16, 18, 24, 26)},
    **{f"stemsolver.geometry.vectors.x_columns__mutmut_{n}": _DTYPE for n in (6, 8)},
    "stemsolver.geometry.vectors.x_columns__mutmut_10": "numpy takes any negative size in reshape as the one it infers",
    # stemsolver/shapes/polygon.py (the run of 2026-12-24)
    **{f"stemsolver.shapes.polygon.xǁPolygonǁ{name}__mutmut_{n}": _DTYPE for name, ns in
       (("validate", (29, 31)), ("counter_clockwise", (3, 5)), ("drawing", (3, 5)), ("size", (3, 5)),
        ("bounds", (3, 5))) for n in ns},
    **{f"stemsolver.shapes.polygon.x_segments_meet__mutmut_{n}": ("the quotient has the product's sign; where the "
       "divisor is 0 (an end on the other's line) the test of the ends decides, as for the product")
       for n in (27, 30)},
    **{f"stemsolver.shapes.polygon.x_segments_meet__mutmut_{n}": ("an end on the other's line while the other's ends "
       "lie either side is a meeting, which the test of the ends finds too") for n in (28, 31)},
    "stemsolver.shapes.polygon.xǁPolygonǁvalidate__mutmut_97": ("a zero dot of collinear edges needs an edge of "
                                                                "length 0, a repeated vertex refused before"),
    "stemsolver.shapes.polygon.xǁPolygonǁcounter_clockwise__mutmut_27": "a simple polygon has no zero area",
    "stemsolver.shapes.polygon.xǁPolygonǁwinding_center__mutmut_9": ("the centroid by the shoelace formula either way "
                                                                    "round: the crosses and the area change sign together"),
    "stemsolver.shapes.polygon.xǁPolygonǁsize__mutmut_19": "the edges of consecutive corners either way round: the same lengths",
    **{f"stemsolver.shapes.polygon.xǁPolygonǁprimitives__mutmut_{n}": ("the edges' outer normals enter only the sign "
       "of a dot product: any positive scale") for n in (24, 27)},
    **{f"stemsolver.shapes.polygon.x_edge__mutmut_{n}": "an infinite Phi never wins: its normal is never read"
       for n in (14, 15)},
    **{f"stemsolver.shapes.polygon.x_no_distance__mutmut_{n}": "an infinite Phi never wins: its normal is never read"
       for n in (1, 2, 3)},
    **{f"stemsolver.shapes.polygon.x_distance__mutmut_{n}": "the first edge's finite Phi replaces the initial normal"
       for n in (3, 4)},
    "stemsolver.shapes.polygon.x_distance__mutmut_43": "in the plane the third component is never stored",
    **{f"stemsolver.shapes.polygon.x_edge__mutmut_{n}": ("harmless: a point projecting exactly onto an edge's end "
       "gets the same Phi from the end's edge or from its line") for n in (13, 18)},
    "stemsolver.shapes.polygon.x_edge__mutmut_50": ("harmless: x - a is orthogonal to a corner's pseudo-normal only on "
                                                    "the bounds of its cone, a set of measure 0"),
    "stemsolver.shapes.polygon.x_distance__mutmut_40": "harmless: " + _MEDIAL,
    # stemsolver/run/solver.py (the run of 2026-12-24; figures matched again by mutmut's generator after its pass
    # was given the push-out's nodes, 2026-12-24, late evening)
    **{f"stemsolver.run.solver.x_figures__mutmut_{n}": _TRUTH for n in (112, 114)},
    "stemsolver.run.solver.x_figures__mutmut_116": "the entry past the last node is never set: it stays False",
    "stemsolver.run.solver.x_figures__mutmut_20": ("the least |k|^2 starts at 1 or 2: it differs only when every "
                                                   "|k| > 1, where the largest deviates more"),
    "stemsolver.run.solver.x_figures__mutmut_131": "without masses there is no push-out, no Phi, and chi is empty",
    # stemsolver/run/solver.py (the sample of 2026-12-24, afternoon, after the steps became blocks of one call)
    **{f"stemsolver.run.solver.x_block__mutmut_{n}": ("the element of a list comprehension over range(0) is never "
       "made: it types the empty list only") for n in (25, 30, 35)},
    "stemsolver.run.solver.x_block__mutmut_10": ("the width of the empty omega_k and of the plane's zero omega "
                                                 "without contact: a record takes the plane's first column, an "
                                                 "empty last omega_k is a cold start whatever its width"),
    "stemsolver.run.solver.x_block__mutmut_46": "a block makes one step at least, which sets the count",
    **{f"stemsolver.run.solver.x_block__mutmut_{n}": ("the diagnosis before the first step is read by no one: a "
       "step with contact sets its own, and one without none is read (a None would not compile)")
       for n in (51, 56, 66, 71)},
    "stemsolver.run.solver.x_block__mutmut_116": ("the fourth grid slot is read by strang only, whose three frozen "
                                                  "grids fill it (a None would not compile)"),
    "stemsolver.run.solver.x_block__mutmut_164": ("the ages t - sigma are read by the energy only where e^{-beta "
                                                  "age} underflows (None would not compile)"),
    "stemsolver.run.solver.xǁSimulationǁblock__mutmut_154": ("the kept rounds' ages are read by the energy only where "
                                                            "e^{-beta age} underflows"),
    "stemsolver.run.solver.xǁSimulationǁschedule__mutmut_30": "the times are floats: numpy's default dtype for them",
    "stemsolver.run.solver.xǁSimulationǁrecord__mutmut_34": "a zero mass at the root is no contact",
    "stemsolver.run.solver.xǁSimulationǁrecord__mutmut_18": ("the record of step 0 has no Phi, so the tolerance it is "
                                                             "compared with is never read"),
    "stemsolver.run.solver.xǁSimulationǁrecord__mutmut_68": "a record's seconds are an empty dict by default",
    "stemsolver.run.solver.xǁSimulationǁrecord__mutmut_21": ("the middles given are not read where the nodes are not: "
                                                             "the pass makes both"),
    # stemsolver/shapes/*.py (the runs of 2026-12-24; they were stemsolver/obstacles.py)
    "stemsolver.shapes.base.x_row__mutmut_1": "the radius [6] is read for discs and capsules only, which always give it",
    **{f"stemsolver.shapes.half_plane.x__unit__mutmut_{n}": "_unit gets one normal (a 1-D array): the norm over "
       "every axis is the norm over the last, and keepdims does not change the division" for n in (3, 6, 7, 10)},
    **{f"stemsolver.shapes.half_plane.x__unit__mutmut_{n}": "only a zero normal reaches the other branch, and "
       "validate refuses it" for n in (14, 18, 20)},
    **{f"stemsolver.shapes.{module}.xǁ{shape}ǁbounds__mutmut_{n}": _DTYPE for module, shape, ns in
       (("disc", "Disc", (3, 5)), ("capsule", "Capsule", (3, 5, 7, 9)), ("box", "Box", (3, 5, 7, 9))) for n in ns},
    **{f"stemsolver.shapes.half_plane.xǁHalfPlaneǁprimitives__mutmut_{n}": _DTYPE for n in (7, 9)},
    **{f"stemsolver.shapes.half_plane.xǁHalfPlaneǁdrawing__mutmut_{n}": _DTYPE for n in (3, 5, 9, 11)},
    **{f"stemsolver.shapes.half_plane.xǁHalfPlaneǁdrawing__mutmut_{n}": ("harmless: another helper vector off the "
       "normal gives another square of the same plane, its sides turned") for n in (41, 42, 43, 48, 49, 50)},
    "stemsolver.shapes.half_plane.xǁHalfPlaneǁdrawing__mutmut_46": "harmless: a normal exactly 0.9 along x takes "
                                                                   "either helper, neither along it",
    "stemsolver.shapes.half_plane.xǁHalfPlaneǁdrawing__mutmut_60": ("the square is symmetric about its point: its "
                                                                    "corners negated are the same square"),
    **{f"stemsolver.shapes.kernels.xǁShapeArraysǁ{name}__mutmut_{n}": _DTYPE for name, n in
       (("of", 10), ("of", 12), ("of", 19), ("of", 21), ("sdist", 10), ("sdist", 12))},
    **{f"stemsolver.shapes.box.x_distance__mutmut_{n}": "face is set at the first axis (every gap exceeds -inf)"
       for n in (12, 24)},
    **{f"stemsolver.shapes.box.x_distance__mutmut_{n}": "is_out None or a test is that test's truth, as False or it is"
       for n in (14, 34)},
    "stemsolver.shapes.box.x_distance__mutmut_44": "in the plane the third component is never stored",
    "stemsolver.shapes.box.x_distance__mutmut_82": "harmless: " + _MEDIAL,
    "stemsolver.shapes.box.x_box_axis__mutmut_4": "harmless: " + _MEDIAL,
    "stemsolver.shapes.box.x_box_axis__mutmut_6": "dividing by +-1 is multiplying by +-1",
    "stemsolver.shapes.box.x_box_axis__mutmut_15": "at rel = 0 the gap is -h < 0: the component is 0 times the sign",
    **{f"stemsolver.shapes.{module}.x_bound__mutmut_2": ("harmless: a box bound without the third axis (d None is "
       "not 3) is a lower one: the broad phase evaluates more") for module in ("box", "capsule")},
    **{f"stemsolver.shapes.capsule.x_round_distance__mutmut_{n}": "in the plane the third coordinates are zeros: "
       "v2 = 0 either way" for n in (60, 94)},
    **{f"stemsolver.shapes.capsule.x_round_distance__mutmut_{n}": "in the plane the third component is never "
       "stored nor summed" for n in (67, 98)},
    **{f"stemsolver.shapes.capsule.x_round_distance__mutmut_{n}": "harmless: " + _CENTRE for n in (86, 87)},
    "stemsolver.shapes.capsule.x_round_distance__mutmut_89": "at r = 0 v is the zero vector: divided by 1 or 2 it is 0",
    "stemsolver.shapes.disc.x_distance__mutmut_4": "the capsule flag is only tested for truth: None is false, as False",
    **{f"stemsolver.shapes.{module}.xǁ{shape}ǁwinding_{what}__mutmut_{n}": _DTYPE for module, shape, what, ns in
       (("box", "Box", "center", (2, 4)), ("disc", "Disc", "center", (2, 4)), ("capsule", "Capsule", "center", (5, 7, 9, 11)),
        ("capsule", "Capsule", "axis", (3, 5, 7, 9))) for n in ns},
    **{f"stemsolver.shapes.capsule.x_outline__mutmut_{n}": "harmless: another number of points on each cap of the "
       "drawing (each on the boundary, no chord cutting across)" for n in (1, 20)},
    **{f"stemsolver.shapes.capsule.x_outline__mutmut_{n}": "only the direction of u is read (its angle)"
       for n in (3, 6)},
    **{f"stemsolver.shapes.capsule.x_outline__mutmut_{n}": "the cosine and sine have the period 2 pi: angle - pi is "
       "angle + pi" for n in (47, 50)},
    **{f"stemsolver.shapes.kernels.x_{name}__mutmut_{n}": "in the plane the third coordinate of a point or a box is "
       "never read" for name, n in (("evaluate", 52), ("lower_bounds", 18), ("lower_bounds", 26))},
    **{f"stemsolver.shapes.kernels.x_lower_bounds__mutmut_{n}": "no shape's bound reads params or p (each takes its "
       "row)" for n in (51, 52)},
    **{f"stemsolver.shapes.half_plane.x_bound__mutmut_{n}": ("for a zero component of the normal either corner "
       "adds (corner - p) * 0 = 0") for n in (11, 17, 27)},
    "stemsolver.shapes.kernels.x_nearest__mutmut_18": "harmless: a point exactly as near two obstacles gets the later "
                                                     "one's index and normal (both are nearest)",
    **{f"stemsolver.shapes.kernels.x_signed_distance__mutmut_{n}": _TRUTH for n in (3, 5)},
    "stemsolver.shapes.kernels.x_signed_distance__mutmut_9": "the columns past the last obstacle are never read",
    **{f"stemsolver.shapes.kernels.x_signed_distance__mutmut_{n}": "sdist discards the evaluation counts"
       for n in (13, 15, 16)},
    "stemsolver.shapes.kernels.x_signed_distance__mutmut_26": "merged None is false, as False: the per-obstacle columns",
    # stemsolver/shapes/field.py (the run of 2026-12-24)
    **{f"stemsolver.shapes.field.x_{name}__mutmut_{n}": _AT_THE_MARGIN
       for name, n in (("near_bounds", 11), ("middles_nearest", 83), ("bounded_pairs", 20), ("block_near", 3),
                       ("pairs_below", 27), ("pairs_below", 67))},
    **{f"stemsolver.shapes.field.x_{name}__mutmut_{n}": "merged None is false, as False: the per-obstacle columns"
       for name, n in (("middles_nearest", 87), ("near_pairs", 14), ("bounded_pairs", 29), ("pairs_below", 82))},
    **{f"stemsolver.shapes.field.x_middles_nearest__mutmut_{n}": _LOOSER for n in (20, 21, 30)},
    "stemsolver.shapes.field.x_block_near__mutmut_5": ("every block's points are then looked at one by one, with "
                                                      "the same test per point: the same pairs evaluated"),
    **{f"stemsolver.shapes.field.x_pairs_below__mutmut_{n}": _TRUTH for n in (39, 41)},
    "stemsolver.shapes.field.x_pairs_below__mutmut_64": "hit is only tested for truth: None is false, as False",
    "stemsolver.shapes.field.xǁDistanceFieldǁ_args__mutmut_3": _DTYPE,
    "stemsolver.shapes.field.xǁDistanceFieldǁ_args__mutmut_5": _DTYPE,
    "stemsolver.shapes.field.xǁDistanceFieldǁquery__mutmut_1": _SHORTCUT,
    "stemsolver.shapes.field.xǁDistanceFieldǁnear__mutmut_1": _SHORTCUT,
    "stemsolver.shapes.field.xǁMiddleBoundsǁ__init____mutmut_5": ("a first query keeps no block's bound from one row "
                                                                  "of bounds without its middles: the broad phase's boxes"),
    # stemsolver/pushout/sqp.py (the full run with the inlined kernels mutated)
    # iterate_plane, iterate_space, at_rest and rounds renumbered on the code of 2026-12-24, evening (c684e4d), by
    # the mutation itself: their numbers had gone stale with the iterate's split loops and the warm start
    "stemsolver.pushout.sqp.x_iterate_plane__mutmut_63": ("P_0 = 0 in every iterate: the root's term of the step is 0 "
                                                      "whichever of its coordinates is read"),
    **{f"stemsolver.pushout.sqp.x_iterate_plane__mutmut_{n}": "the root's term of the step is |0 - P_0| = |0 + P_0|"
       for n in (60, 65)},
    **{f"stemsolver.pushout.sqp.x_iterate_space__mutmut_{n}": "P_0 = 0 in every iterate: the root's term of the step "
       "is 0 whichever of its coordinates is read, with either sign" for n in (112, 115, 117, 120, 122)},
    "stemsolver.pushout.sqp.x_trial_depth__mutmut_5": "the row past the last node of the zero arrays is never read",
    **{f"stemsolver.pushout.sqp.x_{name}__mutmut_{n}": "keys node * PAIRS + obstacle held as floats: integers below "
       "2^53, exact as floats and compared the same (with the JIT off; compiled, numba would have to unify them with "
       "the int64 keys)" for name, n in (("active_keys", 10), ("pair_keys", 5))},
    "stemsolver.pushout.sqp.x_members__mutmut_5": _TRUTH,
    **{f"stemsolver.pushout.sqp.x_at_rest__mutmut_{n}": "the step and the largest turn of P(t_k-) are never read: a "
       "round's step and the warm start's trust region are an iterate's" for n in (19, 24)},
    "stemsolver.pushout.sqp.x_no_turns__mutmut_5": "an array with a column more than is written: the extra one is never read",
    "stemsolver.pushout.sqp.x_rounds__mutmut_55": ("the deepest node is read only where the rounds end badly, and set "
                                           "there (with the JIT off; compiled, numba would have to type None)"),
    "stemsolver.pushout.sqp.x_rounds__mutmut_60": "harmless: a stem exactly tol deep is pushed out as well",
    "stemsolver.pushout.sqp.xǁPushOutǁ__init____mutmut_15": ("a first warm start of key 0, the pair (node 0, obstacle 0): "
                                                        "the root is never a candidate, so it matches nothing"),
    "stemsolver.pushout.sqp.xǁPushOutǁarguments__mutmut_20": "the segment lengths are an array of floats already",
    "stemsolver.pushout.sqp.x_within_trust_region__mutmut_6": ("harmless: a step that turns by exactly TRUST_TURN is "
                                                       "scaled by 1"),
    "stemsolver.pushout.sqp.x_rounds__mutmut_176": "harmless: a turn of exactly breakdown_rate * E is a breakdown too",
    **{f"stemsolver.pushout.sqp.x_rounds__mutmut_{n}": "a breakdown has a non-empty working set (an infeasible LDP has "
       "rows; without any the target is 0, which turns by no more than breakdown_rate * E), so G is never empty "
       "there" for n in (186, 193)},
    "stemsolver.pushout.sqp.x_rounds__mutmut_96": "harmless: a first iterate that turns by exactly TRUST_TURN is scaled by 1",
    "stemsolver.pushout.sqp.x_rounds__mutmut_199": ("a step that turns by exactly TRUST_TURN goes through limit, which "
                                                "hands it back unchanged"),
    "stemsolver.pushout.sqp.x_rounds__mutmut_283": "harmless: KKT residuals of exactly tol do not stop the rounds",
    "stemsolver.pushout.sqp.x_rounds__mutmut_289": ("a push-out that misses the KKT conditions has candidates: every "
                                                "pair within the margin of P(t_k-) stays one, and without any the "
                                                "first round meets the conditions"),
    **{f"stemsolver.pushout.sqp.x_rounds__mutmut_{n}": "the working set of a push-out with no round is empty: its "
       "dtype indexes nothing (with the JIT off; compiled, numba would have to unify it with the int64 sets of "
       "the loop)" for n in (49, 51)},
    **{f"stemsolver.pushout.sqp.xǁPushOutǁarguments__mutmut_{n}": "stem.k, stem.k_ext and the lengths are arrays of "
       "floats already" for n in (11, 13, 15, 17, 19, 21)},
    "stemsolver.pushout.sqp.xǁPushOutǁarguments__mutmut_9": ("like of zeros with a fourth column: only its number of "
                                                         "dimensions is read, to pick the kernels"),
    **{f"stemsolver.pushout.sqp.x_limit__mutmut_{n}": "harmless: " + what for n, what in (
        (8, "an iterate exactly tol deep counts as outside: its step is only scaled"),
        (11, "the bisection from [0, 2] first tries the whole scaled step, outside by the branch's own test, and "
             "ends 2^-29 instead of 2^-30 of it past the boundary: outside up to tol either way"),
        (14, "31 halvings instead of 30: the bisection ends 2^-31 of the step past the boundary"),
        (31, "a trial exactly tol deep counts as inside"),
        (33, "a whole scaled step that leaves the stem inside is bisected from [1, 1]: every trial is that step, "
             "which is handed back"))},
    **{f"stemsolver.pushout.sqp.xǁPushOutǁ__init____mutmut_{n}": "the empty warm start of the first push-out as "
       "floats matches no key (with the JIT off; compiled, numba would have to unify it with the int64 keys "
       "rounds assigns)" for n in (14, 16)},
    "stemsolver.pushout.sqp.xǁPushOutǁ__init____mutmut_17": "a first warm start of key 0, the pair (node 0, obstacle 0): "
                                                        "the root is never a candidate, so it matches nothing",
    "stemsolver.pushout.sqp.xǁPushOutǁ__init____mutmut_18": "the program before the first push-out is never read",
    "stemsolver.pushout.sqp.x_kkt__mutmut_8": "harmless: the complementarity residual over no pair; a round that "
                                          "moves no node by more than tol leaves every pair with mass on the "
                                          "boundary to O(tol^2), since the QP's own active rows do",
    **{f"stemsolver.pushout.sqp.x_solve__mutmut_{n}": "harmless: wrong keys of the warm start (none match, or other "
       "obstacles'); the working set still solves the same QP on all constraints" for n in (36, 37)},
    "stemsolver.pushout.sqp.xǁPushOutǁ_breakdown__mutmut_27": _NAN,
    # stemsolver/pushout/dual.py (numbered on the code of 2026-12-24, after constraint_sums)
    "stemsolver.pushout.dual.x_whitened_columns__mutmut_5": "in the plane the columns X are never read",
    **{f"stemsolver.pushout.dual.x_whitened_columns__mutmut_{n}": "an array with a row or column more than is written: "
       "the extra one is never read" for n in (6, 8, 9, 19, 22, 23)},
    **{f"stemsolver.pushout.dual.x_energy_metric__mutmut_{n}": "stem.k and the segment lengths are arrays of floats already"
       for n in (12, 14, 16, 18)},
    "stemsolver.pushout.dual.x_energy__mutmut_48": "harmless: a decay of exactly the least normal number",
    **{f"stemsolver.pushout.dual.x_segment_rows_space__mutmut_{n}": "harmless: a term of the series of a or b below "
       "SMALL_TURN changed by at most 1e-13 of them (theta^2 < 0.0025), below what the tests and the push-out's tolerance "
       "resolve" for n in (26, 38, 41, 44, 45)},
    "stemsolver.pushout.dual.x_segment_rows_space__mutmut_7": "harmless: |Omega| of exactly SMALL_TURN takes the series",
    "stemsolver.pushout.dual.x_segment_rows_space__mutmut_9": ("harmless: the closed form of a and b from |Omega| = 1.1e-2 "
                                                       "on loses eps / |Omega|^2 < 2e-12 of them to the cancellation "
                                                       "in 1 - c, below what the tests resolve"),
    "stemsolver.pushout.dual.x_gram_entry__mutmut_1": "two equal indices swapped are the same indices",
    **{f"stemsolver.pushout.dual.x_working_set__mutmut_{n}": _TRUTH for n in (3, 5)},
    **{f"stemsolver.pushout.dual.x_working_set__mutmut_{n}": "harmless: " + _SEED for n in (7, 8, 44, 47, 58, 59, 60)},
    "stemsolver.pushout.dual.x_working_set__mutmut_24": ("harmless: solved is set at the first feasible solve; before "
                                                 "it only an infeasible program returns, whose omega no caller reads"),
    **{f"stemsolver.pushout.dual.x_working_set__mutmut_{n}": "the solution of an empty working set is never read (the "
       "loops over the working set are empty): it is there for numba's typing" for n in (29, 31)},
    "stemsolver.pushout.dual.x_working_set__mutmut_55": "None is false as False is",
    "stemsolver.pushout.dual.x_factor_solve__mutmut_28": "L is lower triangular and z[order[q]] for q <= i is still 0 "
                                                 "when row i is solved",
    **{f"stemsolver.pushout.dual.x_passive_start__mutmut_{n}": "harmless: another first passive set; any is a state "
       "of the method, from which its steps reach the same minimum" for n in (43, 44, 45)},
    **{f"stemsolver.pushout.dual.x_least_distance__mutmut_{n}": _TRUTH for n in (23, 25, 28, 30)},
    **{f"stemsolver.pushout.dual.x_least_distance__mutmut_{n}": "harmless: " + _ROUNDING for n in (58, 59, 64, 88)},
    **{f"stemsolver.pushout.dual.x_least_distance__mutmut_{n}": "harmless: " + _PIVOT for n in (90, 91, 93)},
    **{f"stemsolver.pushout.dual.x_least_distance__mutmut_{n}": "harmless: " + _NNLS_STOP
       for n in (69, 70, 109, 132, 136, 139, 140, 141, 153, 163)},
    "stemsolver.pushout.dual.x_least_distance__mutmut_111": "harmless: " + _DEPENDENT,
    **{f"stemsolver.pushout.dual.x_least_distance__mutmut_{n}": "enter and leave are only compared with 0"
       for n in (75, 129)},
    **{f"stemsolver.pushout.dual.x_least_distance__mutmut_{n}": "None stored in a boolean array is False"
       for n in (147, 170)},
    "stemsolver.pushout.dual.x_least_distance__mutmut_86": ("with the JIT off a zero size divides as numpy's float64 "
                                                    "(inf, and factor_append bars the null column); compiled, the "
                                                    "division raises: tests/stemsolver/pushout/test_least_distance.py"
                                                    "::test_a_vanished_row_with_a_gram_of_rounding_never_enters"),
    "stemsolver.pushout.dual.x_least_distance__mutmut_208": "harmless: denom exactly 1e-12",
}

STATUSES = ("killed", "survived", "equivalent", "timeout", "no tests", "other", "not checked")
#: the mutants of a sample: those numbered 5, 10, 15, ... in each function (mutmut matches names with fnmatch)
SAMPLE = "*__mutmut_*[05]"


def compiled(module: str) -> bool:
    """Does ``module`` define compiled kernels, ``@kernel`` or ``@kernel(inline=True)`` (then its mutants run with
    the JIT off: a kernel that inlines a mutated one would not compile its trampoline either)?"""
    text = (ROOT / module).read_text()
    return "\n@kernel\n" in text or "\n@kernel(inline=True)\n" in text


def mutate_kernels() -> None:
    """Let mutmut mutate the functions whose only decorator is ``@kernel`` or ``@kernel(inline=True)``.

    mutmut skips every decorated function (a decorator runs when the function is
    defined, and a copy of it may register twice); ``kernel`` only wraps the function
    in a lazily compiling dispatcher, which with the JIT off is the function itself.
    The inlined kernels (the push-out's thin steps, the shapes' formulas) are kernels
    too: matching the bare name only would leave them unmutated, silently.
    """
    import libcst as cst
    import libcst.matchers as m
    from mutmut.mutation.file_mutation import MutationVisitor

    skip = MutationVisitor._skip_node_and_children

    def skip_unless_kernel(self, node):
        if isinstance(node, cst.FunctionDef) and len(node.decorators) == 1 and m.matches(
                node.decorators[0].decorator, m.Name("kernel") | m.Call(func=m.Name("kernel"))):
            return skip(self, node.with_changes(decorators=()))  # the other rules still apply
        return skip(self, node)

    MutationVisitor._skip_node_and_children = skip_unless_kernel


def mutants_dir(module: str) -> Path:
    return Path("mutants") / Path(module).with_suffix("").as_posix().replace("/", ".")


def configure(module: str):
    """mutmut's configuration from pyproject.toml, narrowed to ``module`` and its tests."""
    from mutmut import configuration

    configuration.reset_config()
    cfg = configuration.config()
    cfg.only_mutate = [module]
    cfg.pytest_add_cli_args_test_selection = list(MODULES[module])
    cfg.mutants_dir = mutants_dir(module)
    cfg.resolved_mutated_source_paths = [(ROOT / cfg.mutants_dir / p).resolve() for p in cfg.source_paths]
    return cfg


def child(command: str, module: str, *names: str) -> None:
    """In this process: mutmut ``command`` (run, show) for one module."""
    os.chdir(ROOT)
    configure(module)
    mutate_kernels()
    from mutmut.__main__ import cli

    if command in ("run", "sample"):
        cli(["run", "--max-children", "1", *([SAMPLE] if command == "sample" else [])], standalone_mode=False)
        return
    from mutmut.mutation.diff_apply import get_diff_for_mutant

    found = statuses(module)
    if command == "why":
        shutil.copytree(ROOT / "tests", ROOT / mutants_dir(module) / "tests", dirs_exist_ok=True)  # as they stand
        errors: dict[str, int] = {}
        for name in names or [n for n, status in found.items() if status == "killed"]:
            error, line = first_failure(module, name)
            errors[error or "none"] = errors.get(error or "none", 0) + 1
            print(f"{name}: {line}", flush=True)
        print("first errors:", ", ".join(f"{error} {count}" for error, count in sorted(errors.items())))
        return
    for name in names or [n for n, status in found.items() if status not in ("killed", "timeout")]:
        reason = EQUIVALENT.get(name)
        print(f"# {name}: {found[name]}" + (f" (equivalent: {reason})" if reason else ""))
        print(get_diff_for_mutant(name, path=module))


def first_failure(module: str, name: str) -> tuple[str, str]:
    """(the error type, the first test to fail and the error) with mutant ``name`` active, among
    the module's selection (as it stands, so a test written for a survivor counts): ("", "no
    test failed") when none fails.

    Runs in a forked process, as mutmut runs each mutant, so that caches filled by one
    mutant's tests do not reach the next.
    """
    import pytest
    from mutmut.mutation.trampoline import set_mutant_under_test

    read, write = os.pipe()
    pid = os.fork()
    if pid:
        os.close(write)
        with os.fdopen(read) as pipe:
            told = pipe.read()
        os.waitpid(pid, 0)
        return tuple(told.split("\t")) if told else ("", "no test failed")

    class FirstFailure:
        def pytest_exception_interact(self, node, call, report):
            if not told:
                where = call.excinfo.traceback[-1]
                message = " ".join(str(call.excinfo.value).split())[:160]
                told.append(f"{call.excinfo.typename}\t{node.nodeid}: {call.excinfo.typename}: {message} "
                            f"[{Path(str(where.path)).name}:{where.lineno + 1}]")

    told: list[str] = []
    os.close(read)
    quiet = os.open(os.devnull, os.O_WRONLY)
    os.dup2(quiet, 1)  # pytest's own report
    os.dup2(quiet, 2)
    os.chdir(ROOT / mutants_dir(module))
    sys.path.insert(0, os.getcwd())
    set_mutant_under_test(name)
    pytest.main(["-x", "-q", "-p", "no:cacheprovider", "--tb=no", *MODULES[module]], plugins=[FirstFailure()])
    with os.fdopen(write, "w") as pipe:
        pipe.write("".join(told))
    os._exit(0)


def statuses(module: str) -> dict[str, str]:
    """mutant: status, from the meta file mutmut keeps beside the mutated copy."""
    from mutmut.stats import status_by_exit_code

    meta = ROOT / mutants_dir(module) / f"{module}.meta"
    if not meta.exists():
        return {}
    codes = json.loads(meta.read_text())["exit_code_by_key"]
    return {name: status_by_exit_code[code] for name, code in codes.items()}


def score(module: str) -> tuple[dict[str, int], list[tuple[str, str]], list[str]]:
    """(count per status, survivors [(mutant, status)] not listed as equivalent, stale EQUIVALENT entries)."""
    counts = dict.fromkeys(STATUSES, 0)
    open_, stale = [], []
    found = statuses(module)
    for name, status in sorted(found.items()):
        if name in EQUIVALENT:
            if status == "survived":
                status = "equivalent"
            else:
                stale.append(name)
        if status not in counts:
            status = "other"
        counts[status] += 1
        if status in ("survived", "no tests", "other"):
            open_.append((name, found[name]))
    prefix = Path(module).with_suffix("").as_posix().replace("/", ".")
    stale += [name for name in EQUIVALENT if name.startswith(prefix + ".") and name not in found]
    return counts, open_, stale


def results(modules: list[str]) -> int:
    print("| module | mutants | killed | survived | equivalent or harmless | timeout | no tests | other | not run "
          "| killed of the rest |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    problems = []
    for module in modules:
        counts, open_, stale = score(module)
        total = sum(counts.values())
        decided = total - counts["equivalent"] - counts["not checked"]
        share = f"{100 * counts['killed'] / decided:.1f} %" if decided else "-"
        print(f"| `{module}` | {total} | " + " | ".join(str(counts[s]) for s in STATUSES) + f" | {share} |")
        problems += [f"{name}: {status}" for name, status in open_]
        problems += [f"{name}: listed as equivalent but not a survivor" for name in stale]
    if problems:
        print("\nnot killed and not listed as equivalent:")
        print("\n".join(f"    {p}" for p in problems))
    return 1 if problems else 0


USAGE = "\n".join(__doc__.strip().splitlines()[2:7])


def environment(module: str) -> dict[str, str]:
    """The environment of a child process for ``module``: one BLAS thread, the JIT off for kernels."""
    env = {**os.environ, "CI": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    if compiled(module):
        env["NUMBA_DISABLE_JIT"] = "1"
    return env


def main(argv: list[str]) -> int:
    if len(argv) >= 2 and argv[0] == "--child":
        child(argv[1], argv[2], *argv[3:])
        return 0
    command, modules = (argv[0], argv[1:]) if argv else ("results", [])
    if command in ("show", "why") and modules and modules[0] in MODULES:
        return subprocess.call([sys.executable, __file__, "--child", command, *modules], env=environment(modules[0]),
                               cwd=ROOT)
    unknown = [m for m in modules if m not in MODULES]
    if command not in ("run", "sample", "results") or unknown:
        print(USAGE, file=sys.stderr)
        if unknown:
            print(f"unknown module {', '.join(unknown)}; the modules: {', '.join(MODULES)}", file=sys.stderr)
        return 2
    modules = modules or list(MODULES)
    if command == "results":
        return results(modules)
    for module in modules:
        print(f"== {module}: {' '.join(MODULES[module])}", flush=True)
        code = subprocess.call([sys.executable, __file__, "--child", command, module], env=environment(module),
                               cwd=ROOT)
        if code:
            print(f"mutmut stopped with exit status {code} on {module}", file=sys.stderr)
            return code
    return results(modules)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
