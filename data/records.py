"""The bundled virtual-rig records, generated from the thesis's identified plants as truth.

Run ``python -m ilcdata.records`` to regenerate every ``link*-*.csv`` / ``.json`` pair of this
directory byte for byte. For each link the truth is the thesis's plant (4.4) or (4.5) under the
PD controller of sec. 4.2 (Tustin-discretized on the 4 ms DSP, the DAC a zero-order hold):

- ``link<N>-square``: estimation record, square-wave set-point 0.25 Hz, +-15 deg;
- ``link<N>-varying``: validation record, varying square wave of +-15 deg whose pulse widths
  are 1.5 to 4 times the rig's own 2 % settling time (seeded draw);

both with Gaussian measurement noise of 0.02 deg standard deviation (about one encoder count)
and no other non-ideality, and the same pair as ``link<N>-realistic-*``: no analog noise but
encoder quantization 0.02 deg, DAC saturation at +-10 V and 0.3 V Coulomb friction.
"""

from __future__ import annotations

from pathlib import Path

from ilcbase.artifacts import read_system
from sysid.controller import PDController
from sysid.excitation import square_wave, varying_square_wave
from sysid.record import write_record
from sysid.rig import VirtualRig

from .reference import PD_GAINS

__all__ = ["DURATION", "DT", "NOISE_STD", "REALISTIC", "VARIANTS", "SIGNALS", "rig", "record", "write_all"]

DURATION = 8.0
DT = 0.004
NOISE_STD = 0.02
REALISTIC = {"quantum": 0.02, "saturation": 10.0, "friction": 0.3}
VARIANTS = {"": {"noise_std": NOISE_STD}, "realistic-": REALISTIC}
SIGNALS = ("square", "varying")
PULSE_WIDTHS = (1.5, 4.0)
_TRUTH = {1: ("thesis-g1", "thesis eq. (4.4)"), 2: ("thesis-g2", "thesis eq. (4.5)")}
# Decimal places sized to the data: 1 ms time stamps, y below the 0.02 deg noise, u at 5 digits.
_FORMATS = {"": {"t": ".3f", "r": ".6g", "u": ".5g", "y": ".4f"},
            "realistic-": {"t": ".3f", "r": ".6g", "u": ".5g", "y": ".2f"}}


def rig(link: int, variant: str, seed: int) -> VirtualRig:
    """The virtual rig of one link and variant ('' or 'realistic-') with a noise seed."""
    model, equation = _TRUTH[link]
    plant = read_system(Path(__file__).with_name(f"{model}.json"), kind="model")
    return VirtualRig(plant, PDController(**PD_GAINS[link]), dt=DT, seed=seed, **VARIANTS[variant],
                      description={"model": model, "equation": equation})


def record(link: int, variant: str, signal: str):
    """One bundled record as a :class:`sysid.Record` (before rounding to the file's digits)."""
    index = 10 * link + SIGNALS.index(signal) + (5 if variant else 0)
    experiment = rig(link, variant, seed=index)
    if signal == "square":
        _, r = square_wave(DURATION, DT)
        excitation = {"signal": "square wave", "frequency_hz": 0.25, "amplitude_deg": 15.0}
    else:
        settle = experiment.settling_time(swing=30.0)
        _, r = varying_square_wave(DURATION, DT, settle, widths=PULSE_WIDTHS, seed=100 + index)
        excitation = {"signal": "varying square wave", "amplitude_deg": 15.0, "settling_time_s": settle,
                      "pulse_widths_in_settling_times": list(PULSE_WIDTHS), "seed": 100 + index}
    name = f"link{link}-{variant}{signal}"
    meta = {"link": link, "source": {"generator": "python -m ilcdata.records", "excitation": excitation,
                                     "duration_s": DURATION}}
    return experiment.run(r, name=f"{name}.csv", metadata=meta)


def write_all(directory: Path | None = None) -> list[Path]:
    """Write every bundled record (CSV + sidecar) into ``directory`` (default: this package)."""
    directory = Path(directory or Path(__file__).parent)
    written = []
    for link in (1, 2):
        for variant in VARIANTS:
            for signal in SIGNALS:
                rec = record(link, variant, signal)
                written.append(write_record(directory / rec.name, rec, formats=_FORMATS[variant]))
    return written


if __name__ == "__main__":
    for written_path in write_all():
        print(written_path)
