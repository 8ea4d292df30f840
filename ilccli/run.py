"""``ilc run``: the whole pipeline on a case: the bundled thesis case, another bundled case, or a file.

Every stage is one of the ``ilc`` subcommands, run in this process with arguments made from
the configuration (:mod:`ilccli.configuration`) and writing into its stage directory (layout
in :mod:`reports.layout`), so ``ilc run`` is exactly the sequence of commands the docs walk
through. Stages form a DAG (each names the stages it needs, :mod:`ilccli.pipeline`); a link's
stages are ``<link>/identify`` ... ``<link>/simulate``, the case-level ones ``thesis/analyze``,
``thesis/export`` (the thesis controller at 4 ms), ``thesis/reference`` and ``arm/adaptive``; an
enabled ``[arm]`` table (the shipped ``arm`` case) adds the whole arm: ``arm/identify`` (the 2 x 2
plant), ``arm/linearize``, ``arm/design`` (decentralized), ``arm/export`` (the coupled loop
checked, one export per joint), ``arm/simulate`` (robust ILC on the nonlinear arm) and
``arm/study`` (random arms), the same subcommands dispatching on multi-channel input
(:mod:`ilccli.mimo`).
A stage's printed summary goes to ``out/<case>/log.txt``; the console gets one line per stage
(and the stages' own progress lines) unless ``--quiet``.

What ships is what is validated: each link's controller is designed at the sample time it is
exported for (``design.continuous = false``), exported after the sampled-data check with the
nominal and, when the link's true plant is known, the true plant, and the simulate stage runs
the exported controller (``ilc simulate EXPORT.json``), with and without the rig's effects.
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
from ilcbase.locks import case_lock
from ilcbase.lti import freqresp
from sysid.record import sidecar_path

from .configuration import check_weights_once, load_config
from .options import count
from .parallel import run_stages, set_stage_jobs
from .pipeline import Stage, StageContext, run_pipeline

__all__ = ["register", "run", "build_stages", "THESIS_MODELS"]

# The thesis's models overlaid on the report's figures (cf. thesis figs. 4.6-4.9, 5.3, 5.4).
THESIS_MODELS = ("thesis-g1", "thesis-g1r", "thesis-g2", "thesis-g2r", "thesis-controller")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "run", help="the whole pipeline: identify, reduce, design, analyze, export, simulate, adaptive, report",
        description="Run every configured stage of a case: the bundled thesis case (no argument), a bundled case by "
        "name, or CONFIG.toml (see `ilc config --dump`, `ilc init DIR`); stages whose inputs, configuration and code "
        "did not change are not rerun.")
    parser.add_argument("config", nargs="?", metavar="CONFIG.toml|CASE",
                        help="configuration file or bundled case name (default: thesis)")
    parser.add_argument("--out", type=Path, metavar="DIR", help="case directory (default out/<case.name>)")
    parser.add_argument("--jobs", type=count("--jobs"), metavar="N", help="processes for independent stages, the report's "
                        "figures and the arm's random arms (default: the machine's cores; 1 runs everything in this "
                        "process)")
    parser.set_defaults(handler=run)



def run(args) -> int:
    config = load_config(args.config, weights=False)
    case_dir = args.out or Path("out") / config["case"]["name"]
    check_weights_once(config, case_dir)   # before anything is written; skipped if this configuration passed
    case_dir.mkdir(parents=True, exist_ok=True)
    # one run per case directory, from before the first file is written (issue 12)
    with case_lock(case_dir), _log_file(case_dir / "log.txt") as log:
        logging.getLogger("ilc").info("ilc run %s -> %s", config["source"], case_dir)
        write_artifact(case_dir / "config.json", "config", config, config=config)
        stages = build_stages(config, log)
        set_stage_jobs(args.jobs)
        runs = run_stages(stages, case_dir, jobs=args.jobs, log=log, when_idle=_prepare_report)
        _write_pipeline(case_dir, runs, config)
        report = run_pipeline([_report_stage(runs, config, args.jobs)], case_dir)
    files = {name: os.path.normpath(path) for name, path in report[0].outputs.items()}
    print(f"report: {files['html']}")
    print(f"        {files['pdf']}")
    return 0


def build_stages(config: dict[str, Any], log) -> list[Stage]:
    """The pipeline's stages, in order, from a loaded configuration."""
    stages: list[Stage] = []
    for name, link in config["links"].items():
        stages += [_LINK_STAGES[stage](name, link, log) for stage in _ordered(link["stages"])]
    if config["analyze"]["thesis_controller"]:
        stages += [_thesis_analysis(config, log), _thesis_export(log)]
    if config["case"]["compare_with_thesis"]:
        stages.append(_thesis_reference())
    if config["adaptive"]["enabled"]:
        stages.append(_adaptive_stage(config, log))
    if config["arm"]["enabled"]:
        stages += arm_stages(config["arm"], log)
    return stages


