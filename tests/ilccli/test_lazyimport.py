"""The command starts without the heavy libraries (issue 13, fast start): ``ilc --help`` and
``ilc config --dump`` in a fresh interpreter leave python-control, scipy, matplotlib and cvxpy
unloaded, and a deferred library works as usual once used."""

import json
import subprocess
import sys

import pytest

# Runs the command in this interpreter's process and prints what ran: deferred modules sit in
# sys.modules without having run, so the check is on whether their code ran (python-control's
# namespace has `ss` once it has) as well as on ilccli.lazyimport's own view.
PROBE = """
import json, sys
from ilccli.main import main
from ilccli.lazyimport import loaded
try:
    main(sys.argv[1:])
except SystemExit:
    pass
ran = sorted(m for m in sys.modules if m.partition(".")[0] in ("control", "scipy", "matplotlib", "cvxpy") and loaded(m))
control = sys.modules.get("control")
print(json.dumps({"ran": ran, "control_ss": control is not None and "ss" in vars(control)}), file=sys.stderr)
"""


def _probe(*argv):
    done = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, timeout=120)
    return done.stdout, json.loads(done.stderr.strip().splitlines()[-1])


@pytest.mark.parametrize("argv", [("--help",), ("config", "--dump")])
def test_help_and_config_dump_do_not_load_the_heavy_libraries(argv):
    out, state = _probe(*argv)
    assert out.strip()   # the help or the configuration was printed
    assert state == {"ran": [], "control_ss": False}


def test_a_deferred_library_loads_when_used():
    code = ("from ilccli.lazyimport import defer, loaded; defer()\n"
            "import control, scipy.linalg\n"
            "assert not loaded('control') and not loaded('scipy.linalg')\n"
            "g = control.tf([1.0], [1.0, 1.0])\n"
            "assert loaded('control') and loaded('scipy')\n"
            "print(float(scipy.linalg.norm([3.0, 4.0])), g.poles()[0].real)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["5.0", "-1.0"]


def test_help_lists_every_subcommand_without_importing_the_toolkit():
    code = ("import sys\nfrom ilccli.main import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in ('sysid', 'robust', 'ilc', 'reports') if m in sys.modules), file=sys.stderr)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    from ilccli.main import COMMANDS, SUMMARIES

    assert done.stderr.strip().splitlines()[-1] == "[]"
    for name in COMMANDS:
        assert name in done.stdout and SUMMARIES[name].split()[0] in done.stdout


def test_the_listed_summaries_are_the_ones_the_subcommands_register():
    import argparse
    import importlib

    from ilccli.main import COMMANDS, SUMMARIES, build_parser

    subparsers = argparse.ArgumentParser().add_subparsers()
    for name in COMMANDS:
        importlib.import_module(f"ilccli.{name}").register(subparsers)
    assert {a.dest: a.help for a in subparsers._choices_actions} == SUMMARIES
    # the subcommand named is registered in full, whatever comes before it
    args = build_parser(["--wait", "2", "design", "g.json", "-o", "k.json"]).parse_args(
        ["--wait", "2", "design", "g.json", "-o", "k.json"])
    assert args.command == "design" and args.wait == 2.0 and callable(args.handler)
