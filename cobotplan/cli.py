"""The ``cobotplan`` command line: the only place that prints or exits.

Exit codes: 0 success; 1 findings (infeasible segment, failed plan);
2 invalid input or usage; 3 internal error (``--debug`` shows the traceback).
Reports go to stderr (rich, respecting NO_COLOR and non-TTY); stdout carries
only data: JSON documents, or the CSV with ``-o -``.
"""

from __future__ import annotations

import gc
import os
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from . import __version__
from .options import Guess, Method, Units
from .outputs.files import Target

if TYPE_CHECKING:  # rich's progress bar is imported when one is shown
    from rich.progress import Progress, TaskID

EXIT_OK, EXIT_FINDINGS, EXIT_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
#: Work that takes longer than this [s] gets a progress bar (on a terminal).
PROGRESS_AFTER = 1.0
#: The garbage collector's thresholds for a run (Python's default is (700, 10, 10)). A run
#: creates a few hundred thousand objects that live to its end (the frameworks' classes and
#: schemas) and few cycles: the default collects some 140 times and rescans them, about 25 ms
#: of a 0.5 s plan. A larger youngest generation, as mypy uses, still collects the cycles.
GC_THRESHOLDS = (100_000, 20, 20)

app = typer.Typer(
    name="cobotplan",
    help="Singularity-aware joint trajectories for a hand-guided cobot on a linear cart.",
    no_args_is_help=True,
    context_settings={"help_option_names": ["-h", "--help"]},
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)

# Options every command takes, before or after its name.
Quiet = Annotated[bool, typer.Option("-q", "--quiet", help="Print only errors and findings.")]
Verbose = Annotated[bool, typer.Option("-v", "--verbose", help="Print more detail (timings, solvers).")]
Debug = Annotated[bool, typer.Option("--debug", help="Show the traceback of an internal error (exit 3).")]
ProgramArg = Annotated[Path, typer.Argument(help="Taught program (YAML, format version 1).")]
MethodOpt = Annotated[Method | None, typer.Option(
    "--method", "-m", help="Cart law (default: planner.method, else corridor).")]


def _positive_rate(value: float | None) -> float | None:
    if value is not None and not (0.0 < value < float("inf")):
        raise typer.BadParameter(f"the rate must be a positive number of Hz, got {value:g} (e.g. --rate 125)")
    return value


Rate = Annotated[float | None, typer.Option(
    "--rate", callback=_positive_rate,
    help="Write rows at this controller rate [Hz] (e.g. 125 for CB3, 500 for e-series).")]


@dataclass(frozen=True)
class Out:
    """Where and how much this invocation prints.

    Attributes:
        verbosity: -1 quiet (errors and findings only), 0 normal, 1 verbose.
    """

    verbosity: int = 0

    def console(self, always: bool = False):
        """Rich console on stderr; quiet prints nothing unless ``always`` (errors, findings)."""
        from rich.console import Console

        width = None if sys.stderr.isatty() else 160
        return Console(stderr=True, highlight=False, no_color="NO_COLOR" in os.environ, width=width,
                       quiet=self.verbosity < 0 and not always)

    def say(self, message: str) -> None:
        """A plain line of the report (not printed with --quiet)."""
        self.console().print(message, markup=False, soft_wrap=True)

    def flag(self, label: str, message: str) -> None:
        """``label: message`` in bold red (``error``, ``failed``), printed even with --quiet."""
        from rich.markup import escape

        self.console(always=True).print(f"[bold red]{label}:[/] {escape(message)}", markup=True, soft_wrap=True)

    def warn(self, message: str) -> None:
        from rich.markup import escape

        self.console().print(f"[yellow]warning:[/] {escape(message)}", markup=True, soft_wrap=True)


def _out(ctx: typer.Context, quiet: bool = False, verbose: bool = False) -> Out:
    """The invocation's Out: the global options, overridden by the command's own."""
    base: Out = ctx.obj if isinstance(ctx.obj, Out) else Out()
    if quiet:
        return Out(-1)
    if verbose:
        return Out(1)
    return base


def _input_errors(out: Out, err) -> typer.Exit:
    """Print an InputError's located problems (even with --quiet); the exit to raise (2)."""
    for problem in err.problems:
        out.flag("error", str(problem))
    return typer.Exit(EXIT_INPUT)


def _usage_error(out: Out, err) -> typer.Exit:
    out.flag("error", str(err))
    return typer.Exit(EXIT_INPUT)


def _write_outputs(out: Out, stage) -> list[Path]:
    """Run ``stage(staging)`` and write what it staged, all or nothing; the paths written (a
    failure to write one: print it at its path and exit 2, nothing written)."""
    from .errors import InputError, InputProblem
    from .outputs.files import CHOOSE_ANOTHER, Staging

    with Staging() as staging:
        try:
            stage(staging)
            return staging.commit()
        except OSError as exc:
            where = staging.writing if staging.writing is not None else Path(".")
            raise _input_errors(out, InputError([InputProblem(
                where, 0, 0, "", f"cannot write the output: {exc.strerror or exc}", CHOOSE_ANOTHER)])) from None


class _Progress:
    """A progress bar on stderr, shown only once work has taken over a second (on a terminal)."""

    def __init__(self, out: Out, label: str):
        self.out, self.label, self.started = out, label, time.perf_counter()
        self.bar: Progress | None = None
        self.task: TaskID | None = None

    def __call__(self, done: float, total: float, label: str | None = None) -> None:
        if self.bar is None:
            if (time.perf_counter() - self.started < PROGRESS_AFTER or self.out.verbosity < 0
                    or not sys.stderr.isatty()):
                return
            from rich.progress import Progress

            self.bar = Progress(console=self.out.console(), transient=True)
            self.bar.start()
            self.task = self.bar.add_task(self.label, total=total)
        assert self.task is not None  # added with the bar
        self.bar.update(self.task, completed=done, total=total, description=label or self.label)

    def writing(self, done: int, total: int) -> None:
        self(done, total, "writing")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def _version(value: bool):
    if value:
        typer.echo(f"cobotplan {__version__}")
        raise typer.Exit(EXIT_OK)