def _ordered(stages) -> list[str]:
    return [s for s in _LINK_STAGES if s in stages]


def _identify(name, link, log) -> Stage:
    ident = link["identify"]
    records = {"estimation": link["estimation"], "validation": link["validation"]}
    inputs = dict(records)
    for key, record in records.items():
        if Path(record).suffix.lower() != ".mat" and sidecar_path(record).is_file():
            inputs[f"{key}-sidecar"] = str(sidecar_path(record))   # the sidecar holds dt and the controller
    options = ["--orders", ident["orders"], *identify_options(ident), "--discretization", link["discretization"]]
    if link["controller"]:
        options += ["--controller", link["controller"]]
        if Path(link["controller"]).is_absolute():
            inputs["controller"] = link["controller"]
    if link["variables"]:
        options += ["--variables", link["variables"]]
    if Path(link["estimation"]).suffix.lower() == ".mat" and "dt" in link:
        options += ["--dt", link["dt"]]
    settings = {**ident, "controller": "" if "controller" in inputs else link["controller"],
                "discretization": link["discretization"], "variables": link["variables"], "dt": link.get("dt")}
    return _command(f"{name}/identify", log, settings, [],
                    lambda c: [["identify", records["estimation"], "--validate", records["validation"], *options,
                                "-o", c.directory / "plant.json"]], {"plant": "plant.json"}, inputs=inputs)


def identify_options(ident: dict[str, Any]) -> list:
    """The `ilc identify` options of an [identify] table (route, selection, fits, friction, bootstrap, ...)."""
    options = ["--route", ident["route"], "--select", ident["select"], "--tolerance", ident["tolerance"],
               "--friction", ident["friction"], "--bootstrap", ident["bootstrap"], "--seed", ident["seed"],
               "--dc-accuracy", ident["dc_accuracy"]]
    if ident["fits"]:
        options += ["--fits", ident["fits"]]
    return options + ([] if ident["decimate"] else ["--no-decimate"])


def design_dt(link: dict[str, Any]) -> float | None:
    """The sample time a link's controller is designed for: the rate it is exported at (None: continuous)."""
    return None if link["design"]["continuous"] else link["export"].get("dt", link.get("dt"))


def _reduce(name, link, log) -> Stage:
    red = link["reduce"]
    return _command(f"{name}/reduce", log, red, [f"{name}/identify"],
                    lambda c: [["reduce", _up(c, "identify", "plant"), "--order", red["order"], "--method",
                                red["method"], "-o", c.directory / "nominal.json"]], {"nominal": "nominal.json"})


