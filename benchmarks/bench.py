"""Benchmarks of cobotplan: every speed figure the project promises, in one run (not run by the tests).

    python benchmarks/bench.py                 # everything, about five minutes
    python benchmarks/bench.py --only startup  # one section (startup, rows, commands, blas, laws, planar, speeds)
    python benchmarks/bench.py --runs 21       # more pairs per whole-process figure

Whole-process figures run the command as a user does (a fresh Python process, its imports
included) in pairs against a yardstick: A, B, A, B, ... and the ratio A/B taken pair by pair,
so that a machine whose speed drifts (a shared one) moves both alike. Start-up is paired with
three yardsticks: a process that only imports the dependencies, one that imports every module
the command loads but none of cobotplan, and benchmarks/floor.py, the frameworks doing all of
`plan` but the planning (with a do-nothing typer command for scale). Each figure is the
median over the runs; CPU is user + system time of the finished child, peak its largest
resident set. In-process figures are medians of repeated calls after one warm-up. Nothing
here is asserted: the README quotes what it prints, with the machine it ran on.

The BLAS threads are set as the CLI sets them (OPENBLAS_NUM_THREADS, OMP_NUM_THREADS and
MKL_NUM_THREADS default to 1), except where a section sets them on purpose.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # as cobotplan.cli.main does, before numpy is imported

import argparse  # noqa: E402
import compileall  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import yaml  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "programs" / "paper_ur10_line.yaml"
#: The yardstick of start-up: a process that imports what any command needs.
IMPORTS = "import numpy, pinocchio, pydantic, yaml, typer, rich"
#: The same imports and a typer command of two parameters that does nothing (the typer installed
#: here, 0.29, parses every parameter through a pydantic TypeAdapter, which loads pydantic's
#: schema machinery; typer before its pydantic-based parameters did not).
BARE_TYPER = IMPORTS + """
from pathlib import Path
app = typer.Typer(add_completion=False)
@app.command()
def plan(program: Path, rate: float | None = None):
    pass
app()
"""
#: The paper's gradient descent on eq. (10): its iteration count (§4) and our fixed step [m per unit gradient].
PAPER_ITERATIONS = 53_707
PAPER_GD_RATE = 2e-5
#: Rows of the large plan: the paper's 200 s line at this planner.step gives 10^6 rows (the most a
#: trajectory may have: 999,999 intervals).
LARGE_STEP = 200.0 / 999_999
SECTIONS = ("startup", "rows", "commands", "blas", "laws", "planar", "speeds")


# -- whole processes, paired ---------------------------------------------------------------


@dataclass(frozen=True)
class Run:
    wall: float
    cpu: float
    peak_mib: float
    code: int


def run(cmd: list[str], env: dict | None = None) -> Run:
    """One run of ``cmd`` as a child process: wall and CPU seconds, peak MiB, exit code."""
    started = time.perf_counter()
    child = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - started
    child.returncode = os.waitstatus_to_exitcode(status)
    return Run(wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0, child.returncode)


def paired(a: list[str], b: list[str], runs: int, env_a: dict | None = None, env_b: dict | None = None
           ) -> tuple[list[Run], list[Run]]:
    """``runs`` pairs A, B after one warm-up of each."""
    run(a, env_a), run(b, env_b)
    out_a, out_b = [], []
    for _ in range(runs):
        out_a.append(run(a, env_a))
        out_b.append(run(b, env_b))
    bad = [r.code for r in out_a + out_b if r.code != 0]
    if bad:
        raise SystemExit(f"a benchmark command failed (exit {bad[0]}): {' '.join(a)} / {' '.join(b)}")
    return out_a, out_b


def med(values) -> float:
    return statistics.median(values)


def report_pair(label: str, name_b: str, a: list[Run], b: list[Run], target: str = "") -> None:
    ratio_cpu = med([x.cpu / y.cpu for x, y in zip(a, b)])
    ratio_wall = med([x.wall / y.wall for x, y in zip(a, b)])
    print(f"  {label}")
    print(f"      A: wall {med(r.wall for r in a):6.3f} s  cpu {med(r.cpu for r in a):6.3f} s  "
          f"peak {med(r.peak_mib for r in a):7.1f} MiB")
    print(f"      B ({name_b}): wall {med(r.wall for r in b):6.3f} s  cpu {med(r.cpu for r in b):6.3f} s  "
          f"peak {med(r.peak_mib for r in b):7.1f} MiB")
    print(f"      A/B: cpu {ratio_cpu:.2f}x  wall {ratio_wall:.2f}x  (median of {len(a)} pairs){target}")


def report_alone(label: str, a: list[Run], target: str = "") -> None:
    print(f"  {label}: wall {med(r.wall for r in a):6.3f} s  cpu {med(r.cpu for r in a):6.3f} s  "
          f"peak {med(r.peak_mib for r in a):7.1f} MiB (median of {len(a)}){target}")


def cobotplan(*args: str) -> list[str]:
    return [sys.executable, "-m", "cobotplan", *args]


#: Run a command in process and print the modules it loaded beyond the interpreter's own.
_LOADED = """
import json, sys
before = set(sys.modules)
from cobotplan.cli import app
try:
    app(sys.argv[1:], standalone_mode=False)