@app.callback()
def _main(
    ctx: typer.Context,
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
    quiet: Quiet = False,
    verbose: Verbose = False,
    debug: Debug = False,
):
    """Plan, check, compare and export trajectories of taught programs.

    Exit codes: 0 success, 1 findings, 2 invalid input or usage, 3 internal error
    (run again with --debug for the traceback). -q, -v and --debug may also follow the
    command's name.
    """
    ctx.obj = Out(-1 if quiet else (1 if verbose else 0))


def _plan_only(out: Out, program: Path, method: Method | None, guess: Guess = Guess.ADMISSIBLE,
               rate: float | None = None, velocities: bool = False, outputs: tuple[Target, ...] = (),
               loaded=None):
    """Check the outputs can be written, load and plan ``program``; the plan, feasible or not
    (bad input: print it and exit 2). ``loaded(program)``, when given, checks the command's
    options against the loaded program before planning (raising UsageError)."""
    from .errors import InputError, UsageError
    from .outputs.files import check_targets
    from .program import load_program
    from .program.schema import MAX_ROWS

    progress = _Progress(out, "planning")
    try:
        check_targets(outputs, (program,))
        prog = load_program(program)  # before the planner is imported: bad input fails fast
        for warning in prog.warnings:
            out.warn(str(warning))
        if rate is not None and rate * prog.times[-1] + 1 > MAX_ROWS:
            raise UsageError("--rate", f"{rate:g} Hz needs {int(rate * prog.times[-1]) + 1} rows for the "
                             f"{prog.times[-1]:g} s program, more than the {MAX_ROWS} a trajectory may have",
                             "lower the rate")
        if loaded is not None:
            loaded(prog)
        from .plan import plan_program

        return plan_program(prog, None if method is None else method.value, guess, rate, velocities, progress)
    except InputError as err:
        raise _input_errors(out, err) from None
    except UsageError as err:
        raise _usage_error(out, err) from None
    finally:
        progress.close()


def _planned(out: Out, program: Path, method: Method | None, guess: Guess = Guess.ADMISSIBLE,
             rate: float | None = None, velocities: bool = False, outputs: tuple[Target, ...] = (),
             loaded=None):
    """Load and plan ``program`` (the shared path of ``plan`` and ``export``), report it, and
    return the plan when it can be written; otherwise print why and exit (1 findings, 2 input).
    """
    result = _plan_only(out, program, method, guess, rate, velocities, outputs, loaded)
    _report_plan(out, result)
    if result.rate is not None:
        for name, t in result.rate.waypoint_times_between_rows:
            out.say(f"note: waypoint {name} at t = {t:.6f} s falls between rows at {rate:g} Hz")
    if not result.ok:
        out.flag("failed", "nothing written" if outputs else "no trajectory")
        raise typer.Exit(EXIT_FINDINGS)
    return result


def _report_plan(out: Out, result) -> None:
    from .outputs.tables import plan_table

    out.console().print(plan_table(result, verbose=out.verbosity > 0))
    for _, warning in result.warnings:
        out.warn(warning)
    for finding in result.findings:
        where = f"resampled at {result.rate.rate_hz:g} Hz: " if result.rate and finding in result.rate.findings else ""
        out.flag("failed", f"{result.label(finding)}: {where}{finding.message}")


