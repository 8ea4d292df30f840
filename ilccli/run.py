"""``ilc run``: the whole pipeline on the bundled thesis case or on a configuration file.

Every stage is one of the ``ilc`` subcommands, run in this process with arguments made from
the configuration and writing into its stage directory (layout in :mod:`reports.layout`), so
``ilc run`` is exactly the sequence of commands the README walks through. A stage's printed
summary goes to ``out/<case>/log.txt``; the console gets one line per stage (and the stages'
own progress lines) unless ``--quiet``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shlex
from pathlib import Path
from typing import Any

import ilcdata
from ilcbase.artifacts import write_artifact
from ilcbase.errors import ConfigError
from ilcbase.locks import case_lock
from reports.layout import ADAPTIVE_VARIANTS, TRIAL_VARIANTS

from .configuration import load_config
from .pipeline import Stage, StageContext, run_pipeline

__all__ = ["register", "run", "build_stages"]


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "run", help="the whole pipeline: identify, reduce, design, export, simulate, adaptive, report",
        description="Run every stage on the bundled thesis case (no argument) or as CONFIG.toml says; stages "
        "whose inputs, configuration and code did not change are not rerun.")
    parser.add_argument("config", nargs="?", metavar="CONFIG.toml", help="configuration (see `ilc config --dump`)")
    parser.add_argument("--out", type=Path, metavar="DIR", help="case directory (default out/<case.name>)")
    parser.set_defaults(handler=run)


def run(args) -> int:
    config = load_config(args.config)
    case_dir = args.out or Path("out") / config["case"]["name"]
    case_dir.mkdir(parents=True, exist_ok=True)
    # one run per case directory, from before the first file is written (issue 12)
    with case_lock(case_dir), _log_file(case_dir / "log.txt") as log:
        logging.getLogger("ilc").info("ilc run %s -> %s", args.config or "(defaults)", case_dir)
        write_artifact(case_dir / "config.json", "config", config, config=config)
        stages = build_stages(config, log)
        runs = run_pipeline(stages, case_dir)
        _write_pipeline(case_dir, runs, config)
        report = run_pipeline([_report_stage(runs)], case_dir)
    files = {name: os.path.normpath(path) for name, path in report[0].outputs.items()}
    print(f"report: {files['html']}")
    print(f"        {files['pdf']}")
    return 0


def build_stages(config: dict[str, Any], log) -> list[Stage]:
    """The pipeline's stages, in order, from a merged configuration."""
    stages: list[Stage] = []
    for link in config["case"]["links"]:
        stages += _link_stages(config, link, log)
    if config["analyze"]["thesis_controller"]:
        stages.append(_thesis_analysis(config, log))
    for link in config["simulate"]["links"]:
        stages.append(_simulate_stage(config, link, log))
    if config["adaptive"]["variants"]:
        stages.append(_adaptive_stage(config, log))
    return stages


def _link_stages(config, link: int, log) -> list[Stage]:
    g = f"link{link}"
    ident, red, des, exp = config["identify"], config["reduce"], config["design"], config["export"]
    variant = f"-{ident['variant']}" if ident["variant"] else ""
    filter_spec = f"{config['analyze']['filter']:g}"
    return [
        _command(f"{g}/identify", log, ident, [],
                 lambda c: [["identify", "--bundled", f"{g}{variant}", "--orders", ident["orders"], "--route",
                             ident["route"], "-o", c.directory / "plant.json"]], {"plant": "plant.json"}),
        _command(f"{g}/reduce", log, red, [f"{g}/identify"],
                 lambda c: [["reduce", _up(c, "identify", "plant"), "--order", red["order"], "--method", red["method"],
                             "-o", c.directory / "nominal.json"]], {"nominal": "nominal.json"}),
        _command(f"{g}/design", log, des, [f"{g}/reduce"],
                 lambda c: [["design", _up(c, "reduce", "nominal"), "--w1", des["w1"], "--w2", des["w2"],
                             "--max-iterations", des["max_iterations"], "--max-order", des["max_order"],
                             "--reduce-rtol", des["reduce_rtol"], "--check", des["check"],
                             "-o", c.directory / "controller.json"]], {"controller": "controller.json"}),
        _command(f"{g}/analyze", log, config["analyze"], [f"{g}/reduce", f"{g}/design"],
                 lambda c: [["analyze", "--plant", _up(c, "reduce", "nominal"), "--controller",
                             _up(c, "design", "controller"), *flags, "-o", c.directory / name]
                            for flags, name in (([], "analysis.json"), (["--filter", filter_spec], "analysis-filter.json"))],
                 {"analysis": "analysis.json", "analysis-filter": "analysis-filter.json"}),
        _command(f"{g}/export", log, exp, [f"{g}/design"],
                 lambda c: [["export", _up(c, "design", "controller"), "--dt", exp["dt"], "--format", exp["formats"],
                             "--name", exp["name"], *(["--prewarp", exp["prewarp"]] if exp["prewarp"] else []),
                             "-o", c.directory / "export"]],
                 _export_files(exp["formats"])),
    ]


def _export_files(formats: str) -> dict[str, str]:
    """The files `ilc export -o .../export --format FORMATS` writes (C comes as a source and a header)."""
    files = {"json": ["export.json"], "mat": ["export.mat"], "c": ["export.c", "export.h"]}
    chosen = [f.strip() for f in formats.split(",") if f.strip()]
    return {Path(name).suffix[1:] if fmt != "json" else "export": name
            for fmt in chosen for name in files.get(fmt, [])}