except SystemExit:
    pass
print(json.dumps(sorted(set(sys.modules) - before)))
"""


def dependency_imports(args: list[str]) -> str:
    """A program that imports every third-party and standard module ``cobotplan ARGS`` loads
    (pydantic's models and plugin loader, typer's parameter adapters, rich's console ...):
    what the command's imports cost without any of cobotplan's own code or work."""
    done = subprocess.run([sys.executable, "-c", _LOADED, *args], capture_output=True, text=True, check=True)
    loaded = set(json.loads(done.stdout.splitlines()[-1]))
    # A module whose package was not imported was loaded past the package's __init__ (cobotplan
    # does that for scipy.linalg's LAPACK): importing it here would run that __init__, so it is left out.
    names = sorted(n for n in loaded if not n.startswith(("cobotplan", "__main__"))
                   and all(n[:i] in loaded for i in range(len(n)) if n[i] == "."))
    return f"import importlib\nfor name in {names!r}:\n    try:\n        importlib.import_module(name)\n" \
           "    except Exception:\n        pass\n"


def startup(runs: int, scratch: Path) -> None:
    print("start-up: the paper case against a process that only imports the dependencies")
    yardstick = [sys.executable, "-c", IMPORTS]
    for args, label in ((["plan", str(PAPER), "-o", str(scratch / "paper.csv")],
                         "cobotplan plan programs/paper_ur10_line.yaml -o paper.csv"),
                        (["check", str(PAPER)], "cobotplan check programs/paper_ur10_line.yaml")):
        a, b = paired(cobotplan(*args), yardstick, runs)
        report_pair(label, "imports only", a, b, "  [target: <= 1.5x]")
        a, b = paired(cobotplan(*args), [sys.executable, "-c", dependency_imports(args)], runs)
        report_pair(label, "every dependency module it loads, none of cobotplan", a, b)
    # The frameworks' own floors: a typer command doing nothing, then typer, pydantic and rich
    # doing all of `plan` but the planning.
    a, b = paired([sys.executable, "-c", BARE_TYPER, str(PAPER)], yardstick, runs)
    report_pair("a typer command of two parameters that does nothing", "imports only", a, b)
    floor = [sys.executable, str(Path(__file__).with_name("floor.py")), "plan", str(PAPER),
             "-o", str(scratch / "floor.csv")]
    a, b = paired(floor, yardstick, runs)
    report_pair("benchmarks/floor.py: parse, validate, report, write a header; plan nothing", "imports only", a, b)
    a, b = paired(cobotplan("plan", str(PAPER), "-o", str(scratch / "paper.csv")), floor, runs)
    report_pair("cobotplan plan programs/paper_ur10_line.yaml -o paper.csv", "benchmarks/floor.py", a, b)


def large_program(scratch: Path) -> Path:
    """The paper's line at planner.step LARGE_STEP: 10^6 rows."""
    data = yaml.safe_load(PAPER.read_text())
    data["planner"]["step"] = LARGE_STEP
    path = scratch / "paper_1e6.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def rows(runs: int, scratch: Path) -> None:
    print("10^6 rows: the paper's line at planner.step 200/999999 s, planned to CSV, against numpy.savetxt")
    path = large_program(scratch)
    savetxt = [sys.executable, "-c", "import numpy as np, sys; "
               "np.savetxt(sys.argv[1], np.random.default_rng(0).random((1000000, 8)), fmt='%.10g', delimiter=',')",
               str(scratch / "savetxt.csv")]
    a, b = paired(cobotplan("plan", str(path), "-q", "-o", str(scratch / "big.csv")), savetxt, max(3, runs // 3))
    report_pair("cobotplan plan paper_1e6.yaml -q -o big.csv (10^6 rows)", "savetxt %.10g, same shape", a, b,
                "  [targets: <= 1.5x, peak <= 600 MiB, <= 10 s]")


def commands(runs: int, scratch: Path) -> None:
    print("other commands on the paper case")
    a = [run(cobotplan("plan", str(PAPER), "--rate", "1000", "-q", "-o", str(scratch / "r1000.csv")))
         for _ in range(runs)]
    report_alone("cobotplan plan --rate 1000", a, "  [target: <= 1.5 s]")
    a = [run(cobotplan("compare", str(PAPER))) for _ in range(runs)]
    report_alone("cobotplan compare", a, "  [target: <= 1.0 s]")
    a = [run(cobotplan("plan", str(PAPER), "-q", "-o", str(scratch / "paper.csv"))) for _ in range(runs)]
    report_alone("cobotplan plan", a, "  [target: <= 1.0 s]")
    page = scratch / "paper.html"
    a, b = paired(cobotplan("report", str(PAPER), "-q", "-o", str(page)), [sys.executable, "-c", IMPORTS], runs)
    report_pair(f"cobotplan report programs/paper_ur10_line.yaml -o paper.html ({page.stat().st_size / 1e6:.2f} MB)",
                "imports only", a, b, "  [targets: <= 2 s, <= 5 MB]")


# -- in process ------------------------------------------------------------------------------


def median_time(fn, repeat: int) -> tuple[float, object]:
    fn()  # warm-up
    times, out = [], None
    for _ in range(repeat):
        started = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - started)
    return med(times), out


def _paper_problem(path: Path = PAPER):
    from cobotplan.plan import prepare, problem_for
    from cobotplan.program import load_program

    program = load_program(path)
    robot, motions = prepare(program)
    return program, robot, motions, problem_for(program, robot, motions)


def corridor_time(repeat: int) -> float:
    """Median seconds of the paper case's corridor cart law, planned from scratch each time."""
    from cobotplan.cart import solve

    _, _, _, problem = _paper_problem()

    def once():
        fresh = problem.replace()  # its cached grids and regions are part of the law's work
        return solve(fresh, "corridor")

    return median_time(once, repeat)[0]


def paper_gradient_descent(reg, cart_start: float, cart_end: float, alpha: float, rate: float,
                           iterations: int) -> tuple[np.ndarray, int | None]:
    """The paper's plain gradient descent on eq. (10) as printed (§4: no time scaling, from the
    linear guess), with a fixed step ``rate``, for ``iterations`` iterations.

    Returns the law and the first iteration after which no sample is inside the region (None
    if none is). The paper reports 53,707 iterations to its optimum with a step it does not
    give; this runs that many.
    """
    from cobotplan.cart.variational import tent_density

    x = np.linspace(cart_start, cart_end, len(reg.times))
    admissible = None
    for it in range(1, iterations + 1):
        h, dh = tent_density(x, reg)
        if admissible is None and not h.any():
            admissible = it - 1
        dx = np.diff(x)
        grad = dh.copy()
        grad[:-1] -= 2.0 * alpha * dx
        grad[1:] += 2.0 * alpha * dx
        grad[0] = grad[-1] = 0.0
        x -= rate * grad
    if admissible is None and not tent_density(x, reg)[0].any():
        admissible = iterations
    return x, admissible


def laws(repeat: int) -> None:
    from cobotplan.cart import solve
    from cobotplan.cart.region import region
    from cobotplan.ik import base_targets, clik
    from cobotplan.ik import solve as solve_ik
    from cobotplan.plan import plan_prepared

    program, robot, motions, problem = _paper_problem()
    motion = motions[0]
    print(f"in process, the paper case (M = {len(motion.times)} samples), medians of {repeat}")
    corridor = corridor_time(repeat)
    print(f"  corridor cart law (from scratch)          {corridor * 1e3:9.2f} ms  [target: <= 15 ms]")
    law = solve(problem, "corridor").segments[0]
    core, _ = median_time(lambda: plan_prepared(program, robot, motions), repeat)
    print(f"  core: cart law + IK + measurement         {core * 1e3:9.2f} ms  (plan_prepared, measured directly)")
    targets = base_targets(robot, motion.positions, motion.rotations, law.positions)
    closed, _ = median_time(lambda: solve_ik(robot, targets, motion.arm_start), repeat)
    iterative, _ = median_time(lambda: clik(robot, targets, motion.arm_start), max(1, repeat // 5))
    print(f"  IK closed form / CLIK                      {closed * 1e3:9.2f} ms / {iterative * 1e3:.1f} ms")
    variational, _ = median_time(lambda: solve(problem, "variational"), max(1, repeat // 3))
    print(f"  variational cart law (L-BFGS-B)            {variational * 1e3:9.2f} ms")
    # The paper's GD and the corridor, alternated in one run so that their ratio is paired.
    reg = region(motion, robot.axis_xy, problem.clearance)
    x0, x1 = float(motion.q_start[0]), float(motion.q_end[0])
    ratios, gd_times = [], []
    result = None
    for _ in range(3):
        started = time.perf_counter()
        result = paper_gradient_descent(reg, x0, x1, program.planner.alpha, PAPER_GD_RATE, PAPER_ITERATIONS)
        gd = time.perf_counter() - started
        gd_times.append(gd)
        ratios.append(gd / corridor_time(5))
    assert result is not None
    gd_law, admissible = result
    jump = float(np.max(np.abs(np.diff(gd_law))))
    print(f"  paper gradient descent, {PAPER_ITERATIONS} iterations of fixed step {PAPER_GD_RATE:g}: "
          f"{med(gd_times):.2f} s; admissible after {admissible} iterations; min clearance "
          f"{reg.clearance(gd_law).min():.4f} m; largest jump between samples {jump:.4f} m "
          f"({jump / motion.dt:.2f} m/s)")
    print(f"  paper GD / corridor: {med(ratios):.0f}x (paired in this run, median of {len(ratios)})")


def blas(runs: int) -> None:
    print("BLAS threads: the corridor in a child process with OPENBLAS_NUM_THREADS = 1 and = 2")
    code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench; "
            "print(bench.corridor_time(15))")
    times = {1: [], 2: []}
    for _ in range(runs):
        for threads in (1, 2):
            env = dict(os.environ, OPENBLAS_NUM_THREADS=str(threads), OMP_NUM_THREADS=str(threads))
            out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            times[threads].append(float(out.stdout.strip().splitlines()[-1]))
    ratio = med([b / a for a, b in zip(times[1], times[2])])
    print(f"  corridor: {med(times[1]) * 1e3:.2f} ms (1 thread), {med(times[2]) * 1e3:.2f} ms (2 threads); "
          f"2/1: {ratio:.2f}x (median of {runs} pairs)  [target: 1x]")


def planar(repeat: int, scratch: Path) -> None:
    from cobotplan.plan import plan_prepared

    data = yaml.safe_load(PAPER.read_text())
    data["name"] = "paper-ur10-line-xy"
    data["cart"]["axes"] = ["x", "y"]
    data["cart"]["limits"] = [data["cart"]["limits"], [-0.3, 0.3]]
    for w in data["waypoints"]:
        w["joints"] = [w["joints"][0], 0.0, *w["joints"][1:]]
    path = scratch / "paper_xy.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    program, robot, motions, _ = _paper_problem(path)
    seconds, plan = median_time(lambda: plan_prepared(program, robot, motions), repeat)
    status = "ok" if plan.ok else "failed"
    print(f"two axes: the paper's line on an x-y carriage (M = {len(motions[0].times)} samples, y travel ±0.3 m)")
    print(f"  plan (cart law + IK + measurement), in process: {seconds:.3f} s ({status}; median of {repeat})"
          "  [target: <= 1 s]")
    a = [run(cobotplan("plan", str(path), "-q", "-o", str(scratch / "xy.csv"))) for _ in range(5)]
    report_alone("cobotplan plan paper_xy.yaml (whole process)", a)


def speeds(repeat: int, scratch: Path) -> None:
    """The rounds of rows on the joints' speeds (cobotplan.plan._keep_joint_speeds), in process."""
    from cobotplan.plan import plan_prepared

    print("joint-speed rows: programs no wider berth slows enough, planned in process (medians of "
          f"{repeat})")
    data = ROOT / "tests" / "data"
    short = scratch / "fast_turn_1.2.yaml"
    short.write_text((data / "edge" / "fast_turn.yaml").read_text().replace("duration: 1.8", "duration: 1.2"))
    for label, path in (("hung_fast_line (plans)", data / "edge" / "hung_fast_line.yaml"),
                        ("fast_turn_xy, two axes (plans)", data / "two_axes" / "fast_turn_xy.yaml"),
                        ("fast_turn at 1.2 s (refused)", short)):
        program, robot, motions, _ = _paper_problem(path)
        seconds, plan = median_time(lambda p=program, r=robot, m=motions: plan_prepared(p, r, m), repeat)
        print(f"  {label:34s} {seconds:7.3f} s ({'ok' if plan.ok else 'refused'})")


def machine() -> str:
    cpu = "unknown cpu"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numpy

    return (f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores ({cpu}), Python "
            f"{platform.python_version()}, numpy {numpy.__version__}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", default=",".join(SECTIONS), help=f"comma-separated sections of {SECTIONS}")
    parser.add_argument("--runs", type=int, default=11, help="pairs (or runs) per whole-process figure")
    parser.add_argument("--repeat", type=int, default=21, help="calls per in-process figure")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    chosen = [s.strip() for s in args.only.split(",") if s.strip()]
    unknown = sorted(set(chosen) - set(SECTIONS))
    if unknown:
        parser.error(f"unknown section(s) {', '.join(unknown)} (known: {', '.join(SECTIONS)})")
    print(f"cobotplan benchmarks on {machine()}")
    # as after a user's first run: the bytecode written (with PYTHONDONTWRITEBYTECODE set, every
    # process would otherwise compile the modules changed since their last .pyc again)
    compileall.compile_dir(ROOT / "cobotplan", quiet=1)
    with tempfile.TemporaryDirectory(prefix="cobotplan-bench-") as folder:
        scratch = Path(folder)
        for section in chosen:
            print()
            if section == "startup":
                startup(args.runs, scratch)
            elif section == "rows":
                rows(args.runs, scratch)
            elif section == "commands":
                commands(args.runs, scratch)
            elif section == "blas":
                blas(max(3, args.runs // 2))
            elif section == "laws":
                laws(args.repeat)
            elif section == "planar":
                planar(max(3, args.repeat // 4), scratch)
            elif section == "speeds":
                speeds(max(3, args.repeat // 4), scratch)


if __name__ == "__main__":
    main()
