"""Entry point of the ``ilc`` command.

Each subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``handler`` to a function
``(args) -> int``. No subcommand writes a partial artifact (they write through the atomic
writer), and :func:`main` is the one error boundary: every failure becomes one line on
stderr naming the file or value and what to do (the traceback only with ``--debug``).

Exit codes:

=====  ===========================================================================
0      success
1      an unexpected internal error (a bug: rerun with --debug and report it)
2      bad input or usage: a toolkit error (file, field, value named), a file that
       cannot be read or written (permissions, read-only file system, a directory
       where a file is needed, ...), a file that is not UTF-8 text
3      ``ilc design --require-rp``: the robust performance condition (5.1) fails
4      a resource problem, not the input: disk full or quota exceeded, out of memory,
       the case directory or artifact in use by another process (see ``--wait``)
130    interrupted (Ctrl-C); 143 terminated (SIGTERM): rerun to resume
=====  ===========================================================================
"""

from __future__ import annotations

import os

# BLAS threads only contend on the toolkit's small matrices (tens of states): one per
# process is faster (a plain `ilc run` took 1.9x as long with OpenBLAS' default threads).
# OpenBLAS reads these when numpy loads it, so they are set here, before the imports below
# bring in numpy, and child processes inherit them; an explicit setting wins.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

from .lazyimport import defer  # noqa: E402  (after the thread limits)

# before anything imports control, scipy or matplotlib: a stage loads them when it runs
defer()

import argparse  # noqa: E402
import errno  # noqa: E402
import importlib  # noqa: E402
import logging  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import traceback  # noqa: E402
from importlib import metadata  # noqa: E402
from pathlib import PurePath  # noqa: E402

from ilcbase.errors import LockError, ToolkitError  # noqa: E402
from ilcbase.locks import set_wait  # noqa: E402
from ilcbase.progress import set_quiet  # noqa: E402

__all__ = ["main", "COMMANDS"]

# Order is the order of the pipeline; it is also the order of `ilc --help`.
COMMANDS: tuple[str, ...] = ("identify", "reduce", "analyze", "design", "export", "simulate", "adaptive", "report", "run", "study", "config", "init")

# Each subcommand's line in `ilc --help`, as its module registers it (a test keeps the two
# equal): the modules import the toolkit (sysid, robust, ilc: two thirds of a start), so the
# command lists the others from here and imports only the one that runs.
SUMMARIES: dict[str, str] = {
    "identify": "identify the plant from closed-loop records (thesis ch. 4)",
    "reduce": "reduce the plant to the nominal model Gn by balanced SPA (thesis sec. 4.3.1)",
    "analyze": "robust performance || |W1 S| + |W2 T| ||_inf and mu of M1 (thesis sec. 5.3-5.6)",
    "design": "robust ILC controller by mu-synthesis (D-K iteration) and BSPA reduction (ch. 5)",
    "export": "the controller at the rig's sample time, checked in its digital loop, as JSON, .mat and C",
    "simulate": "robust ILC trials of a controller (fig. 5.2), optionally Monte Carlo over Delta",
    "adaptive": "adaptive ILC on the 2-DOF manipulator (ch. 6)",
    "report": "rebuild the HTML and PDF report of a case directory from its artifacts",
    "run": "the whole pipeline: identify, reduce, design, analyze, export, simulate, adaptive, report",
    "study": "a grid or random sample of weights, Delta and noise (or a Monte Carlo run) on a Dask cluster",
    "config": "print the documented configuration keys or a bundled case, or check a file",
    "init": "write a commented starter configuration (and, with --example, records to try it on)",
}

EXIT_OK = 0
EXIT_BUG = 1
EXIT_ERROR = 2
EXIT_RP_NOT_ACHIEVED = 3   # ilc design --require-rp: the robust performance condition (5.1) fails
EXIT_RESOURCE = 4
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143

# OS errors that are the environment's, not the input's: exit 4
_RESOURCE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.ENOMEM, errno.EMFILE, errno.ENFILE}
_ADVICE = {
    errno.EACCES: "check the permissions of the file and its directory",
    errno.EPERM: "the operation is not permitted (permissions, or an immutable file: lsattr)",
    errno.EROFS: "the file system is read-only; choose an output on a writable one",
    errno.ENOSPC: "the disk is full; free some space and rerun (finished stages are kept)",
    errno.EDQUOT: "the disk quota is exceeded; free some space and rerun (finished stages are kept)",
    errno.EISDIR: "it is a directory; give a file name",
    errno.ENOTDIR: "a part of the path is a file, not a directory",
    errno.ENOENT: "no such file or directory; check the path",
    errno.EEXIST: "it exists and is not what is needed there (e.g. a file where a directory is expected); "
                  "choose another path",
    errno.ENAMETOOLONG: "the name is too long; choose a shorter path",
    errno.ENOMEM: "out of memory; reduce the problem size",
}


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so atomic writers remove their temporaries."""


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``ilc`` parser: every subcommand's own parser, or, given the ``argv`` to parse, only
    that of the subcommand it names (the others listed by :data:`SUMMARIES`)."""
    parser = argparse.ArgumentParser(
        prog="ilc",
        description="Identify a plant from closed-loop data, design a robust ILC controller, "
        "export it, and simulate it before it goes on the rig.",
    )
    parser.add_argument("--version", action="version", version=f"ilc {_version()}")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bars or status lines")
    parser.add_argument("-v", "--verbose", action="store_true", help="log details to stderr")
    parser.add_argument("--debug", action="store_true", help="print the traceback of an error")
    parser.add_argument("--wait", type=float, default=0.0, metavar="SECONDS",
                        help="wait up to SECONDS for a case directory another `ilc run` is using (default: "
                        "exit at once with exit code 4)")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    wanted = COMMANDS if argv is None else _named_command(argv)
    for name in COMMANDS:
        if name in wanted:
            importlib.import_module(f"ilccli.{name}").register(subparsers)
        else:
            subparsers.add_parser(name, help=SUMMARIES[name])
    return parser