def _thesis_analysis(config, log) -> Stage:
    plant, controller = ilcdata.path("thesis-g2r.json"), ilcdata.path("thesis-controller.json")
    filter_spec = f"{config['analyze']['filter']:g}"
    return _command(
        "thesis/analyze", log, config["analyze"], [],
        lambda c: [["analyze", "--plant", plant, "--controller", controller, "--w1", "thesis", "--w2",
                    "tau=0.01,r0=0.5,rinf=2", *flags, "-o", c.directory / name]
                   for flags, name in (([], "analysis.json"), (["--filter", filter_spec], "analysis-filter.json"))],
        {"analysis": "analysis.json", "analysis-filter": "analysis-filter.json"},
        inputs={"plant": plant, "controller": controller})


def _simulate_stage(config, link: int, log) -> Stage:
    sim = config["simulate"]
    g = f"link{link}"
    runs = {name: (["--w1", spec], name == "thesis") for name, spec in sim["w1"].items() if spec}
    if (sim["filter"] or sim["truth"]) and not sim["w1"]["thesis"]:
        raise ConfigError("simulate.w1.thesis is empty, but the filter and truth runs use it; give it a W1 "
                          "or set simulate.filter = \"\" and simulate.truth = false")
    if sim["filter"]:
        runs["filter"] = (["--w1", sim["w1"]["thesis"], "--filter", sim["filter"]], False)
    truth = ilcdata.path(f"thesis-g{link}.json")  # the plant the bundled records were made with
    if sim["truth"]:
        runs["truth"] = (["--w1", sim["w1"]["thesis"], "--truth", truth], False)
    unknown = set(runs) - set(TRIAL_VARIANTS)
    if unknown:
        raise ConfigError(f"simulate.w1: unknown variant(s) {sorted(unknown)}; the report knows {list(TRIAL_VARIANTS)}")
    common = ["--delta", sim["delta"], "--iterations", sim["iterations"], "--amplitude", sim["amplitude"],
              "--omega", sim["omega"], "--duration", sim["duration"], "--dt", sim["dt"], "--seed", sim["seed"]]

    def commands(c):
        controller = _up(c, "design", "controller")
        return [["simulate", controller, *flags, *common,
                 *(["--monte-carlo", sim["monte_carlo"]] if monte and sim["monte_carlo"] else []),
                 "-o", c.directory / f"trials-{name}.json"] for name, (flags, monte) in runs.items()]

    return _command(f"{g}/simulate", log, sim, [f"{g}/design"], commands,
                    {name: f"trials-{name}.json" for name in runs}, inputs={"truth": truth} if sim["truth"] else None)


def _adaptive_stage(config, log) -> Stage:
    ad = config["adaptive"]
    options = {"sgn": [], "filtered": ["--velocity", "filtered"],
               "sat": ["--sat", ad["sat"], "--noise", ad["noise"]], "sgn-noise": ["--noise", ad["noise"]]}
    unknown = set(ad["variants"]) - set(ADAPTIVE_VARIANTS)
    if unknown:
        raise ConfigError(f"adaptive.variants: unknown {sorted(unknown)}; expected some of {list(ADAPTIVE_VARIANTS)}")
    return _command(
        "arm/adaptive", log, ad, [],
        lambda c: [["adaptive", "--iterations", ad["iterations"], "--seed", ad["seed"], *options[v],
                    "-o", c.directory / f"adaptive-{v}.json"] for v in ad["variants"]],
        {v: f"adaptive-{v}.json" for v in ad["variants"]})


def _report_stage(runs) -> Stage:
    def action(context: StageContext):
        from reports.build import build_report

        case_dir = context.directory.parent
        files = build_report(case_dir)
        return {"html": files.html, "pdf": files.pdf, "index": files.index}

    return Stage("report", action, config={"stages": {r.name: r.key for r in runs}})


def _command(name, log, config, needs, argv_lists, outputs, inputs=None) -> Stage:
    """A stage that runs ``ilc`` subcommands; ``outputs`` maps names to files in the stage directory."""
    from .main import build_parser

    def action(context: StageContext):
        parser = build_parser()
        for argv in argv_lists(context):
            argv = [str(a) for a in argv]
            print(f"$ ilc {shlex.join(argv)}", file=log, flush=True)
            args = parser.parse_args(argv)
            with contextlib.redirect_stdout(log):
                code = args.handler(args)
            if code:
                raise SystemExit(code)
        return {key: context.directory / file for key, file in outputs.items()}

    return Stage(name, action, needs=tuple(needs), config=dict(config), inputs=dict(inputs or {}))


def _up(context: StageContext, stage: str, output: str) -> Path:
    """A file produced by an earlier stage of the same group (e.g. link2/reduce's nominal)."""
    group = context.name.split("/")[0]
    return context.upstream[f"{group}/{stage}"][output]


def _write_pipeline(case_dir: Path, runs, config) -> None:
    import json

    stages = []
    for r in runs:
        stamp = json.loads((case_dir / r.name / ".stamp.json").read_text())
        stages.append({"name": r.name, "status": r.status, "seconds": r.seconds, "ran_seconds": stamp["seconds"],
                       "key": r.key})
    write_artifact(case_dir / "pipeline.json", "pipeline", {"stages": stages}, config=config)


@contextlib.contextmanager
def _log_file(path: Path):
    """Append this run's log records and the stages' printed output to ``path``."""
    logger = logging.getLogger("ilc")
    with open(path, "a", encoding="utf-8") as handle:
        handler = logging.StreamHandler(handle)
        handler.setFormatter(logging.Formatter("%(asctime)s %(name)s: %(message)s"))
        handler.setLevel(logging.INFO)
        previous = logger.level
        logger.setLevel(logging.INFO)
        logger.addHandler(handler)
        try:
            yield handle
        finally:
            logger.removeHandler(handler)
            logger.setLevel(previous)