def _design(name, link, log) -> Stage:
    des, dt = link["design"], design_dt(link)
    inputs = {k: des[k] for k in ("w1", "w2", "cover_minimum") if des[k].endswith(".json")}
    cover = des["w2"] == "cover"
    timebase = ["--continuous"] if dt is None else ["--dt", dt]

    def weights(c):
        if not cover:
            return ["--w2", des["w2"]]
        return ["--w2", "cover", "--uncertainty", _up(c, "identify", "plant"), "--cover-order", des["cover_order"],
                *(["--cover-minimum", des["cover_minimum"]] if des["cover_minimum"] else [])]

    # the cover is made from the identification's uncertainty set, so the stage needs identify
    needs = [f"{name}/reduce", *([f"{name}/identify"] if cover else [])]
    return _command(f"{name}/design", log, {**des, "dt": dt}, needs,
                    lambda c: [["design", _up(c, "reduce", "nominal"), "--w1", des["w1"], *weights(c), *timebase,
                                "--max-iterations", des["max_iterations"], "--max-order", des["max_order"],
                                "--reduce-rtol", des["reduce_rtol"], "--omega-check", des["omega_check"],
                                "-o", c.directory / "controller.json"]], {"controller": "controller.json"},
                    inputs=inputs)


def _analysis_runs(filter_cutoff: float) -> list[tuple[list[str], str]]:
    """The plain analysis and, with a filter cut-off, the one with the low-pass in the loop."""
    runs = [([], "analysis.json")]
    if filter_cutoff:
        runs.append((["--filter", f"{filter_cutoff:g}"], "analysis-filter.json"))
    return runs


def _outputs(runs) -> dict[str, str]:
    return {Path(file).stem: file for _, file in runs}


def _analyze(name, link, log) -> Stage:
    runs = _analysis_runs(link["analyze"]["filter"])
    return _command(f"{name}/analyze", log, {"filter": link["analyze"]["filter"]}, [f"{name}/reduce", f"{name}/design"],
                    lambda c: [["analyze", "--plant", _up(c, "reduce", "nominal"), "--controller",
                                _up(c, "design", "controller"), *flags, "-o", c.directory / file]
                               for flags, file in runs], _outputs(runs))


def _export(name, link, log) -> Stage:
    exp = {**link["export"], "dt": link["export"].get("dt", link.get("dt")), "truth": link["truth"]}
    # checked with the nominal and, on a virtual rig, the true plant: refused (exit 3) when unstable
    truth = ["--truth", link["truth"]] if link["truth"] else []
    inputs = {"truth": link["truth"]} if link["truth"] else {}
    return _command(f"{name}/export", log, exp, [f"{name}/design"],
                    lambda c: [["export", _up(c, "design", "controller"), "--dt", exp["dt"], "--format",
                                exp["formats"], "--name", exp["name"], *truth,
                                *(["--prewarp", exp["prewarp"]] if exp["prewarp"] else []),
                                *(["--force"] if exp["force"] else []),
                                "-o", c.directory / "export"]], export_files(exp["formats"]), inputs=inputs)


def export_files(formats: str) -> dict[str, str]:
    """The files `ilc export -o .../export --format FORMATS` writes (C comes as a source and a header)."""
    files = {"json": ["export.json"], "mat": ["export.mat"], "c": ["export.c", "export.h"]}
    chosen = [f.strip() for f in formats.split(",") if f.strip()]
    return {Path(file).suffix[1:] if fmt != "json" else "export": file for fmt in chosen for file in files[fmt]}


def simulation_runs(link: dict[str, Any]) -> dict[str, list[str]]:
    """Variant name -> the `ilc simulate` flags of that run (the report names them the same way).

    Every run is of the exported controller. "rig" adds the rig's encoder quantization,
    measurement noise and command saturation at the reference's amplitude, "rig-<A>" the same
    at amplitude A (deg), on the plant of the first W1's run."""
    sim = link["simulate"]
    first = next(iter(sim["w1"].values()))
    base = ["--w1", first] if first else []
    runs = {name: (["--w1", spec] if spec else []) for name, spec in sim["w1"].items()}
    if sim["filter"]:
        runs["filter"] = [*base, "--filter", sim["filter"]]
    if sim["truth"] and link["truth"]:
        runs["truth"] = [*base, "--truth", link["truth"]]
    if sim["rig"]:
        effects = [*base, *rig_options(sim)]
        runs["rig"] = effects
        if not sim["reference"]:
            runs.update({rig_variant(a): [*effects, "--amplitude", a] for a in sim["rig_amplitudes"]})
    return runs


