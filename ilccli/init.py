"""``ilc init``: a commented starter configuration for one's own rig, optionally with example records.

``ilc init DIR`` writes ``DIR/ilc.toml``: one ``[links.NAME]`` table per link naming its
records under ``DIR/records/``, the controller the rig ran and the stages, every key with a
comment (all keys: ``ilc config --dump``). With ``--example`` it also writes records of a
virtual rig for each link (``sysid.VirtualRig``: third-order plants that are not the
thesis's, PD control at 4 ms, 0.02 deg encoder noise) and their true plants, so the starter
runs as it is: ``ilc run DIR/ilc.toml``.
"""

from __future__ import annotations

import re
from pathlib import Path

import control

from ilcbase.artifacts import write_artifact
from ilcbase.errors import ConfigError
from sysid import PDController, VirtualRig, square_wave, varying_square_wave, write_record

__all__ = ["register", "run", "starter_text", "write_example_records", "EXAMPLE_DT"]

EXAMPLE_DT = 0.004
_DURATION = 8.0
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]*")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "init", help="write a commented starter configuration (and, with --example, records to try it on)",
        description="Write DIR/ilc.toml, a commented configuration of `ilc run` for your own records: one "
        "[links.NAME] table per link. Put your records in DIR/records/ (CSV t,r,u,y with a JSON sidecar, or .mat) "
        "and edit the file; `ilc config --check DIR/ilc.toml` checks it.")
    parser.add_argument("directory", type=Path, metavar="DIR")
    parser.add_argument("--links", default="link1", metavar="NAMES",
                        help="comma-separated link names, e.g. base,shoulder,elbow (default link1)")
    parser.add_argument("--example", action="store_true",
                        help="also write virtual-rig records and true plants for each link, so the case runs as is")
    parser.add_argument("--force", action="store_true", help="overwrite an existing DIR/ilc.toml")
    parser.set_defaults(handler=run)


def run(args) -> int:
    links = [name.strip() for name in args.links.split(",") if name.strip()]
    bad = [name for name in links if not _NAME.fullmatch(name) or name in ("thesis", "arm", "report")]
    if not links or bad:
        raise ConfigError(f"--links {args.links!r}: expected comma-separated names of letters, digits, '-' and '_' "
                          "starting with a letter (not thesis, arm, report), e.g. base,shoulder,elbow")
    target = args.directory / "ilc.toml"
    if target.exists() and not args.force:
        raise ConfigError(f"'{target}' exists; give --force to overwrite it")
    if args.example:
        for path in write_example_records(args.directory / "records", links):
            print(f"wrote {path}")
    args.directory.mkdir(parents=True, exist_ok=True)
    from ilcbase.artifacts import atomic_write

    with atomic_write(target) as handle:
        handle.write(starter_text(args.directory.resolve().name, links, example=args.example))
    print(f"wrote {target}; check it with `ilc config --check {target}`, run it with `ilc run {target}`")
    return 0


def starter_text(case: str, links: list[str], example: bool = False) -> str:
    """The starter configuration: a case of ``links``, records under ``records/``."""
    name = re.sub(r"[^A-Za-z0-9._-]", "-", case).lstrip(".-") or "my-case"
    lines = [
        "# Configuration of `ilc run` for your own rig (written by `ilc init`). Every key, with its",
        "# default and what it does: `ilc config --dump`. Check this file: `ilc config --check ilc.toml`.",
        "# Paths are relative to this file.",
        "",
        "[case]",
        "# Artifacts and the report go to out/<name>/ (or `ilc run ilc.toml --out DIR`).",
        f'name = "{name}"',
        "# Stages run for every link (a link's own `stages` replaces the list).",
        'stages = ["identify", "reduce", "design", "analyze", "export", "simulate"]',
        "",
        "[link]",
        "# Shared by every link unless its own table says otherwise: how the rig's DSP discretized the",
        "# controller it ran while recording (tustin, zoh or backward_diff).",
        'discretization = "tustin"',
    ]
    for index, link in enumerate(links):
        lines += [
            "",
            f"[links.{link}]",
            "# Estimation record (square-wave set-point, sec. 4.2) and validation record (another set-point):",
            "# CSV with columns t,r,u,y (s, deg, V, deg) and a JSON sidecar of the same name (dt, controller),",
            "# or a MATLAB .mat file (then `variables = \"t=time,r=ref,u=volt,y=q\"` and, without t, `dt`).",
            f'estimation = "records/{link}-estimation.csv"',
            f'validation = "records/{link}-validation.csv"',
            "# The controller the rig ran: PD gains \"kp,kd,fc\" of (4.2) ("" = the one in the sidecar).",
            f'controller = "{_example_gains(index).kp:g},{_example_gains(index).kd:g},{_example_gains(index).fc:g}"'
            if example else 'controller = ""',
            "# The true plant, when known (a virtual rig): the controller is also simulated on it.",
            f'truth = "records/{link}-truth.json"' if example else 'truth = ""',
            f"# Per-link settings override the shared tables, e.g. [links.{link}.design] w1 = \"1/(0.2s+1)\".",
        ]
    lines += [
        "",
        "[design]",
        "# Performance weight W1 and uncertainty weight W2 (5.10) of the mu-synthesis.",
        'w1 = "1/(0.09s+1)"',
        'w2 = "tau=0.01,r0=0.5,rinf=2"',
        "",
        "[simulate]",
        "# The reference of the robust ILC trials: y_d = amplitude sin(frequency t) (deg, rad/s) over duration s.",
        "amplitude = 20.0",
        "frequency = 0.5",
        "duration = 12.0",
        "iterations = 20",
        "",
    ]
    return "\n".join(lines)


def _example_gains(index: int) -> PDController:
    return PDController(2.0 + 0.5 * index, 0.05, 40.0)


def _example_plant(index: int):
    """A third-order link, not the thesis's: a real pole and a damped pair, DC gain 2.5 to 1.5 deg/V."""
    pole, wn, zeta = 1.5 + 0.5 * index, 30.0 + 10.0 * index, 0.6
    gain = (2.5 - 0.5 * index) * pole * wn ** 2
    return control.tf([gain], [1.0, pole]) * control.tf([1.0], [1.0, 2 * zeta * wn, wn ** 2])


def write_example_records(directory: Path, links: list[str]) -> list[Path]:
    """Virtual-rig estimation and validation records and the true plant of each link."""
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for index, link in enumerate(links):
        plant = control.tf(_example_plant(index))
        rig = VirtualRig(plant, _example_gains(index), dt=EXAMPLE_DT, noise_std=0.02, seed=100 + index,
                         description={"model": f"{link}-truth.json", "equation": "ilc init --example"})
        _, square = square_wave(_DURATION, EXAMPLE_DT)
        settle = rig.settling_time(swing=30.0)
        _, varying = varying_square_wave(_DURATION, EXAMPLE_DT, settle, seed=200 + index)
        for kind, setpoint in (("estimation", square), ("validation", varying)):
            record = rig.run(setpoint, name=f"{link}-{kind}.csv")
            written.append(write_record(directory / f"{link}-{kind}.csv", record,
                                        formats={"t": ".3f", "r": ".6g", "u": ".5g", "y": ".4f"}))
        written.append(write_artifact(directory / f"{link}-truth.json", "model",
                                      {"name": f"{link} plant (virtual rig truth)", "role": "plant", "system": plant},
                                      created=None))
    return written