def _named_command(argv: list[str]) -> tuple[str, ...]:
    """The subcommand ``argv`` names (its first word that is not an option or --wait's value)."""
    words = iter(argv)
    for word in words:
        if word == "--wait":
            next(words, None)
        elif not word.startswith("-"):
            return (word,) if word in COMMANDS else ()
    return ()


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    set_quiet(args.quiet)
    set_wait(args.wait)
    _configure_console(args)
    previous = _catch_sigterm()
    try:
        return int(args.handler(args) or EXIT_OK)
    except BaseException as exc:  # the one error boundary: each kind is reported in one line
        if isinstance(exc, SystemExit):
            raise
        code, message = _describe(exc)
        if args.debug:
            traceback.print_exception(exc, file=sys.stderr)
        print(f"ilc {args.command}: {message}", file=sys.stderr)
        return code
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _describe(exc: BaseException) -> tuple[int, str]:
    """(exit code, one-line message) for an exception that reached the boundary."""
    if isinstance(exc, KeyboardInterrupt):
        return EXIT_INTERRUPTED, "interrupted; rerun to resume (finished stages and artifacts are kept)"
    if isinstance(exc, _Terminated):
        return EXIT_TERMINATED, "terminated; rerun to resume (finished stages and artifacts are kept)"
    if isinstance(exc, LockError):
        return EXIT_RESOURCE, f"error: {exc}"
    if isinstance(exc, ToolkitError):
        return EXIT_ERROR, f"error: {exc}"
    if isinstance(exc, UnicodeDecodeError):
        where = _decoding_file(exc)
        return EXIT_ERROR, (f"error: {where or 'an input file'} is not UTF-8 text (byte 0x{exc.object[exc.start]:02x} "
                            f"at offset {exc.start}); save it as UTF-8")
    if isinstance(exc, MemoryError):
        return EXIT_RESOURCE, "error: out of memory; reduce the problem size (orders, iterations, grid points)"
    if isinstance(exc, OSError):
        return _describe_os_error(exc)
    return EXIT_BUG, f"internal error: {type(exc).__name__}: {exc} (a bug; please report it with the output of --debug)"


def _describe_os_error(exc: OSError) -> tuple[int, str]:
    paths = [p for p in (exc.filename, exc.filename2) if p not in (None, "")]
    where = " -> ".join(f"'{p}'" for p in paths) if paths else "a file"
    advice = _ADVICE.get(exc.errno, "check the path")
    code = EXIT_RESOURCE if exc.errno in _RESOURCE_ERRNOS else EXIT_ERROR
    return code, f"error: {where}: {exc.strerror or exc}; {advice}"


def _decoding_file(exc: UnicodeDecodeError) -> str | None:
    """The file being decoded, from the innermost frame that holds a path or a file object
    (pathlib's read_text holds its Path as ``self``; readers keep theirs in locals)."""
    tb, found = exc.__traceback__, None
    while tb is not None:
        for value in tb.tb_frame.f_locals.values():
            if isinstance(value, PurePath) and value.suffix:
                found = f"'{value}'"
            elif hasattr(value, "read") and isinstance(getattr(value, "name", None), str):
                found = f"'{value.name}'"
        tb = tb.tb_next
    return found


def _configure_console(args) -> None:
    console = logging.StreamHandler(sys.stderr)
    # the handler's own level keeps INFO records meant for log files (ilc run) off the console,
    # and the filter the tracebacks logged for the log file: the boundary prints one line
    console.setLevel(logging.DEBUG if args.verbose else logging.WARNING)
    console.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    console.addFilter(lambda record: getattr(record, "console", True) or args.debug)
    logging.getLogger().handlers[:] = [console]
    logging.getLogger().setLevel(logging.DEBUG if args.verbose else logging.WARNING)


def _catch_sigterm():
    """Turn SIGTERM into an exception (so temporaries are removed); None off the main thread."""
    def handler(signum, frame):
        raise _Terminated()
    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:   # not the main thread (e.g. a test runner's worker)
        return None


def _version() -> str:
    try:
        return metadata.version("ilc-toolkit")
    except metadata.PackageNotFoundError:
        return "unknown (not installed)"


if __name__ == "__main__":
    sys.exit(main())