def rig_options(sim: dict[str, Any]) -> list:
    """The rig effects of a [simulate] table as `ilc simulate` options (a zero leaves the effect out)."""
    effects = (("--quantization", sim["quantization"]), ("--noise", sim["noise"]), ("--saturation", sim["saturation"]))
    return [item for option, value in effects if value for item in (option, value)]


def rig_variant(amplitude: float) -> str:
    """The name of the rig-effects run at another amplitude, e.g. "rig-50"."""
    return f"rig-{amplitude:g}"


def _simulate(name, link, log) -> Stage:
    # the trials run the exported controller at the sample time it was exported for
    sim = link["simulate"]
    runs = simulation_runs(link)
    first = next(iter(sim["w1"]))
    reference = ["--reference", sim["reference"]] if sim["reference"] else \
        ["--amplitude", sim["amplitude"], "--frequency", sim["frequency"], "--duration", sim["duration"]]
    common = ["--delta", sim["delta"], "--iterations", sim["iterations"], *reference, "--seed", sim["seed"]]
    inputs = {"truth": link["truth"]} if "truth" in runs else {}
    if sim["reference"]:
        inputs["reference"] = sim["reference"]   # a changed file reruns the stage
    inputs.update({f"w1-{k}": v for k, v in sim["w1"].items() if v.endswith(".json")})

    def commands(c):
        controller = _up(c, "export", "export")
        # a later --amplitude (a rig run's) overrides the reference's in `common`
        return [["simulate", controller, *common, *flags,
                 *(["--monte-carlo", sim["monte_carlo"]] if variant == first and sim["monte_carlo"] else []),
                 "-o", c.directory / f"trials-{variant}.json"] for variant, flags in runs.items()]

    settings = {**sim, "runs": runs}
    return _command(f"{name}/simulate", log, settings, [f"{name}/export"], commands,
                    {variant: f"trials-{variant}.json" for variant in runs}, inputs=inputs)


_LINK_STAGES = {"identify": _identify, "reduce": _reduce, "design": _design, "analyze": _analyze,
                "export": _export, "simulate": _simulate}


def _thesis_analysis(config, log) -> Stage:
    plant, controller = ilcdata.path("thesis-g2r.json"), ilcdata.path("thesis-controller.json")
    runs = _analysis_runs(config["analyze"]["filter"])
    return _command(
        "thesis/analyze", log, {"filter": config["analyze"]["filter"]}, [],
        lambda c: [["analyze", "--plant", plant, "--controller", controller, "--w1", "thesis", "--w2",
                    "tau=0.01,r0=0.5,rinf=2", *flags, "-o", c.directory / file] for flags, file in runs],
        _outputs(runs), inputs={"plant": plant, "controller": controller})


# The thesis rig's sample time (sec. 4.2: the records' 4 ms).
THESIS_DT = 0.004


def _thesis_export(log) -> Stage:
    """The thesis controller exported at the thesis rig's 4 ms and checked in the sampled-data
    loop with (4.11) and (4.5): the figures the report sets beside this run's export."""
    files = {name: ilcdata.path(f"{name}.json") for name in ("thesis-controller", "thesis-g2r", "thesis-g2")}
    return _command(
        "thesis/export", log, {"dt": THESIS_DT}, [],
        lambda c: [["export", files["thesis-controller"], "--dt", THESIS_DT, "--plant", files["thesis-g2r"],
                    "--truth", files["thesis-g2"], "--w1", "thesis", "--w2", "tau=0.01,r0=0.5,rinf=2",
                    "--format", "json", "-o", c.directory / "export"]], {"export": "export.json"}, inputs=files)