@app.command()
def plan(
    ctx: typer.Context,
    program: ProgramArg,
    output: Annotated[str | None, typer.Option(
        "-o", "--output", help="Trajectory CSV to write; '-' writes it to stdout.")] = None,
    method: MethodOpt = None,
    initial_guess: Annotated[Guess, typer.Option("--initial-guess", help="Variational start.")] = Guess.ADMISSIBLE,
    rate: Rate = None,
    velocities: Annotated[bool, typer.Option(
        "--velocities", help="Add a velocity column per axis, the cart's and the joints': its column's name plus "
                             "_vel, in its unit per second (cart_vel, shoulder_pan_joint_vel, ...).")] = False,
    units: Annotated[Units, typer.Option("--units", help="si (s, m, rad) or deg (s, mm, deg).")] = Units.SI,
    plot: Annotated[Path | None, typer.Option("--plot", help="Write the method's figures (PNG) here.")] = None,
    quiet: Quiet = False,
    verbose: Verbose = False,
    debug: Debug = False,
):
    """Plan a taught program: feasibility, cart law, IK, CSV.

    Examples:

      cobotplan plan programs/paper_ur10_line.yaml -o paper.csv

      cobotplan plan programs/paper_ur10_line.yaml --rate 500 --velocities -o r.csv

      cobotplan plan programs/paper_ur10_line.yaml --method linear
    """
    from .outputs.csv import CHUNK_ROWS, csv_chunks

    out = _out(ctx, quiet, verbose)
    path = None if output in (None, "-") else Path(str(output))
    targets = tuple(t for t in (path and Target("-o", path), plot and Target("--plot", plot, "folder")) if t)
    result = _planned(out, program, method, initial_guess, rate, velocities, targets)
    traj = result.trajectory
    rates = result.rate.velocities if (velocities and result.rate is not None) else velocities
    plotted: list[Path] = []
    progress = _Progress(out, "writing")

    def stage(staging) -> None:
        if plot is not None:
            from .outputs.plots import plot_plan

            plotted.extend(plot_plan(result, plot, staging))
        if path is not None:
            staging.text(path, csv_chunks(traj, rates, units), progress.writing, 1 + -(-len(traj.times) // CHUNK_ROWS))

    try:
        _write_outputs(out, stage)
    finally:
        progress.close()
    for written in plotted:
        out.say(f"wrote {written}")
    if output == "-":
        for piece in csv_chunks(traj, rates, units):
            sys.stdout.write(piece)
        sys.stdout.flush()
    elif path is not None:
        out.say(f"wrote {len(traj.times)} rows to {path}")
    else:
        out.say(f"planned {len(traj.times)} rows; nothing written (give -o FILE.csv, or -o - for stdout)")


@app.command()
def check(
    ctx: typer.Context,
    programs: Annotated[list[Path], typer.Argument(help="Taught programs to validate and analyse.")],
    json_out: Annotated[bool, typer.Option("--json", help="Print one JSON document on stdout.")] = False,
    quiet: Quiet = False,
    verbose: Verbose = False,
    debug: Debug = False,
):
    """Validate taught programs and say, per segment, whether a singularity-free motion exists.

    Exit 0 when every segment of every file is feasible (warnings allowed), 1 when
    some segment is not, 2 when a file is invalid. Nothing is written.

    Examples:

      cobotplan check programs/*.yaml

      cobotplan check programs/paper_ur10_line.yaml --json
    """
    import json

    from .check import check_file
    from .outputs.tables import check_table

    out = _out(ctx, quiet, verbose)
    progress = _Progress(out, "checking")
    results = []
    try:
        for i, path in enumerate(programs):
            results.append(check_file(path))
            progress(i + 1, len(programs))
    finally:
        progress.close()
    if json_out:
        sys.stdout.write(json.dumps({"programs": [r.as_json() for r in results]}, indent=2) + "\n")
    for r in results:
        for warning in r.warnings:
            out.warn(warning)
        if not r.valid:
            for e in r.errors:
                out.flag("error", e)
        elif json_out:
            continue
        elif out.verbosity < 0:  # quiet: the findings alone, a line per refused segment
            for s in r.segments:
                if not s.feasible:
                    out.flag("failed", f"{r.path}: segment {s.index} ({s.start} -> {s.end}): {s.detail or s.reason}")
        else:
            out.console().print(check_table(r))
    if not all(r.valid for r in results):
        raise typer.Exit(EXIT_INPUT)
    if not all(r.feasible for r in results):
        raise typer.Exit(EXIT_FINDINGS)


@app.command()
def compare(
    ctx: typer.Context,
    program: ProgramArg,
    json_out: Annotated[bool, typer.Option("--json", help="Print one JSON document on stdout.")] = False,
    plot: Annotated[Path | None, typer.Option("--plot", help="Write the paper's figures (PNG) here.")] = None,
    methods: Annotated[str | None, typer.Option(
        "--methods", help="Comma-separated methods (default: linear,redundant,variational,corridor).")] = None,
    quiet: Quiet = False,
    verbose: Verbose = False,
    debug: Debug = False,
):
    """Run the paper's methods side by side on a program (paper §4) and tabulate them.

    Exit 0 when the comparison ran, whatever the methods' verdicts; 2 for invalid input.

    Examples:

      cobotplan compare programs/paper_ur10_line.yaml

      cobotplan compare programs/paper_ur10_line.yaml --json --plot out/
    """
    import json

    from .compare import DEFAULT_METHODS, compare_program, compare_table
    from .errors import InputError, UsageError
    from .outputs.files import check_targets

    out = _out(ctx, quiet, verbose)
    chosen = DEFAULT_METHODS if methods is None else tuple(m.strip() for m in methods.split(",") if m.strip())
    try:
        check_targets(() if plot is None else (Target("--plot", plot, "folder"),), (program,))
        comparison = compare_program(program, chosen)
    except InputError as err:
        raise _input_errors(out, err) from None
    except UsageError as err:
        raise _usage_error(out, err) from None
    if json_out:
        sys.stdout.write(json.dumps(comparison.as_json(), indent=2, allow_nan=False) + "\n")
    else:
        out.console().print(compare_table(comparison))
    if plot is not None:
        from .outputs.plots import plot_comparison

        for path in _write_outputs(out, lambda staging: plot_comparison(comparison, plot, staging=staging)):
            out.say(f"wrote {path}")


#: export's options that only one kind of output takes: (option, parameter, the outputs that take it, which).
_EXPORT_OPTIONS = (
    *((flag, name, ("urscript",), "the URScript program") for flag, name in (
        ("--servoj-t", "servoj_t"), ("--lookahead", "lookahead"), ("--gain", "gain"),
        ("--start-output", "start_output"), ("--cart-delay", "cart_delay"))),
    ("--max-points", "max_points", ("ros2", "rosbag"), "the ROS 2 trajectory"),
    ("--rail-joint", "rail_joint", ("ros2", "rosbag"), "the ROS 2 trajectory"),
    ("--topic", "topic", ("rosbag",), "the ROS 2 bag"),
)


def _given(ctx: typer.Context, name: str) -> bool:
    """Whether the parameter ``name`` was given (on the command line), not left at its default."""
    source = ctx.get_parameter_source(name)
    return source is not None and source.name not in ("DEFAULT", "DEFAULT_MAP")


@app.command()
def export(
    ctx: typer.Context,
    program: ProgramArg,
    urscript: Annotated[Path | None, typer.Option(
        "--urscript", help="URScript program to write: knots and a loop that calls servoj every period.")] = None,
    cart_csv: Annotated[Path | None, typer.Option(
        "--cart-csv", help="Cart-axis CSV for its own drive, with --urscript (default: OUT.cart.csv beside "
                           "the script).")] = None,
    ros2: Annotated[Path | None, typer.Option(
        "--ros2", help="FollowJointTrajectory goal (YAML) to write; the cart is a prismatic joint in m.")] = None,
    rosbag: Annotated[Path | None, typer.Option(
        "--rosbag", help="ROS 2 bag directory to write (the same JointTrajectory, one message); it must not "
                         "exist.")] = None,
    rate: Annotated[float, typer.Option(
        "--rate", callback=_positive_rate, help="Controller rate [Hz], > 0: 125 (CB3) or 500 (e-series); the "
                                                "bound is checked on rows at this rate.")] = 125.0,
    servoj_t: Annotated[float | None, typer.Option(
        "--servoj-t", help="servoj t [s]: a whole number of controller periods up to 0.2 s "
                           "(default: one period).")] = None,
    lookahead: Annotated[float, typer.Option(
        "--lookahead", help="servoj lookahead_time [s], 0.03..0.2.")] = 0.1,
    gain: Annotated[float, typer.Option("--gain", help="servoj gain, 100..2000.")] = 300.0,
    start_output: Annotated[str, typer.Option(
        "--start-output", help="Standard digital output 0..7 that rises at the first servoj to start the "
                               "cart drive, or 'none'.")] = "0",
    cart_delay: Annotated[float | None, typer.Option(
        "--cart-delay", help="Cart CSV timestamps are t + this [s], 0..1: the cart's rows come this much "
                             "later, as the arm lags servoj's targets (default: the lookahead time).")] = None,
    max_points: Annotated[int, typer.Option(
        "--max-points", help="Most points of the ROS 2 trajectory, >= 2.")] = 1000,
    rail_joint: Annotated[str | None, typer.Option(
        "--rail-joint", help="ROS joint names of the cart's axes, separated by commas (each a letter, then "
                             "letters, digits or '_'); default: rail, or rail_x,rail_y on two axes.")] = None,
    topic: Annotated[str, typer.Option(
        "--topic", help="Topic of the bag's message (a ROS topic name).")
    ] = "/joint_trajectory_controller/joint_trajectory",
    method: MethodOpt = None,
    quiet: Quiet = False,
    verbose: Verbose = False,
    debug: Debug = False,
):
    """Export for controllers: URScript with a cart CSV (UR), a FollowJointTrajectory goal or bag (ROS 2).

    Each output holds knots that the consumer interpolates: the URScript loop a cubic
    Hermite of positions and velocities, joint_trajectory_controller a quintic of
    positions, velocities and accelerations. They are chosen so that the interpolation
    stays within 0.1 mm (flange, by forward kinematics; cart) and 1e-3 rad (joints) of
    the plan resampled at --rate, checked at every row. UR controllers do not drive
    external axes: the script raises a digital output at its first servoj, and the
    cart drive replays its CSV from that edge (see man cobotplan-export).

    Examples:

      cobotplan export programs/paper_ur10_line.yaml --urscript paper.script --rate 125

      cobotplan export programs/paper_ur10_line.yaml --ros2 goal.yaml --rosbag paper_bag --rate 500
    """
    from .errors import UsageError
    from .outputs import ros2 as ros2_out
    from .outputs import urscript as ur
    from .outputs.decimate import BoundNotMet

    out = _out(ctx, quiet, verbose)
    rail_names = None if rail_joint is None else tuple(name.strip() for name in rail_joint.split(","))
    cart_path = None
    if urscript is not None and urscript.name:  # a folder ('.', '/') is refused with the other outputs
        cart_path = cart_csv or urscript.with_name(urscript.stem + ".cart.csv")
    delay = lookahead if cart_delay is None else cart_delay
    output = None if start_output.strip().lower() == "none" else start_output.strip()
    try:
        if urscript is None and ros2 is None and rosbag is None:
            raise UsageError("export", "nothing to export", "give --urscript, --ros2 or --rosbag (or several)")
        if cart_csv is not None and urscript is None:
            raise UsageError("--cart-csv", "the cart CSV goes with the URScript program", "add --urscript OUT.script")
        chosen = {"urscript": urscript, "ros2": ros2, "rosbag": rosbag}
        for flag, name, needs, takes in _EXPORT_OPTIONS:
            if _given(ctx, name) and all(chosen[o] is None for o in needs):
                raise UsageError(flag, f"it goes with {takes}", f"add {' or '.join(f'--{o}' for o in needs)} "
                                 "OUT, or leave it out")
        if urscript is not None and servoj_t is None and 1.0 / rate > ur.SERVOJ_T_MAX:
            raise UsageError("--rate", f"at {rate:g} Hz the controller period ({1.0 / rate:g} s) is longer than "
                             f"servoj's t may be ({ur.SERVOJ_T_MAX:g} s)",
                             "give the controller's rate, e.g. --rate 125 (CB3) or --rate 500 (e-series)")
        if output is not None and not output.isdigit():
            raise UsageError("--start-output", f"'{start_output}' is not an output number",
                             "give a standard digital output 0..7, or none")
        output_number = None if output is None else int(output)
        checks: list[tuple[str, Callable[[], object], str]] = [
            ("--servoj-t", lambda: ur.servo_steps(1.0 / rate if servoj_t is None else servoj_t, 1.0 / rate),
             f"e.g. --servoj-t {1.0 / rate:g} (one period at {rate:g} Hz)"),
            ("--lookahead", lambda: ur.check_lookahead(lookahead), "e.g. --lookahead 0.1"),
            ("--gain", lambda: ur.check_gain(gain), "e.g. --gain 300"),
            ("--start-output", lambda: ur.check_digital(output_number, "the start output"),
             "give a standard digital output 0..7, or none"),
            ("--cart-delay", lambda: ur.check_cart_delay(delay), "e.g. --cart-delay 0.1"),
        ] if urscript is not None else []
        checks += [
            ("--max-points", lambda: ros2_out.check_max_points(max_points), "e.g. --max-points 1000"),
            ("--rail-joint", lambda: list(map(ros2_out.check_joint_name, rail_names or ())),
             "e.g. --rail-joint rail, or --rail-joint rail_x,rail_y on two cart axes"),
            ("--topic", lambda: ros2_out.check_topic(topic), f"e.g. --topic {ros2_out.DEFAULT_TOPIC}"),
        ] if ros2 is not None or rosbag is not None else []
        for flag, check, hint in checks:
            try:
                check()
            except ValueError as exc:
                raise UsageError(flag, str(exc), hint) from None
    except UsageError as err:
        raise _usage_error(out, err) from None
    cart_label = "--cart-csv" if cart_csv is not None else "--urscript's cart CSV"
    targets = tuple(t for t in (urscript and Target("--urscript", urscript),
                                cart_path and Target(cart_label, cart_path), ros2 and Target("--ros2", ros2),
                                rosbag and Target("--rosbag", rosbag, "new folder")) if t)

    def rail_joint_count(prog) -> None:  # before planning: one name per cart axis
        if rail_names is not None and (ros2 is not None or rosbag is not None) \
                and len(rail_names) != prog.cart_axes_count:
            try:
                ros2_out.check_cart_joint_names(rail_names, prog.cart_axes_count, ())
            except ValueError as exc:
                example = ",".join(ros2_out.default_cart_joint_names(prog.cart_axes_count))
                hint = (f"give one name, e.g. --rail-joint {example}" if prog.cart_axes_count == 1 else
                        f"give {prog.cart_axes_count} names separated by commas, e.g. --rail-joint {example}")
                raise UsageError("--rail-joint", str(exc), hint) from None

    result = _planned(out, program, method, rate=rate, velocities=True, outputs=targets, loaded=rail_joint_count)
    from .program.units import shown_in
    from .verify import Bounds

    traj, robot = result.trajectory, result.robot
    keep = Bounds.of(result.program)  # the outputs keep the plan's clearance and bands
    rates = result.rate.velocities
    assert rates is not None
    script = trajectory = None
    with shown_in(result.program.units):  # the deviations an error quotes, in the program's units
        try:
            if urscript is not None:
                try:
                    script = ur.urscript_export(traj, rates, robot, 1.0 / rate,
                                                ur.script_identifier(result.program.display_name),
                                                servoj_t=servoj_t, lookahead_time=lookahead, gain=gain,
                                                start_output=output_number, keep=keep)
                except BoundNotMet as exc:
                    raise UsageError("--servoj-t", str(exc), "use a shorter servoj t, or a higher --rate") from None
            if ros2 is not None or rosbag is not None:
                names = rail_names or ros2_out.default_cart_joint_names(traj.axes)
                example = ",".join(ros2_out.default_cart_joint_names(traj.axes))
                if len(names) != traj.axes:
                    hint = (f"give one name, e.g. --rail-joint {example}" if traj.axes == 1 else
                            f"give {traj.axes} names separated by commas, e.g. --rail-joint {example}")
                else:
                    hint = ("give a joint name that differs from the arm's" if traj.axes == 1 else
                            "give joint names that differ from each other and from the arm's")
                try:
                    ros2_out.check_cart_joint_names(names, traj.axes, robot.joint_names)
                except ValueError as exc:
                    raise UsageError("--rail-joint", str(exc), hint) from None
                try:
                    trajectory = ros2_out.ros2_trajectory(traj, rates, robot, names, max_points, keep=keep)
                except ros2_out.TooManyPoints as exc:
                    raise UsageError("--max-points", str(exc), f"use --max-points {exc.needed} or more") from None
        except UsageError as err:
            raise _usage_error(out, err) from None

    def stage(staging) -> None:
        if script is not None:
            assert urscript is not None and cart_path is not None
            staging.text(urscript, script.text)
            staging.text(cart_path, ur.cart_csv_text(traj, delay))
        if trajectory is not None and ros2 is not None:
            staging.text(ros2, ros2_out.goal_yaml(trajectory))
        if trajectory is not None and rosbag is not None:
            ros2_out.write_bag(trajectory, rosbag, topic, staging=staging)

    _write_outputs(out, stage)
    units = result.program.units
    if script is not None:
        dev = script.decimation.deviation
        out.say(f"wrote {urscript} ({len(script.knots.rows)} knots, {script.servoj_calls} servoj steps of "
                f"{script.servo_steps / rate:g} s, {len(script.text.encode())} bytes; within "
                f"{dev.describe(units)}) and {cart_path} (t + {delay:g} s)")
    if trajectory is not None:
        dev = trajectory.decimation.deviation
        if ros2 is not None:
            out.say(f"wrote {ros2} ({trajectory.points} points; within {dev.describe(units)})")
        if rosbag is not None:
            out.say(f"wrote {rosbag} ({trajectory.points} points on {topic})")
        if trajectory.ends_moving:
            out.say("note: the plan ends moving, so the last point has a velocity: joint_trajectory_controller "
                    "accepts it only with allow_nonzero_velocity_at_trajectory_end: true")


@app.command()
def report(
    ctx: typer.Context,
    program: ProgramArg,
    output: Annotated[Path, typer.Option("-o", "--output", help="HTML report to write (one self-contained file).")],
    method: MethodOpt = None,
    quiet: Quiet = False,
    verbose: Verbose = False,
    debug: Debug = False,
):
    """Write one self-contained HTML report of a plan: the program at a glance, check's
    verdicts, hints and warnings, per segment the paper's figures, and a 3-D replay.

    The page needs no network. It is written for feasible and infeasible programs alike;
    an infeasible segment's replay opens at its failing instant. Exit 0 when every segment
    is feasible and planned, 1 when some segment is not (the report is still written),
    2 for invalid input (nothing is written).

    Examples:

      cobotplan report programs/paper_ur10_line.yaml -o paper.html

      cobotplan report programs/infeasible_crossing.yaml -o crossing.html --method linear
    """
    out = _out(ctx, quiet, verbose)
    result = _plan_only(out, program, method, outputs=(Target("-o", output),))
    from .check import check_file, check_plan

    checked = check_plan(result, program) if result.method == "corridor" else check_file(program)
    if not checked.valid:  # the plan read it: only a file changed underneath gets here
        for e in checked.errors:
            out.flag("error", e)
        raise typer.Exit(EXIT_INPUT)
    from .outputs.report import report_html

    text = report_html(result, checked)
    _report_plan(out, result)
    _write_outputs(out, lambda staging: staging.text(output, text))
    out.say(f"wrote {output} ({len(text.encode('utf-8')) / 1e6:.2f} MB)")
    if not (result.ok and checked.feasible):
        raise typer.Exit(EXIT_FINDINGS)


@app.command()
def poses(
    ctx: typer.Context,
    program: ProgramArg,
    json_out: Annotated[bool, typer.Option("--json", help="Print one JSON document on stdout.")] = False,
    quiet: Quiet = False,
    verbose: Verbose = False,
    debug: Debug = False,
):
    """Show each waypoint's TCP pose in the world and as the teach pendant shows it, its
    clearance and its configuration.

    The world pose is the format's [x, y, z, phi, theta, psi] (R = Rz(phi) Ry(theta)
    Rx(psi)) in the program's units; the pendant's is the controller base frame, mm and
    the rotation vector in rad. The clearance is the flange's distance from joint 1's axis.
    Nothing is planned. Exit 0, or 2 for an invalid program.

    Examples:

      cobotplan poses programs/ur10e_tool_mm_deg.yaml

      cobotplan poses programs/paper_ur10_line.yaml --json
    """
    import json

    from .errors import InputError
    from .program import load_program
    from .robot import check_against_robot, robot_for
    from .teach import program_poses

    out = _out(ctx, quiet, verbose)
    try:
        prog = load_program(program)
        robot = robot_for(prog)
        check_against_robot(prog, robot, limits=False)  # joints off their limits are shown, not refused
    except InputError as err:
        raise _input_errors(out, err) from None
    for warning in prog.warnings:
        out.warn(str(warning))
    result = program_poses(prog, robot)
    if json_out:
        sys.stdout.write(json.dumps(result.as_json(), indent=2, allow_nan=False) + "\n")
        return
    from .outputs.teach import poses_table

    out.console().print(poses_table(result))
    for w in result.waypoints:
        if not w.within_limits:
            out.warn(f"waypoint '{w.name}': its joints are outside the model's limits (cobotplan check says which)")


def _numbers(option: str, text: str, counts: tuple[int, ...], what: str) -> list[float]:
    """``'1, 2,3'``, ``'1 2 3'`` or ``'[1, 2, 3]'`` -> floats, ``counts`` of them.

    Raises:
        UsageError: not numbers, not finite, or a count not in ``counts``.
    """
    from .errors import UsageError
    from .program.schema import MAX_MAGNITUDE

    bare = text.strip()
    if bare.startswith("[") != bare.endswith("]") or bare.count("[") > 1 or bare.count("]") > 1:
        raise UsageError(option, f"'{text}' has unbalanced brackets", f"give {what}, with or without one pair of []")
    items = [t for t in re.split(r"[,\s]+", bare.removeprefix("[").removesuffix("]").strip()) if t] or [""]
    values = []
    for item in items:
        try:
            value = float(item)
        except ValueError:
            raise UsageError(option, f"'{item}' is not a number", f"give {what}") from None
        if value != value or abs(value) == float("inf"):
            raise UsageError(option, f"'{item}' is not a finite number", f"give {what}")
        if abs(value) > MAX_MAGNITUDE:
            raise UsageError(option, f"'{item}' is out of the supported range [-{MAX_MAGNITUDE:g}, {MAX_MAGNITUDE:g}]",
                             f"give {what}")
        values.append(value)
    if len(values) not in counts:
        need = " or ".join(map(str, counts))
        raise UsageError(option, f"has {len(values)} value{'' if len(values) == 1 else 's'}, needs {need}",
                         f"give {what}")
    return values


def _ik_units(text: str | None):
    """``--units``: ``LENGTH,ANGLE`` (m or mm, rad or deg), or ``si`` / ``deg`` as for plan."""
    from .errors import UsageError
    from .program import Units

    if text is None or text.strip().lower() == "si":
        return Units()
    if text.strip().lower() == "deg":
        return Units(length="mm", angle="deg")
    parts = [t.strip().lower() for t in text.split(",")]
    if len(parts) != 2 or parts[0] not in ("m", "mm") or parts[1] not in ("rad", "deg"):
        raise UsageError("--units", f"'{text}' is not LENGTH,ANGLE",
                         "give m or mm, then rad or deg, e.g. --units mm,deg")
    return Units.model_validate({"length": parts[0], "angle": parts[1]})


def _placement(option: str, text: str | None, units) -> list[float] | None:
    """``--mount`` / ``--tcp``: ``x,y,z,roll,pitch,yaw`` in ``units`` -> SI, or None."""
    if text is None:
        return None
    what = f"x,y,z,roll,pitch,yaw in {units.length} and {units.angle}, e.g. {option} 0,0,0,0,0,0"
    values = _numbers(option, text, (6,), what)
    return [units.to_si(v, "length") for v in values[:3]] + [units.to_si(v, "angle") for v in values[3:]]


def _ik_robot(program: Path | None, model: str | None, flange: str, mount: str | None, tcp: str | None,
              units_text: str | None):
    """The robot, units, program (or None) and TCP of ``ik``'s options."""
    from .errors import RobotModelError, UsageError

    if (program is None) == (model is None):
        raise UsageError("--model" if program is not None else "--program",
                         "give --program or --model, not both" if program is not None else "no robot given",
                         "give --program PROGRAM to take the robot from a program, or --model MODEL")
    if program is not None:
        for option, value in (("--flange", flange != "tool0"), ("--mount", mount), ("--tcp", tcp),
                              ("--units", units_text)):
            if value:
                raise UsageError(option, "goes with --model; with --program the program gives the robot and "
                                 "its units", f"remove {option}, or edit the program")
        from .program import load_program
        from .robot import robot_for

        prog = load_program(program)
        robot = robot_for(prog)
        tcp_spec = prog.robot.tcp
        tcp_values = None if tcp_spec is None else [*tcp_spec.xyz, *tcp_spec.rpy]
        return robot, prog.units, prog, tcp_values
    from .robot import load_robot, mount_placement

    units = _ik_units(units_text)
    mount_values = _placement("--mount", mount, units) or [0.0] * 6
    tcp_values = _placement("--tcp", tcp, units)
    try:
        robot = load_robot(model, None, flange, mount_placement(mount_values[:3], mount_values[3:]),
                           tcp=None if tcp_values is None else mount_placement(tcp_values[:3], tcp_values[3:]))
    except RobotModelError as exc:
        option = {"robot.flange": "--flange", "robot.mount": "--mount", "robot.tcp": "--tcp"}.get(exc.field, "--model")
        raise UsageError(option, exc.message) from None
    return robot, units, None, tcp_values


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _ik_near(text: str | None, prog, units, axes: int):
    """``--near``: a waypoint's name (with --program), six arm joints, or a waypoint's whole
    joints list (its cart values are not used) -> arm joints [rad], or None."""
    if text is None:
        return None
    if prog is not None:
        names = [w.name for w in prog.waypoints]
        if text.strip() in names:
            return list(prog.arm_joints[names.index(text.strip())])
    first = (re.split(r"[,\s]+", text.strip().strip("[]").strip()) or [""])[0]
    if prog is not None and not _is_number(first):
        from .errors import UsageError
        from .program.messages import did_you_mean

        word = text.strip()
        raise UsageError("--near", f"no waypoint '{word}' in the program{did_you_mean(word, names)}",
                         f"give a waypoint's name ({', '.join(names)}) or six joints in {units.angle}")
    values = _numbers("--near", text, (6, 6 + axes), f"six arm joints q1,...,q6 in {units.angle}, a waypoint's "
                      "joints list" + (", or a waypoint's name" if prog is not None else ""))
    return [units.to_si(v, "angle") for v in values[-6:]]


@app.command()
def ik(
    ctx: typer.Context,
    program: Annotated[Path | None, typer.Option(
        "--program", help="Take the model, flange, mount, tcp, units and cart axes from this program.")] = None,
    model: Annotated[str | None, typer.Option(
        "--model", help="Or the arm: a model name as in robot.model (ur10, ur10e ...).")] = None,
    flange: Annotated[str, typer.Option("--flange", help="With --model: the flange frame (P).")] = "tool0",
    mount: Annotated[str | None, typer.Option(
        "--mount", help="With --model: arm base in the carriage frame, x,y,z,roll,pitch,yaw (default zeros).")] = None,
    tcp: Annotated[str | None, typer.Option(
        "--tcp", help="With --model: TCP in the flange frame, x,y,z,roll,pitch,yaw (default: the flange).")] = None,
    units: Annotated[str | None, typer.Option(
        "--units", help="With --model: the units of every value, LENGTH,ANGLE: m or mm, rad or deg "
                        "(default m,rad; si and deg as for plan).")] = None,
    world: Annotated[str | None, typer.Option(
        "--world", help="TCP pose in the world, x,y,z,phi,theta,psi (R = Rz(phi) Ry(theta) Rx(psi)), "
                        "in the program's units.")] = None,
    pendant: Annotated[str | None, typer.Option(
        "--pendant", help="Or the TCP pose as the pendant shows it: x,y,z in mm in the controller's base "
                          "frame, rx,ry,rz the rotation vector in rad.")] = None,
    cart: Annotated[str | None, typer.Option(
        "--cart", help="Required: the cart position in the program's length unit (x, or x,y with two cart "
                       "axes).")] = None,
    near: Annotated[str | None, typer.Option(
        "--near", help="Joints to choose by: q1..q6 in the program's angle unit, a waypoint's joints, or a "
                       "waypoint's name; required for an arm without the UR structure.")] = None,
    branch: Annotated[int | None, typer.Option(
        "--branch", help="The branch to print as a waypoint, 0..7 (default: the one nearest --near, else "
                         "the first inside the limits).")] = None,
    name: Annotated[str | None, typer.Option(
        "--name", help="The waypoint's name (default: P1, or the first Pn the program does not use).")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print one JSON document on stdout.")] = False,
    quiet: Quiet = False,
    verbose: Verbose = False,
    debug: Debug = False,
):
    """List every inverse-kinematics branch of a TCP pose, and print one as a waypoint to paste.

    For a UR arm, all 8 closed-form branches with their configuration (shoulder
    right/left, elbow up/down, wrist noflip/flip), joints, limits and the flange's clearance;
    for another arm, the one CLIK solution from --near. The chosen joints go to stdout as
    a waypoint line in the program's units: - {name: P1, joints: [cart, q1, ..., q6]}.
    Exit 0, or 2 for bad input or a pose no branch reaches.

    Examples:

      \b
      cobotplan ik --program programs/ur10e_tool_mm_deg.yaml --cart 1100 \\
          --world 1000,235,1367,159.774,-2.0318,-26.1109 --near B

      \b
      cobotplan ik --program programs/ur10e_tool_mm_deg.yaml --cart 500 \\
          --pendant -221.05,124.48,1567.08,-0.1519,0.6326,-2.7638 --near A

      \b
      cobotplan ik --model ur5e --units mm,deg --tcp 0,0,100,0,0,0 --cart 0 \\
          --world 400,-150,300,0,180,0
    """
    import json

    from .errors import InputError, UsageError
    from .teach import Unreachable, pose_ik, world_target

    out = _out(ctx, quiet, verbose)
    try:
        robot, u, prog, tcp_values = _ik_robot(program, model, flange, mount, tcp, units)
        axes = prog.cart_axes_count if prog is not None else None
        if name is not None and not name.strip():
            raise UsageError("--name", "the waypoint's name must not be empty", "give a name, e.g. --name P3")
        if name is not None and prog is not None and name in {w.name for w in prog.waypoints}:
            raise UsageError("--name", f"the program already has a waypoint '{name}' (names must differ)",
                             "give a new name, or leave --name out for the first free Pn")
        if (world is None) == (pendant is None):
            raise UsageError("--pendant" if world is not None else "--world",
                             "give --world or --pendant, not both" if world is not None else "no pose given",
                             "give --world x,y,z,phi,theta,psi or --pendant x,y,z,rx,ry,rz")
        if cart is None:
            raise UsageError("--cart", "no cart position given", f"give --cart X in {u.length}")
        counts = (axes,) if axes is not None else (1, 2)
        cart_si = [u.to_si(v, "length") for v in _numbers(
            "--cart", cart, counts, f"the cart position in {u.length}" + (", x,y for two axes" if axes != 1 else ""))]
        if prog is not None:
            for k, ((lo, hi), v) in enumerate(zip(prog.cart.travel, cart_si)):
                if not lo - 1e-12 <= v <= hi + 1e-12:
                    field = f"cart.limits[{k}]" if prog.cart_axes_count > 1 else "cart.limits"
                    raise UsageError("--cart", f"{u.show(v, 'length')} is outside {field} "
                                     f"{u.show_list((lo, hi), 'length')}", "give a cart position inside the travel")
        if world is not None:
            values = _numbers("--world", world, (6,), f"x,y,z,phi,theta,psi in {u.length} and {u.angle}")
            target = world_target(robot, cart_si, world=[u.to_si(v, "length") for v in values[:3]]
                                  + [u.to_si(v, "angle") for v in values[3:]])
        else:
            values = _numbers("--pendant", pendant or "", (6,),
                              "x,y,z in mm and rx,ry,rz in rad, as the pendant shows them")
            target = world_target(robot, cart_si, pendant=values)
        near_q = _ik_near(near, prog, u, len(cart_si))
        if robot.analytic is None and near_q is None:
            raise UsageError("--near", f"the closed-form IK does not fit {robot.name} with flange {robot.flange}, "
                             "and CLIK needs joints to start from", f"give --near with six joints in {u.angle} near "
                             "the pose")
        try:
            result = pose_ik(robot, target, cart_si, u, near_q, branch)
        except Unreachable as exc:
            option = "--branch" if branch is not None and "branch" in exc.message else (
                "--world" if world is not None else "--pendant")
            raise UsageError(option, exc.message, exc.hint) from None
    except InputError as err:
        raise _input_errors(out, err) from None
    except UsageError as err:
        raise _usage_error(out, err) from None
    if name is None:
        used = {w.name for w in prog.waypoints} if prog is not None else set()
        name = next(f"P{k}" for k in range(1, len(used) + 2) if f"P{k}" not in used)
    if json_out:
        sys.stdout.write(json.dumps(result.as_json(name), indent=2, allow_nan=False) + "\n")
        return
    from .outputs.teach import ik_lines, ik_table

    radius = None if prog is None else prog.singularity.radius
    margin = 0.0 if prog is None else prog.singularity.margin
    for line in ik_lines(result, tcp_values, radius, margin):
        out.say(line)
    out.console().print(ik_table(result, near_q is not None))
    chosen = result.choice
    why = ("as asked" if branch is not None else "the nearest to --near" if near_q is not None
           else "the first inside the limits")
    conf = f" ({chosen.configuration})" if chosen.configuration is not None else ""
    out.say(f"branch {chosen.index}{conf}, {why}, as a waypoint on stdout:")
    if radius is not None and result.clearance <= radius + margin:
        out.warn(f"the flange is {u.show(result.clearance, 'length')} from joint 1's axis, within singularity.radius "
                 f"+ margin ({u.show(radius + margin, 'length')}): a waypoint here makes its segments infeasible; "
                 "move the cart")
    sys.stdout.write(result.waypoint_line(name) + "\n")


def main() -> None:
    """Console entry point: runs the app and turns any unexpected exception into exit 3."""
    # The banded solves are small: BLAS threads only add overhead (set before numpy loads).
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    gc.set_threshold(*GC_THRESHOLDS)
    debug = "--debug" in sys.argv[1:]
    try:
        app(standalone_mode=True)
    except SystemExit:
        raise
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        sys.exit(130)
    except Exception as exc:  # the last line of defence: never a traceback for users
        if debug:
            import traceback

            traceback.print_exc()
            sys.exit(EXIT_INTERNAL)
        print(f"internal error: {type(exc).__name__}: {exc}\n"
              "This is a bug in cobotplan; please report it with the program file "
              "(run again with --debug for the traceback).", file=sys.stderr)
        sys.exit(EXIT_INTERNAL)
