"""Long robustness run: the fuzz, edge-case and fault tests with many more inputs.

    python docs/dev/robustness_run.py                # scale 10 (CI runs scale 1)
    python docs/dev/robustness_run.py --scale 50 --seed 7

Runs ``tests/test_fuzz.py``, ``tests/test_robustness.py``, ``tests/test_faults.py``,
``tests/test_file_guards.py`` and ``tests/test_solver_guards.py`` with
``FOLDOPT_ROBUSTNESS_SCALE`` set (hypothesis ``max_examples``, the number of kills and
of randomly damaged result files are multiplied by it, hypothesis is not
derandomized; the path hazards, damaged-file classes and solver guards are run
as listed; randomly damaged sweep summaries and ``/curve`` groups, exports failing
mid-write and commands sent Ctrl-C at a random moment are multiplied too),
collects the counts they log, and prints the figures for ``docs/dev/robustness.md``:
inputs tried, faults injected, crashes, results lost.
A crash is a test failure other than the expected (xfail) known bugs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FILES = ("tests/test_fuzz.py", "tests/test_robustness.py", "tests/test_faults.py",
         "tests/test_file_guards.py", "tests/test_solver_guards.py")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=int, default=10, help="multiplier of CI counts")
    parser.add_argument("--seed", type=int, default=int(time.time()) % 100_000)
    args = parser.parse_args()

    log = Path(tempfile.mkdtemp(prefix="foldopt-robustness-")) / "log.jsonl"
    env = dict(os.environ, FOLDOPT_ROBUSTNESS_SCALE=str(args.scale),
               FOLDOPT_ROBUSTNESS_LOG=str(log), FOLDOPT_ROBUSTNESS_SEED=str(args.seed))
    start = time.perf_counter()
    runs = {}
    for name in FILES:  # one pytest per file; the fault tests want a quiet machine
        junit = log.with_name(Path(name).stem + ".xml")
        done = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
             f"--hypothesis-seed={args.seed}", f"--junitxml={junit}", name],
            cwd=ROOT, env=env, capture_output=True, text=True)
        tail = done.stdout.strip().splitlines()[-1:] or ["(no output)"]
        runs[name] = (done.returncode, tail[0])
        print(f"{name}: exit {done.returncode}: {tail[0]}", flush=True)
        if done.returncode != 0:
            print(done.stdout[-4000:])
    seconds = time.perf_counter() - start

    totals: Counter = Counter()
    edges = []
    for line in log.read_text(encoding="utf-8").splitlines() if log.exists() else []:
        record = json.loads(line)
        module = record.pop("module")
        if module == "edge":
            edges.append(record)
        else:
            totals.update({k: v for k, v in record.items() if isinstance(v, int)})
    kinds = ("yaml_documents", "key_value_trees", "expression_token_strings",
             "expression_syntax_trees", "set_overrides", "sweep_grids", "sweep_sections")
    inputs = sum(totals[k] for k in kinds) + len(edges)
    crashes = sum(code != 0 for code, _ in runs.values())
    print()
    print(f"scale {args.scale}, seed {args.seed}, {seconds:.0f} s")
    print("| figure | count |")
    print("|---|---:|")
    for key in kinds:
        print(f"| inputs: {key.replace('_', ' ')} | {totals[key]} |")
    print(f"| inputs: numerical edge cases | {len(edges)} |")
    print(f"| **inputs tried** | **{inputs}** |")
    for key in sorted(k for k in totals if k.startswith("killed_")):
        print(f"| faults: {key.replace('_', ' ')} | {totals[key]} |")
    print(f"| faults: damaged / flipped-byte result files | {totals['flipped_byte_files']} |")
    print(f"| faults: result files with one random wrong-kind value | "
          f"{totals['damaged_result_files']} |")
    print(f"| faults: `sweep.h5` files with one random wrong-kind value | "
          f"{totals['damaged_sweep_files']} |")
    print(f"| faults: `/curve` groups with one random wrong-kind value | "
          f"{totals['damaged_curve_files']} |")
    injected = sum(totals[k] for k in ("faults_injected", "damaged_result_files",
                                       "damaged_sweep_files", "damaged_curve_files",
                                       "exports_failed_at_random", "interrupted_commands"))
    print(f"| **faults injected** | **{injected}** |")
    print(f"| solve runs checked after a kill | {totals['solve_runs_checked']} |")
    print(f"| sweep runs checked after kills | {totals['sweep_runs_checked']} |")
    print(f"| hostile sweep folders checked | {totals['sweep_folders_checked']} |")
    print(f"| temporary files left by SIGINT/SIGTERM | {totals['temporaries_left']} |")
    print(f"| flipped-byte files read back with other numbers | "
          f"{totals['flipped_bytes_undetected']} |")
    print(f"| flipped-byte files on which HDF5 hung | {totals['flipped_bytes_hangs']} |")
    print(f"| flipped-byte files on which HDF5 crashed (SIGSEGV) | "
          f"{totals['flipped_bytes_hdf5_crashes']} |")
    print(f"| wrong-kind files refused / read (every number finite) | "
          f"{totals['damaged_refused']} / {totals['damaged_read']} |")
    print(f"| wrong-kind files also checked through `info --json` | "
          f"{totals['damaged_cli_checked']} |")
    print(f"| wrong-kind `sweep.h5` files refused / read (no infinite number) | "
          f"{totals['damaged_sweep_refused']} / {totals['damaged_sweep_read']} |")
    print(f"| wrong-kind `/curve` groups refused / read (every number finite) | "
          f"{totals['damaged_curve_refused']} / {totals['damaged_curve_read']} |")
    print(f"| exports failed mid-write at random (nothing left, old files kept) | "
          f"{totals['exports_failed_at_random']} |")
    print(f"| commands sent Ctrl-C at a random moment: interrupted / already done | "
          f"{totals['interrupted_commands']} / {totals['interrupts_after_the_end']} |")
    print(f"| **crashes** (failing test files) | **{crashes}** |")
    print(f"| **results lost** | **{totals['results_lost']}** |")
    print(f"| **files of the user lost or changed** | **{totals['user_files_lost']}** |")
    print()
    print("| case | outcome | energy / message | s |")
    print("|---|---|---|---:|")
    for e in edges:
        detail = e["detail"].replace("|", "\\|")
        print(f"| {e['case']} | {e['outcome']} | {detail} | {e['seconds']} |")
    return 1 if crashes or totals["results_lost"] or totals["user_files_lost"] else 0


if __name__ == "__main__":
    sys.exit(main())
