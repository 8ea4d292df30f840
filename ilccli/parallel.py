"""Running the pipeline's independent stages at once, in a pool of processes (``ilc run --jobs``).

The stages form a DAG (:class:`ilccli.pipeline.Stage` names what it needs): the two links'
chains, the thesis analysis and the adaptive stage do not depend on each other, and a link's
analysis, export and simulation only on its design. :func:`run_stages` keeps everything
:func:`ilccli.pipeline.run_pipeline` promises and changes only when a stage runs:

- keys and stamps are the pipeline's own (:func:`~ilccli.pipeline._stage_key`,
  :func:`~ilccli.pipeline._valid_stamp`): a cached stage is cached whatever ``--jobs`` is, and
  a stage runs in a worker through the same :func:`~ilccli.pipeline._run_stage`, which writes
  its artifacts atomically and its stamp last, so an interrupted run resumes as before;
- the case lock is held by this process for the whole run (the workers are its children);
- the log reads as the sequential run's: a worker's output to the log file (the stages'
  printed summaries, their log records) is captured in the worker and written to the log by
  this process in pipeline order, with the status lines on the console, whatever finished
  first; the workers' own progress bars are off (they would interleave).

A stage is ready when every stage it needs has finished. Ready stages start longest chain
first: the one with the longest chain of stages waiting on it (its height in the DAG), then
in pipeline order; the run lasts at least as long as its longest chain (a link's identify,
design, export and simulate), so that chain should never wait behind a stage nothing waits for.
Workers are forked (the stages' actions are closures over the run's configuration, which a
fork inherits and pickling could not carry), after python-control is loaded here once; where
fork is not available the stages run here, one after the other. The first failure in pipeline order is raised once running stages have
finished (their artifacts are kept); stages not started are not started.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import pickle
import signal
import tempfile
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import IO, Callable

from ilcbase.errors import ConfigError
from ilcbase.locks import case_lock
from ilcbase.progress import set_quiet, status

from .pipeline import (Stage, StageRun, _log, _remove_temporaries, _run_stage, _stage_key, _valid_stamp,
                       code_fingerprint, run_pipeline)

__all__ = ["default_jobs", "run_stages", "set_stage_jobs", "stage_jobs"]

# What a forked worker needs, set before the pool starts (inherited, not pickled).
_WORK: dict = {}


def default_jobs() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:   # not on Linux
        return os.cpu_count() or 1


_stage_jobs: int | None = None


def set_stage_jobs(jobs: int | None) -> None:
    """The processes a stage's own pool may use (``ilc run --jobs``; None: the cores)."""
    global _stage_jobs
    _stage_jobs = jobs


def stage_jobs() -> int:
    """What :func:`set_stage_jobs` set, else :func:`default_jobs`: a stage that parallelizes
    inside itself (the arm's random arms) follows ``ilc run --jobs``, while its command line,
    and so its cache key, does not name it."""
    return _stage_jobs or default_jobs()


def run_stages(stages: list[Stage], out_dir: Path, *, jobs: int | None = None, log: IO | None = None,
               announce: Callable[[str], None] | None = None,
               when_idle: Callable[[], None] | None = None) -> list[StageRun]:
    """Run ``stages`` as :func:`~ilccli.pipeline.run_pipeline` does, up to ``jobs`` at once.

    ``log`` is the file the stages print to (its output from workers is captured and written
    in pipeline order); ``jobs`` defaults to :func:`default_jobs`. With one job, or one stage
    to run, this is :func:`~ilccli.pipeline.run_pipeline`. ``when_idle`` is called here once,
    the first time fewer stages run than there are workers and none is waiting to start (a core
    is free until the last stages end): work for what follows the stages, e.g. loading the
    report's modules; what it raises is not the run's failure (it is logged).
    """
    jobs = default_jobs() if jobs is None else jobs
    if jobs < 1:
        raise ValueError(f"jobs = {jobs}; expected a positive number of processes")
    if jobs == 1 or "fork" not in multiprocessing.get_all_start_methods():
        return run_pipeline(stages, out_dir, announce=announce)
    out_dir = Path(out_dir)
    announce = announce or status
    out_dir.mkdir(parents=True, exist_ok=True)
    with case_lock(out_dir):
        _remove_temporaries(out_dir)
        return _Schedule(stages, out_dir, code_fingerprint(), jobs, log, announce, when_idle).run()


