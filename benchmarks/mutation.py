"""Mutation testing one module at a time, each against the tests that exercise it.

    python benchmarks/mutation.py run [MODULE ...]      # mutmut on each module (default: MODULES, in order)
    python benchmarks/mutation.py results [MODULE ...]  # per module: killed / survived / equivalent / timeout
    python benchmarks/mutation.py show MODULE [MUTANT ...]  # the diffs of these mutants (default: those not killed)

mutmut 3.10 reads a single configuration (``[tool.mutmut]`` in pyproject.toml),
whose test selection would be the whole fast tier for every module: a mutant
that survives then costs every test that reaches its function, minutes each.
Here each module gets its own selection (:data:`MODULES`) and its own mutants
directory ``mutants/<module>/``, so that results are cached per module and a
change of one selection does not invalidate the others.  Everything else
(timeouts, pytest arguments, copied files) comes from ``[tool.mutmut]``.  Each
module runs in a child process with one mutmut worker and single-threaded BLAS,
which leaves the other core of a 2-core machine free.

Tests that start the command line in a subprocess (``tests/pipeline/test_cli.py``,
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
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: module: the test files whose tests exercise it (the rest of the fast tier adds minutes per survivor)
MODULES = {
    "pipeline/compare.py": ["tests/pipeline/test_compare_report.py", "tests/pipeline/test_compare_columns.py",
                            "tests/pipeline/test_tables.py"],
    "pipeline/tables.py": ["tests/pipeline/test_growing_table.py", "tests/pipeline/test_tables.py",
                           "tests/pipeline/test_output_order.py", "tests/pipeline/test_app.py"],
    "pipeline/summary.py": ["tests/pipeline/test_summary.py"],
    "stemsolver/stem.py": ["tests/solver/test_stem.py", "tests/solver/test_stem_invariants.py",
                           "tests/solver/test_free_growth.py"],
    "stemsolver/outcomes.py": ["tests/solver/test_outcome_definitions.py", "tests/solver/test_outcomes.py",
                               "tests/solver/test_section7.py"],
    "stemsolver/schemes.py": ["tests/schemes/test_scheme_quadrature.py", "tests/schemes/test_scheme_order.py",
                              "tests/solver/test_free_growth.py", "tests/solver/test_stem_invariants.py",
                              "tests/spatial/test_regular_3d.py"],
    "stemsolver/forces.py": ["tests/solver/test_growth_field.py", "tests/solver/test_clinging_law.py",
                             "tests/solver/test_effects.py", "tests/solver/test_free_growth.py",
                             "tests/spatial/test_regular_3d.py"],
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
_TIE = "counts a midpoint at exactly delta0 as a psi evaluation; there eta' = 0, so Psi is unchanged"

#: mutant: why it cannot or need not be killed (equivalent: no result changes; harmless: only a
#: detail no caller relies on)
EQUIVALENT: dict[str, str] = {
    # pipeline/compare.py
    "pipeline.compare.xǁComparisonǁreport__mutmut_14": _TO_STRING,
    "pipeline.compare.xǁComparisonǁreport__mutmut_16": _TO_STRING,
    "pipeline.compare.xǁComparisonǁreport__mutmut_18": _TO_STRING,
    "pipeline.compare.xǁComparisonǁreport__mutmut_31": _TO_STRING,
    "pipeline.compare.xǁComparisonǁreport__mutmut_34": _TO_STRING,
    "pipeline.compare.xǁComparisonǁreport__mutmut_37": _TO_STRING,
    "pipeline.compare.xǁComparisonǁreport__mutmut_30": _CASE,
    "pipeline.compare.xǁComparisonǁreport__mutmut_33": _CASE,
    "pipeline.compare.xǁComparisonǁreport__mutmut_36": _CASE,
    "pipeline.compare.xǁComparisonǁreport__mutmut_39": _CASE,
    "pipeline.compare.xǁComparisonǁreport__mutmut_40": "harmless: the drift table printed to 11 decimals instead of 10",
    "pipeline.compare.x_keyed__mutmut_12": "harmless: the message names 9 of the present columns instead of 8",
    "pipeline.compare.x_keyed__mutmut_17": "a boolean key is labelled 1.0 / 0.0 instead of True / False, in both tables alike",
    "pipeline.compare.x_keyed__mutmut_20": "with no numeric key the NaN check selects no column and finds no row either way",
    "pipeline.compare.x_keyed__mutmut_48": "harmless: numeric key labels stay floats; the same rows match, listed in numeric order",
    "pipeline.compare.x_keyed__mutmut_49": _FLOAT64,
    "pipeline.compare.x_column_drift__mutmut_6": _FLOAT64,
    "pipeline.compare.x_column_drift__mutmut_7": _FLOAT64,
    "pipeline.compare.x_column_drift__mutmut_67": "the frame of two label Series takes their index, ref.index[bad]",
    "pipeline.compare.x_column_drift__mutmut_69": "the frame of two label Series takes their index, ref.index[bad]",
    "pipeline.compare.x_main__mutmut_10": _PATH,
    "pipeline.compare.x_main__mutmut_13": _PATH,
    "pipeline.compare.x_main__mutmut_20": _PATH,
    "pipeline.compare.x_main__mutmut_23": _PATH,
    "pipeline.compare.x_main__mutmut_17": "harmless: " + _HELP,
    "pipeline.compare.x_main__mutmut_27": "harmless: " + _HELP,
    "pipeline.compare.x_main__mutmut_39": "harmless: " + _HELP,
    # pipeline/tables.py
    "pipeline.tables.x_write_table__mutmut_14": _INDEX_NONE,
    "pipeline.tables.xǁGrowingTableǁflush__mutmut_18": _INDEX_NONE,
    "pipeline.tables.x_write_json__mutmut_12": _NO_NAN_LEFT,
    "pipeline.tables.x_write_json__mutmut_16": _NO_NAN_LEFT,
    "pipeline.tables.x_write_json__mutmut_19": _NO_NAN_LEFT,
    "pipeline.tables.xǁGrowingTableǁ__init____mutmut_9": "harmless: the temporary Parquet file is named .PARQUET until renamed",
    "pipeline.tables.xǁGrowingTableǁ__init____mutmut_13": "None is as false as False (finished is only tested for truth)",
    "pipeline.tables.xǁGrowingTableǁflush__mutmut_28": "a chunk's index is a fresh RangeIndex, which preserve_index=None keeps "
                                                       "only as metadata: the rows read back the same",
    "pipeline.tables.xǁGrowingTableǁflush__mutmut_31": "a chunk's index is a fresh RangeIndex, which preserve_index=None keeps "
                                                       "only as metadata: the rows read back the same",
    "pipeline.tables.xǁGrowingTableǁread__mutmut_16": "harmless: the dtype of a table without rows; no value is ever read from it",
    "pipeline.tables.xǁGrowingTableǁread__mutmut_18": "harmless: the dtype of a table without rows; no value is ever read from it",
    # pipeline/summary.py
    "pipeline.summary.x_extremes__mutmut_9": _NAN,
    # stemsolver/stem.py
    "stemsolver.stem.xǁStemǁ__init____mutmut_3": _DTYPE,
    "stemsolver.stem.xǁStemǁ__init____mutmut_5": _DTYPE,
    "stemsolver.stem.xǁStemǁ__init____mutmut_16": _DTYPE,
    "stemsolver.stem.xǁStemǁ__init____mutmut_18": _DTYPE,
    "stemsolver.stem.xǁStemǁgrow__mutmut_8": "with no new segment the tangents are concatenated with an empty block",
    # stemsolver/outcomes.py
    **{f"stemsolver.outcomes.x_center__mutmut_{n}": _DTYPE for n in (2, 4, 9, 11, 13, 15)},
    **{f"stemsolver.outcomes.x_winding_axis__mutmut_{n}": _DTYPE for n in (3, 5, 7, 9, 11, 13)},
    **{f"stemsolver.outcomes.x_outcome_measures__mutmut_{n}": _DTYPE for n in (3, 5, 109, 111)},
    "stemsolver.outcomes.x_signed_angles__mutmut_26": _DTYPE,
    "stemsolver.outcomes.x_signed_angles__mutmut_28": _DTYPE,
    "stemsolver.outcomes.x_outcome_measures__mutmut_41": _NAN,
    "stemsolver.outcomes.x_outcome_measures__mutmut_46": _NAN,
    "stemsolver.outcomes.x_pass_turn__mutmut_12": _NAN,
    **{f"stemsolver.outcomes.x_signed_angles__mutmut_{n}": "u and v are always (n, d) arrays: axis +1 is axis -1"
       for n in (1, 21, 55)},
    **{f"stemsolver.outcomes.x_signed_angles__mutmut_{n}": "one vector projected suffices: the other's component "
       "along the axis drops out of both (u x v) . a and u . v" for n in (31, 37)},
    "stemsolver.outcomes.x_unwrapped_tip_angle__mutmut_9": "a second row of zeros: only the angle of the first row "
                                                           "is read ([0])",
    "stemsolver.outcomes.x_unwrapped_tip_angle__mutmut_13": "the angle from (2, 0) is the angle from (1, 0)",
    "stemsolver.outcomes.x_unwrapped_tip_angle__mutmut_21": "the angle to a second segment is computed but never read ([0])",
    "stemsolver.outcomes.x_pass_side__mutmut_9": "from a node exactly at the height the interpolation from the next "
                                                 "node above lands on it (w = 0)",
    "stemsolver.outcomes.x_pass_side__mutmut_44": "harmless: a crossing exactly at x = c_x, which the definition "
                                                  "(x < c_x left, x > c_x right) leaves open",
    "stemsolver.outcomes.x_pass_turn__mutmut_23": "a slice that ends past the last node ends at the last node",
    # stemsolver/forces.py
    "stemsolver.forces.xǁGrowthFieldǁweighted__mutmut_11": "bracket is all zeros just before: += is =",
    "stemsolver.forces.xǁGrowthFieldǁweighted__mutmut_34": "harmless: " + _TIE,
}

STATUSES = ("killed", "survived", "equivalent", "timeout", "no tests", "other")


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
    from mutmut.__main__ import cli

    if command == "run":
        cli(["run", "--max-children", "1"], standalone_mode=False)
        return
    from mutmut.mutation.diff_apply import get_diff_for_mutant

    found = statuses(module)
    for name in names or [n for n, status in found.items() if status not in ("killed", "timeout")]:
        reason = EQUIVALENT.get(name)
        print(f"# {name}: {found[name]}" + (f" (equivalent: {reason})" if reason else ""))
        print(get_diff_for_mutant(name, path=module))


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
    print("| module | mutants | killed | survived | equivalent or harmless | timeout | no tests | other | killed of the rest |")
    print("|---|---|---|---|---|---|---|---|---|")
    problems = []
    for module in modules:
        counts, open_, stale = score(module)
        total = sum(counts.values())
        decided = total - counts["equivalent"]
        share = f"{100 * counts['killed'] / decided:.1f} %" if decided else "-"
        print(f"| `{module}` | {total} | " + " | ".join(str(counts[s]) for s in STATUSES) + f" | {share} |")
        problems += [f"{name}: {status}" for name, status in open_]
        problems += [f"{name}: listed as equivalent but not a survivor" for name in stale]
    if problems:
        print("\nnot killed and not listed as equivalent:")
        print("\n".join(f"    {p}" for p in problems))
    return 1 if problems else 0


USAGE = "\n".join(__doc__.strip().splitlines()[2:5])


def main(argv: list[str]) -> int:
    if len(argv) >= 2 and argv[0] == "--child":
        child(argv[1], argv[2], *argv[3:])
        return 0
    command, modules = (argv[0], argv[1:]) if argv else ("results", [])
    if command == "show" and modules and modules[0] in MODULES:
        return subprocess.call([sys.executable, __file__, "--child", "show", *modules], cwd=ROOT)
    unknown = [m for m in modules if m not in MODULES]
    if command not in ("run", "results") or unknown:
        print(USAGE, file=sys.stderr)
        if unknown:
            print(f"unknown module {', '.join(unknown)}; the modules: {', '.join(MODULES)}", file=sys.stderr)
        return 2
    modules = modules or list(MODULES)
    if command == "results":
        return results(modules)
    env = {**os.environ, "CI": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    for module in modules:
        print(f"== {module}: {' '.join(MODULES[module])}", flush=True)
        code = subprocess.call([sys.executable, __file__, "--child", "run", module], env=env, cwd=ROOT)
        if code:
            print(f"mutmut stopped with exit status {code} on {module}", file=sys.stderr)
            return code
    return results(modules)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
