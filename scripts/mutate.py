#!/usr/bin/env python3
"""Mutation testing for beeloop: are the tests able to see a realistic bug?

Each mutant in tests/mutation/mutants.toml names a file, an exact snippet in it
and the snippet's replacement: a one-line bug a developer could make. For each
one the harness writes the bug into a private copy of the tree, rebuilds the
mutant's targets there, runs its tests, and puts the file back. A mutant whose
tests fail is killed; one whose tests pass survived: the tests cannot tell the
bug from the code. The checkout is never touched.

    scripts/mutate.py [--quick] [AREA_OR_ID ...]

The copy lives in build/mutate/tree and is built there with the `mutate`
preset (build/mutate/tree/build/mutate), so a second run rebuilds only what
changed. Results go to build/mutate/results.json (written atomically); a table
and the score are printed. docs/testing.md says what the score means and
explains every survivor the list marks as equivalent.

Exit status: 0 when every mutant run is killed or is a documented equivalent,
and the score reaches --min-score; 1 when a mutant survives that the list does
not explain, or a listed equivalent is killed; 2 for a bad list (a stale or
ambiguous snippet, a regex that selects no test, a mutant that does not
build), an unknown area or id, or a baseline that fails without any mutant.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DEFAULT_LIST = REPO / "tests" / "mutation" / "mutants.toml"
DEFAULT_WORK = REPO / "build" / "mutate"
PRESET = "mutate"
REQUIRED_KEYS = ("id", "area", "file", "find", "replace", "targets", "tests")
OPTIONAL_KEYS = ("quick", "equivalent", "note")


class ListError(Exception):
    """The mutant list itself is wrong (exit 2)."""


@dataclass
class Mutant:
    id: str
    area: str
    file: str
    find: str
    replace: str
    targets: list[str]
    tests: str
    quick: bool = False
    equivalent: str = ""
    note: str = ""
    # Filled in by the run.
    status: str = "not run"
    detail: str = ""
    seconds: float = 0.0
    failed_tests: list[str] = field(default_factory=list)


def load_mutants(path: Path) -> list[Mutant]:
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as e:
        raise ListError(f"{path}: cannot read the mutant list: {e.strerror}") from e
    except tomllib.TOMLDecodeError as e:
        raise ListError(f"{path}: {e}") from e
    entries = data.get("mutant")
    if not isinstance(entries, list) or not entries:
        raise ListError(f"{path}: expected [[mutant]] tables, found none")
    unknown_top = sorted(set(data) - {"mutant"})
    if unknown_top:
        raise ListError(f"{path}: unknown top-level key(s) {unknown_top}; expected only [[mutant]]")
    mutants, seen = [], set()
    for index, entry in enumerate(entries, start=1):
        where = f"{path}: mutant {index}"
        missing = [k for k in REQUIRED_KEYS if k not in entry]
        if missing:
            raise ListError(f"{where}: missing key(s) {missing}")
        extra = sorted(set(entry) - set(REQUIRED_KEYS) - set(OPTIONAL_KEYS))
        if extra:
            raise ListError(f"{where} ({entry['id']}): unknown key(s) {extra}; "
                            f"expected {list(REQUIRED_KEYS + OPTIONAL_KEYS)}")
        if entry["id"] in seen:
            raise ListError(f"{where}: id '{entry['id']}' is used twice")
        seen.add(entry["id"])
        if not isinstance(entry["targets"], list) or not entry["targets"]:
            raise ListError(f"{where} ({entry['id']}): 'targets' must be a non-empty list")
        if entry["find"] == entry["replace"]:
            raise ListError(f"{where} ({entry['id']}): 'replace' equals 'find'")
        try:
            re.compile(entry["tests"])
        except re.error as e:
            raise ListError(f"{where} ({entry['id']}): 'tests' is not a regular expression: {e}") from e
        mutants.append(Mutant(**{k: entry[k] for k in entry}))
    return mutants


def select(mutants: list[Mutant], names: list[str], quick: bool) -> list[Mutant]:
    if quick:
        mutants = [m for m in mutants if m.quick]
    if not names:
        return mutants
    areas = {m.area for m in mutants}
    ids = {m.id for m in mutants}
    unknown = [n for n in names if n not in areas and n not in ids]
    if unknown:
        raise ListError(f"unknown area or mutant id {unknown}; areas are {sorted(areas)}")
    return [m for m in mutants if m.area in names or m.id in names]


def tracked_files() -> list[str]:
    out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                         cwd=REPO, check=True, capture_output=True).stdout
    return [p for p in out.decode().split("\0") if p]


def sync_tree(tree: Path) -> None:
    """Makes tree/ hold the checkout's files as they are now (committed or not).

    A file is rewritten only when its bytes differ, so the copy's build stays
    incremental; rewriting gives it a new mtime, so a file a mutant left behind
    (a harness that was killed) is rebuilt from the real text."""
    wanted = set()
    for rel in tracked_files():
        src = REPO / rel
        if not src.exists() and not src.is_symlink():
            continue  # deleted in the working tree, not yet in the index
        wanted.add(rel)
        dst = tree / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_symlink():
            target = os.readlink(src)
            if not dst.is_symlink() or os.readlink(dst) != target:
                if dst.exists() or dst.is_symlink():
                    dst.unlink()
                os.symlink(target, dst)
            continue
        if dst.is_file() and not dst.is_symlink() and dst.read_bytes() == src.read_bytes():
            continue
        if dst.is_symlink():
            dst.unlink()
        shutil.copyfile(src, dst)
        shutil.copymode(src, dst)
    # Files the checkout no longer has (the copy's own build folder stays).
    for path in sorted(tree.rglob("*"), reverse=True):
        rel = path.relative_to(tree).as_posix()
        if rel == "build" or rel.startswith("build/"):
            continue
        if path.is_dir() and not path.is_symlink():
            if not any(path.iterdir()):
                path.rmdir()
        elif rel not in wanted:
            path.unlink()


def run_logged(cmd: list[str], cwd: Path, log: Path, timeout: float | None = None) -> tuple[int, str]:
    """Runs cmd in its own process group, its output into log; (status, output).

    Status is -1 when the timeout ends it (the whole group is killed, so a
    mutant that makes a test loop forever costs its timeout, not the run)."""
    with open(log, "w") as out:
        proc = subprocess.Popen(cmd, cwd=cwd, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)
        try:
            status = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            status = -1
        except BaseException:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            raise
    return status, log.read_text(errors="replace")


FAILED_LINE = re.compile(r"^\s*\d+ - (\S+) \((?!Skipped\)|Disabled\))[^)]*\)", re.M)
TIME_LINE = re.compile(r"Test\s+#\d+: (\S+) \.+\s*(?:\*+)?\s*(\w[\w ]*?)\s+([\d.]+) sec")


def failed_tests(output: str) -> list[str]:
    return [m.group(1) for m in FAILED_LINE.finditer(output)]


def write_atomically(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def table(mutants: list[Mutant]) -> str:
    width = max(len(m.id) for m in mutants)
    lines = [f"{'mutant':<{width}}  {'area':<10}  {'result':<11}  {'s':>5}  detail"]
    for m in mutants:
        lines.append(f"{m.id:<{width}}  {m.area:<10}  {m.status:<11}  {m.seconds:5.0f}  {m.detail}")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("names", nargs="*", metavar="AREA_OR_ID",
                        help="run only these areas or mutant ids (default: all)")
    parser.add_argument("--quick", action="store_true",
                        help="only the mutants marked quick = true (the CI subset)")
    parser.add_argument("--list", type=Path, default=DEFAULT_LIST, help="the mutant list (TOML)")
    parser.add_argument("--work", type=Path, default=DEFAULT_WORK,
                        help="folder for the tree copy, its build and the results (default build/mutate)")
    parser.add_argument("--jobs", type=int, default=int(os.environ.get("BEELOOP_JOBS", os.cpu_count() or 2)))
    parser.add_argument("--min-score", type=float, default=90.0,
                        help="percentage of mutants that must be killed (default 90)")
    parser.add_argument("--dry-run", action="store_true",
                        help="check the list against the tree (stale snippets, regexes) and stop")
    args = parser.parse_args()

    try:
        mutants = select(load_mutants(args.list), args.names, args.quick)
    except ListError as e:
        print(f"mutate: {e}", file=sys.stderr)
        return 2
    if not mutants:
        print("mutate: no mutant selected", file=sys.stderr)
        return 2

    work = args.work.resolve()
    if work == REPO or REPO.is_relative_to(work):
        print(f"mutate: --work {work} would hold the checkout; name a folder inside build/", file=sys.stderr)
        return 2
    tree, logs = work / "tree", work / "logs"
    build = tree / "build" / PRESET
    for d in (tree, logs):
        d.mkdir(parents=True, exist_ok=True)
    lock = open(work / "lock", "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        print(f"mutate: another mutation run holds {work}/lock", file=sys.stderr)
        return 2

    started = time.monotonic()
    print(f"== copying the tree to {tree.relative_to(REPO) if tree.is_relative_to(REPO) else tree}", flush=True)
    sync_tree(tree)

    # Stale snippets first: they need no build.
    problems = []
    for m in mutants:
        path = tree / m.file
        if not path.is_file():
            m.status, m.detail = "stale", f"{m.file} does not exist"
        else:
            count = path.read_text().count(m.find)
            if count == 0:
                m.status, m.detail = "stale", "the snippet is no longer in the file"
            elif count > 1:
                m.status, m.detail = "ambiguous", f"the snippet occurs {count} times"
        if m.status in ("stale", "ambiguous"):
            problems.append(m)
    if problems:
        for m in problems:
            print(f"mutate: {args.list.name}: {m.id} ({m.file}): {m.status}: {m.detail}", file=sys.stderr)
        print("mutate: update the list to the code as it is now (docs/testing.md)", file=sys.stderr)
        return 2
    if args.dry_run:
        print(f"== {len(mutants)} mutant(s): every snippet is in its file once")
        return 0

    if not (build / "build.ninja").exists():
        print("== configuring the copy (preset mutate)", flush=True)
        status, out = run_logged(["cmake", "--preset", PRESET], tree, logs / "configure.log")
        if status != 0:
            print(out[-4000:], file=sys.stderr)
            print(f"mutate: configuring the copy failed ({logs / 'configure.log'})", file=sys.stderr)
            return 2

    targets = sorted({t for m in mutants for t in m.targets})
    print(f"== baseline build: {len(targets)} target(s)", flush=True)
    status, out = run_logged(["cmake", "--build", str(build), "-j", str(args.jobs), "--target", *targets],
                             tree, logs / "baseline-build.log")
    if status != 0:
        print(out[-4000:], file=sys.stderr)
        print(f"mutate: the unmutated copy does not build ({logs / 'baseline-build.log'})", file=sys.stderr)
        return 2

    # Tests are chosen here, with Python's regular expressions, and handed to
    # ctest by number (-I): CMake's own regular expressions allow only nine
    # groups, too few for the union of the list's expressions.
    status, out = run_logged(["ctest", "--test-dir", str(build), "-N"], tree, logs / "list.log")
    numbered = [(int(n), name) for n, name in re.findall(r"^\s*Test\s+#(\d+): (\S+)$", out, re.M)]
    selected = {}
    for m in mutants:
        selected[m.id] = [n for n, name in numbered if re.search(m.tests, name)]
        if not selected[m.id]:
            print(f"mutate: {m.id}: tests '{m.tests}' select no test of the copy's build", file=sys.stderr)
            return 2

    def by_number(numbers) -> list[str]:
        return ["-I", "0,0,0," + ",".join(str(n) for n in sorted(set(numbers)))]

    union = [n for m in mutants for n in selected[m.id]]
    print(f"== baseline tests: {len(set(union))} (the unmutated copy must pass them)", flush=True)
    t0 = time.monotonic()
    status, out = run_logged(["ctest", "--preset", PRESET, *by_number(union)], tree,
                             logs / "baseline-tests.log")
    baseline_seconds = time.monotonic() - t0
    ran = len(TIME_LINE.findall(out))
    if status == 0 and ran != len(set(union)):
        print(f"mutate: the baseline ran {ran} of {len(set(union))} tests ({logs / 'baseline-tests.log'})",
              file=sys.stderr)
        return 2
    if status != 0:
        print(out[-4000:], file=sys.stderr)
        print(f"mutate: the unmutated copy fails {failed_tests(out)}: fix that before judging mutants",
              file=sys.stderr)
        return 2
    per_test = {m.group(1): float(m.group(3)) for m in TIME_LINE.finditer(out)}

    def save_results(partial, score=None):
        results = {
            "list": str(args.list.relative_to(REPO) if args.list.resolve().is_relative_to(REPO)
                        else args.list),
            "quick": args.quick,
            "complete": not partial,
            "score_percent": None if score is None else round(score, 2),
            "mutants": [{"id": m.id, "area": m.area, "file": m.file, "status": m.status,
                         "detail": m.detail, "failed_tests": m.failed_tests,
                         "seconds": round(m.seconds, 1), "equivalent": m.equivalent}
                        for m in mutants],
        }
        write_atomically(work / "results.json", json.dumps(results, indent=2) + "\n")

    # SIGTERM (a CI timeout) unwinds like Ctrl-C: the mutant's file is put back.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    for index, m in enumerate(mutants, start=1):
        path = tree / m.file
        original = path.read_bytes()
        print(f"[{index}/{len(mutants)}] {m.id} ({m.file}) ...", end=" ", flush=True)
        t0 = time.monotonic()
        built = False
        try:
            path.write_bytes(original.replace(m.find.encode(), m.replace.encode(), 1))
            status, out = run_logged(["cmake", "--build", str(build), "-j", str(args.jobs), "--target",
                                      *m.targets], tree, logs / f"{m.id}.build.log")
            if status != 0:
                m.status, m.detail = "build error", f"see {logs.name}/{m.id}.build.log"
            else:
                built = True
                expected = sum(s for n, s in per_test.items() if re.search(m.tests, n))
                limit = 60 + 5 * expected  # a mutant that hangs a test is killed, at this cost
                status, out = run_logged(["ctest", "--preset", PRESET, *by_number(selected[m.id]), "-j",
                                          str(args.jobs)], tree, logs / f"{m.id}.test.log", timeout=limit)
                if status == -1:
                    m.status, m.detail = "killed", f"its tests ran past {limit:.0f} s"
                elif status != 0:
                    m.failed_tests = failed_tests(out)
                    shown = ", ".join(m.failed_tests[:3]) + (" ..." if len(m.failed_tests) > 3 else "")
                    m.status, m.detail = "killed", f"by {shown or 'ctest (see its log)'}"
                elif len(TIME_LINE.findall(out)) != len(selected[m.id]):
                    m.status, m.detail = "build error", f"ctest ran too few tests (see {logs.name}/{m.id}.test.log)"
                else:
                    m.status = "survived"
                    m.detail = f"equivalent: {m.equivalent}" if m.equivalent else "no test failed"
        finally:
            path.write_bytes(original)
        if built:
            # Rebuilt from the real text at once, so that no later mutant's
            # tests load a binary that still holds this one's bug.
            status, _ = run_logged(["cmake", "--build", str(build), "-j", str(args.jobs), "--target",
                                    *m.targets], tree, logs / f"{m.id}.restore.log")
            if status != 0:
                print(f"\nmutate: the copy does not build after {m.id} was put back "
                      f"({logs / (m.id + '.restore.log')})", file=sys.stderr)
                return 2
        m.seconds = time.monotonic() - t0
        print(f"{m.status} {m.detail} ({m.seconds:.0f} s)", flush=True)
        save_results(partial=True)

    judged = [m for m in mutants if m.status in ("killed", "survived")]
    killed = [m for m in judged if m.status == "killed"]
    survivors = [m for m in judged if m.status == "survived" and not m.equivalent]
    equivalents = [m for m in judged if m.status == "survived" and m.equivalent]
    killed_equivalents = [m for m in killed if m.equivalent]
    build_errors = [m for m in mutants if m.status == "build error"]
    score = 100.0 * len(killed) / len(judged) if judged else 0.0

    print()
    print(table(mutants))
    print()
    print(f"score: {len(killed)} of {len(judged)} killed ({score:.1f} %); "
          f"{len(equivalents)} equivalent, {len(survivors)} unexplained survivor(s), "
          f"{len(build_errors)} build error(s); baseline tests {baseline_seconds:.0f} s, "
          f"total {time.monotonic() - started:.0f} s")
    save_results(partial=False, score=score)

    if build_errors:
        print(f"mutate: {[m.id for m in build_errors]} do not build: fix the list", file=sys.stderr)
        return 2
    ok = True
    if survivors:
        print(f"mutate: survived with no test failing and no reason in the list: {[m.id for m in survivors]}",
              file=sys.stderr)
        ok = False
    if killed_equivalents:
        print(f"mutate: listed as equivalent but killed: {[m.id for m in killed_equivalents]}; "
              "drop their 'equivalent' (and the entry in docs/testing.md)", file=sys.stderr)
        ok = False
    if score < args.min_score:
        print(f"mutate: score {score:.1f} % is below {args.min_score:g} %", file=sys.stderr)
        ok = False
    return 0 if ok else 1


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        print("\nmutate: interrupted; the copy's files are restored on the next run", file=sys.stderr)
        sys.exit(130)