class _Schedule:
    """The run's state: keys, which stages are cached, done, running; what to print next."""

    def __init__(self, stages, out_dir, fingerprint, jobs, log, announce, when_idle=None):
        self.stages, self.out_dir, self.jobs, self.log, self.announce = stages, out_dir, jobs, log, announce
        self.when_idle = when_idle
        self.keys: dict[str, str] = {}
        for stage in stages:
            missing = [n for n in stage.needs if n not in self.keys]
            if missing:
                raise ConfigError(f"stage '{stage.name}' needs {missing}, which do not run before it")
            self.keys[stage.name] = _stage_key(stage, self.keys, fingerprint)
        self.heights = _heights(stages)
        self.runs: dict[str, StageRun] = {}
        self.texts: dict[str, str] = {}
        self.failures: dict[str, BaseException] = {}
        self.printed = 0

    def run(self) -> list[StageRun]:
        for stage in self.stages:
            cached = _valid_stamp(self.out_dir / stage.name, self.keys[stage.name])
            if cached is not None:
                self.runs[stage.name] = StageRun(stage.name, "cached", 0.0, self.keys[stage.name], cached)
        pending = [s for s in self.stages if s.name not in self.runs]
        if pending:
            self._pool(pending)
        self._print_ready()
        for stage in self.stages:   # the first failure in pipeline order
            if stage.name in self.failures:
                raise self.failures[stage.name]
        return [self.runs[s.name] for s in self.stages]

    def _pool(self, pending: list[Stage]) -> None:
        if self.log is not None:
            self.log.flush()   # the workers inherit the file; nothing of ours may be in its buffer
        _WORK.update(stages={s.name: s for s in self.stages}, out_dir=self.out_dir, keys=self.keys,
                     log=self.log)
        _preload()
        running: dict = {}
        context = multiprocessing.get_context("fork")
        try:
            with ProcessPoolExecutor(min(self.jobs, len(pending)), mp_context=context) as pool:
                try:
                    self._loop(pool, pending, running)
                except BaseException as exc:
                    _stop_workers(pool, exc)
                    raise
        finally:
            _WORK.clear()

    def _loop(self, pool, pending: list[Stage], running: dict) -> None:
        """Start ready stages (none after a failure), wait for one to finish, print, repeat."""
        while True:
            if not self.failures:
                ready = sorted((s for s in pending if self._ready(s)), key=lambda s: -self.heights[s.name])
                for stage in ready[:self.jobs - len(running)]:
                    pending.remove(stage)
                    upstream = {n: self.runs[n].outputs for n in stage.needs}
                    running[pool.submit(_work, stage.name, upstream)] = stage.name
            if not running:   # all done, or what is left needs a stage that failed
                return
            if self.when_idle is not None and len(running) < self.jobs and not any(map(self._ready, pending)):
                self._idle()
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                self._finished(running.pop(future), future.result())
            self._print_ready()

    def _idle(self) -> None:
        work, self.when_idle = self.when_idle, None
        try:
            work()
        except Exception:   # preparation only: what follows the stages does the work again, and fails there
            _log.warning("work while a core was idle failed", exc_info=True)

    def _ready(self, stage: Stage) -> bool:
        return all(n in self.runs for n in stage.needs)

    def _finished(self, name: str, outcome) -> None:
        run, text, error = outcome
        self.texts[name] = text
        if error is not None:
            self.failures[name] = error
        else:
            self.runs[name] = run

    def _print_ready(self) -> None:
        """Status lines and captured output of each stage once all before it have been printed."""
        while self.printed < len(self.stages):
            stage = self.stages[self.printed]
            prefix = f"[{self.printed + 1}/{len(self.stages)}] {stage.name}"
            run = self.runs.get(stage.name)
            if run is not None and run.status == "cached":
                self.announce(f"{prefix}: up to date, not rerun")
                _log.info("%s: cached (key %s)", stage.name, run.key[:12])
            elif stage.name in self.texts:
                _log.info("%s: running (key %s)", stage.name, self.keys[stage.name][:12])
                if self.log is not None:
                    self.log.write(self.texts[stage.name])
                    self.log.flush()
                if run is not None:
                    self.announce(f"{prefix}: done in {run.seconds:.1f} s")
                else:
                    self.announce(f"{prefix}: failed")
            else:
                return
            self.printed += 1


def _heights(stages: list[Stage]) -> dict[str, int]:
    """Per stage, the number of stages on the longest chain that starts at it (1 for a stage
    nothing needs); stages come in pipeline order, each after those it needs."""
    heights: dict[str, int] = {}
    for stage in reversed(stages):
        below = [heights[s.name] for s in stages if stage.name in s.needs]
        heights[stage.name] = 1 + max(below, default=0)
    return heights


def _preload() -> None:
    """Load python-control (scipy.signal and matplotlib behind it) here, once, before the workers
    fork: they inherit it, where each would import it again (the CLI defers it), 1-3 s of CPU
    per worker; every stage that runs needs it."""
    import control

    getattr(control, "ss")   # a deferred module loads on its first attribute


def _stop_workers(pool: ProcessPoolExecutor, exc: BaseException) -> None:
    """Pass an interruption on to the workers (Ctrl-C in a terminal reaches them by itself; a
    signal sent to this process alone does not), so they stop their stages the way a
    sequential run stops: temporaries removed, no stamp written."""
    signum = signal.SIGINT if isinstance(exc, KeyboardInterrupt) else signal.SIGTERM
    for process in list(getattr(pool, "_processes", {}).values()):   # the executor's own table
        if process.is_alive():
            os.kill(process.pid, signum)


def _work(name: str, upstream) -> tuple[StageRun | None, str, BaseException | None]:
    """One stage in a worker: its StageRun (or its error) and what it wrote to the log."""
    stage, log = _WORK["stages"][name], _WORK["log"]
    set_quiet(True)
    with tempfile.TemporaryFile("w+", encoding="utf-8") as capture:
        saved = _redirect(log, capture)
        run, error = None, None
        try:
            run = _run_stage(stage, _WORK["out_dir"] / name, _WORK["keys"][name], upstream)
        except BaseException as exc:   # carried to the parent, which raises it in pipeline order
            error = _picklable(exc)
        finally:
            _restore(log, saved)
        capture.seek(0)
        return run, capture.read(), error


def _redirect(log: IO | None, capture: IO) -> int | None:
    """Point the log file's descriptor at ``capture`` (the stages hold the file object)."""
    for handler in logging.getLogger("ilc").handlers:
        handler.flush()
    if log is None:
        return None
    log.flush()
    saved = os.dup(log.fileno())
    os.dup2(capture.fileno(), log.fileno())
    return saved


def _restore(log: IO | None, saved: int | None) -> None:
    for handler in logging.getLogger("ilc").handlers:
        handler.flush()
    if log is None or saved is None:
        return
    log.flush()
    os.dup2(saved, log.fileno())
    os.close(saved)


def _picklable(exc: BaseException) -> BaseException:
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:   # an exception that cannot cross processes: its type and message do
        return RuntimeError(f"{type(exc).__name__}: {exc}")
