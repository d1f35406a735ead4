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
    "stemsolver/outcomes.py": ["tests/solver/test_outcomes.py", "tests/solver/test_section7.py"],
    "stemsolver/schemes.py": ["tests/schemes/test_scheme_order.py", "tests/solver/test_free_growth.py",
                              "tests/solver/test_stem_invariants.py", "tests/spatial/test_regular_3d.py"],
    "stemsolver/forces.py": ["tests/solver/test_clinging_law.py", "tests/solver/test_effects.py",
                             "tests/solver/test_free_growth.py", "tests/spatial/test_regular_3d.py"],
}

#: mutant: why no test can kill it (the change does not alter any result)
EQUIVALENT: dict[str, str] = {}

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
    print("| module | mutants | killed | survived | equivalent | timeout | no tests | other | killed of non-equivalent |")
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