def _thesis_reference() -> Stage:
    """The thesis's printed models as frequency responses, for the report's overlays."""
    import numpy as np

    files = {name: ilcdata.path(f"{name}.json") for name in THESIS_MODELS}

    def action(context: StageContext):
        omega = np.logspace(-2, 3.5, 600)
        arrays = {"omega": omega, **{name: freqresp(ilcdata.load_model(name), omega)[:, 0, 0] for name in files}}
        path = context.directory / "models.json"
        write_artifact(path, "reference", {"models": {name: ilcdata.load_model(name) for name in files}},
                       arrays=arrays, inputs=files)
        return {"models": path}

    return Stage("thesis/reference", action, inputs=files)


def _adaptive_stage(config, log) -> Stage:
    ad = config["adaptive"]
    options = {"sgn": [], "filtered": ["--velocity", "filtered"],
               "sat": ["--sat", ad["sat"], "--noise", ad["noise"]], "sgn-noise": ["--noise", ad["noise"]]}
    return _command(
        "arm/adaptive", log, ad, [],
        lambda c: [["adaptive", "--iterations", ad["iterations"], "--seed", ad["seed"], *options[v],
                    "-o", c.directory / f"adaptive-{v}.json"] for v in ad["variants"]],
        {v: f"adaptive-{v}.json" for v in ad["variants"]})


# ---- the arm (issue 14): arm/identify, linearize, design, export, simulate, study -------------

# The arm's two joints: the export writes one controller per joint beside the case's export.json.
ARM_JOINTS = 2


def arm_stages(arm: dict[str, Any], log) -> list[Stage]:
    """The arm's stages from an [arm] table: the same subcommands on multi-channel artifacts."""
    records = {"estimation": arm["estimation"], "validation": arm["validation"]}
    inputs = {**records, **{f"{k}-sidecar": str(sidecar_path(p)) for k, p in records.items()
                            if sidecar_path(p).is_file()}}
    identify = _command(
        "arm/identify", log, {k: arm[k] for k in ("orders", "route", "integrators")}, [],
        lambda c: [["identify", records["estimation"], "--validate", records["validation"], "--orders", arm["orders"],
                    "--route", arm["route"], "--integrators", arm["integrators"], "-o", c.directory / "plant.json"]],
        {"plant": "plant.json"}, inputs=inputs)
    stages = [identify, _arm_linearize()]
    for structure in arm["designs"]:
        stages += _arm_design_stages(arm, structure, log)
    if arm["arms"]:   # the random arms with the first design's export
        export = f"{_ARM_PREFIX[arm['designs'][0]]}export"
        stages.append(_command(
            "arm/study", log, {**{k: arm[k] for k in ("iterations", "quantization", "saturation", "arms", "seed")},
                               "design": arm["designs"][0]},
            [f"arm/{export}"], lambda c: [["simulate", _up(c, export, "export"), *_arm_trials(arm), "--arms",
                                           arm["arms"], "--seed", arm["seed"], "-o", c.directory / "study.json"]],
            {"study": "study.json"}))
    return stages


# The stage names of each design: arm/design, arm/export, arm/simulate and arm/mimo-design, ...
_ARM_PREFIX = {"decentralized": "", "mimo": "mimo-"}


def _arm_design_stages(arm, structure, log) -> list[Stage]:
    """Design, export (the coupled loop checked with the identified plant and the linearization,
    as a link's export with its nominal and true plant) and trials of one design structure."""
    design, export, simulate = (f"{_ARM_PREFIX[structure]}{s}" for s in ("design", "export", "simulate"))
    design_keys = ("w1", "w2", "dt", "max_iterations", "omega_check")
    max_order = arm["mimo_max_order" if structure == "mimo" else "max_order"]
    weights = {k: arm[k] for k in ("w1", "w2") if arm[k].endswith(".json")}
    return [
        _command(f"arm/{design}", log, {**{k: arm[k] for k in design_keys}, "structure": structure,
                                        "max_order": max_order}, ["arm/identify"],
                 lambda c: [["design", _up(c, "identify", "plant"), "--structure", structure, "--w1", arm["w1"],
                             "--w2", arm["w2"], "--dt", arm["dt"], "--max-iterations", arm["max_iterations"],
                             "--max-order", max_order,
                             *(["--omega-check", arm["omega_check"]] if arm["omega_check"] else []),
                             "-o", c.directory / "controller.json"]], {"controller": "controller.json"},
                 inputs=weights),
        _command(f"arm/{export}", log, {k: arm[k] for k in ("formats", "name")}, [f"arm/{design}", "arm/linearize"],
                 lambda c: [["export", _up(c, design, "controller"), "--truth", _up(c, "linearize", "linearization"),
                             "--format", arm["formats"], "--name", arm["name"], "-o", c.directory / "export"]],
                 arm_export_files(arm["formats"], structure)),
        _command(f"arm/{simulate}", log, {k: arm[k] for k in ("iterations", "quantization", "saturation")},
                 [f"arm/{export}"], lambda c: [["simulate", _up(c, export, "export"), *_arm_trials(arm),
                                                "-o", c.directory / "trials.json"]], {"trials": "trials.json"}),
    ]


def _arm_trials(arm) -> list:
    effects = [item for option, key in (("--quantization", "quantization"), ("--saturation", "saturation"))
               if arm[key] for item in (option, arm[key])]
    return ["--iterations", arm["iterations"], *effects]


def arm_export_files(formats: str, structure: str = "decentralized") -> dict[str, str]:
    """The files `ilc export` writes for the arm: export.json and each joint's export-joint<i>.*
    (the MIMO design: export-mimo.*)."""
    files = {"export": "export.json"}
    if structure == "mimo":
        return {**files, **{f"mimo-{key}": file.replace("export", "export-mimo")
                            for key, file in export_files(formats).items()}}
    for joint in range(1, ARM_JOINTS + 1):
        files.update({f"joint{joint}-{key}": file.replace("export", f"export-joint{joint}")
                      for key, file in export_files(formats).items()})
    return files


def _arm_linearize() -> Stage:
    """The arm linearized about the circle's mid-point beside the identified plant (ilccli.mimo)."""
    def action(context: StageContext):
        from .mimo import write_linearization

        path = write_linearization(context.upstream["arm/identify"]["plant"], context.directory / "linearization.json")
        return {"linearization": path}

    return Stage("arm/linearize", action, needs=("arm/identify",))


def _prepare_report() -> None:
    """The report's modules loaded, and matplotlib's fonts with them (a small figure drawn in both
    formats), while a core waits for the last stages: the report starts after them with that
    done, and the processes that draw its figures inherit it (~1 s of the report's wall time here)."""
    from reports.document import Plot
    from reports.figures import time_figure
    from reports.render import render_figure

    import reports.build  # noqa: F401  (the sections' builders, fpdf2, pypdf, jinja2)

    render_figure(Plot(time_figure, ([0.0, 1.0], {"y": [0.0, 1.0]}), {"ylabel": "y"}), "warm-up")


def _report_stage(runs, config, jobs=None) -> Stage:
    def action(context: StageContext):
        from reports.build import build_report
        from reports.render import set_jobs

        set_jobs(jobs)
        case_dir = context.directory.parent
        files = build_report(case_dir)
        return {"html": files.html, "pdf": files.pdf, "index": files.index}

    # the whole configuration: titles, link names and the reference are the report's text
    settings = {"stages": {r.name: r.key for r in runs}, "config": {k: v for k, v in config.items() if k != "source"}}
    return Stage("report", action, config=settings)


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
                       "key": r.key, "outputs": list(r.outputs)})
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
