"""The thesis's reference models, transcribed as model files.

Run ``python -m ilcdata.reference`` to regenerate every ``thesis-*.json`` file of this
directory byte for byte. The coefficients are those printed in the thesis (equation numbers
given per model); nothing here is computed except the expansion of (4.2) and (5.10) into
transfer-function coefficients.
"""

from __future__ import annotations

import json
from pathlib import Path

from ilcbase.artifacts import SCHEMA_VERSION, atomic_write

__all__ = ["REFERENCE_MODELS", "pd_controller_coefficients", "uncertainty_weight_coefficients", "write_all"]

PD_GAINS = {1: {"kp": 0.5, "kd": 0.1, "fc": 20.0}, 2: {"kp": 1.5, "kd": 0.1, "fc": 30.0}}
W2_PARAMETERS = {"tau": 0.01, "r0": 0.5, "rinf": 2.0}


def pd_controller_coefficients(kp: float, kd: float, fc: float) -> tuple[list[float], list[float]]:
    """(num, den) of C(s) = Kp + Kd s / (s/fc + 1), thesis eq. (4.2), scaled to a monic denominator."""
    return [kp + kd * fc, kp * fc], [1.0, fc]


def uncertainty_weight_coefficients(tau: float, r0: float, rinf: float) -> tuple[list[float], list[float]]:
    """(num, den) of W2(s) = (tau s + r0) / ((tau / rinf) s + 1), thesis eq. (5.10)."""
    return [tau, r0], [tau / rinf, 1.0]


def _tf(num, den, *, role, source, name, **extra):
    return {
        "name": name,
        "role": role,
        "source": source,
        "system": {"form": "tf", "num": [[list(map(float, num))]], "den": [[list(map(float, den))]], "dt": 0.0},
        **extra,
    }


REFERENCE_MODELS = {
    "thesis-g1": _tf(
        [-3.308, 1837, -7.343e5, 8.876e8, 4.4811e10, 5.422e13, 2.144e15, 6.067e16, 7.865e17],
        [1, 455.1, 7.633e5, 1.962e8, 1.439e11, 1.331e13, 5.62e15, 6.037e16, 1.543e17, 7.82e15],
        role="plant", name="G1, link 1 open-loop plant, identified", source="thesis eq. (4.4)", link=1,
    ),
    "thesis-g2": _tf(
        [0.125, 670.3, 2.85e4, 4.994e7, 1.491e9],
        [1, 478.6, 6.871e5, 4.305e7, 3.789e8, 2.724e8],
        role="plant", name="G2, link 2 open-loop plant, identified", source="thesis eq. (4.5)", link=2,
    ),
    "thesis-g1r": _tf(
        [0.007543, 0.3964, 10.48, 149.3],
        [1, 11.26, 29.28, 1.484],
        role="plant", name="G1 reduced to order 3 by BSPA", source="thesis eq. (4.10)", link=1,
    ),
    "thesis-g2r": _tf(
        [8.728e-4, -5.83e-3, 74.27, 2260],
        [1, 64.89, 574, 412.9],
        role="plant", name="G2 reduced to order 3 by BSPA (nominal model Gn of ch. 5)",
        source="thesis eq. (4.11) and sec. 5.5", link=2,
    ),
    "thesis-pd-link1": _tf(
        *pd_controller_coefficients(**PD_GAINS[1]),
        role="controller", name="PD controller of the link 1 identification experiment",
        source="thesis eq. (4.2), sec. 4.2", link=1, parameters=PD_GAINS[1],
    ),
    "thesis-pd-link2": _tf(
        *pd_controller_coefficients(**PD_GAINS[2]),
        role="controller", name="PD controller of the link 2 identification experiment",
        source="thesis eq. (4.2), sec. 4.2", link=2, parameters=PD_GAINS[2],
    ),
    "thesis-w1": _tf(
        [1.0], [0.09, 1.0], role="weight", name="W1 = 1/(0.09 s + 1)", source="thesis sec. 5.5",
    ),
    "thesis-w1-unity": _tf([1.0], [1.0], role="weight", name="W1 = 1", source="thesis sec. 5.5"),
    "thesis-w1-high": _tf(
        [4.0], [0.1, 1.0], role="weight", name="W1 = 4/(0.1 s + 1)", source="thesis sec. 5.5",
    ),
    "thesis-w2": _tf(
        *uncertainty_weight_coefficients(**W2_PARAMETERS),
        role="weight", name="W2 = (0.01 s + 0.5)/(0.005 s + 1)", source="thesis eq. (5.10), sec. 5.4",
        parameters=W2_PARAMETERS,
    ),
    "thesis-controller": _tf(
        [0.2422, 18620, 6.15e6, 4.155e8, 3.102e8],
        [1, 239.7, 101700, 1.809e7, 6.029e8],
        role="controller", name="robust ILC controller after reduction, link 2", source="thesis sec. 5.5", link=2,
    ),
    "thesis-filter": _tf(
        [10.0], [1.0, 10.0], role="filter", name="first-order 10 rad/s low-pass of the experiment",
        source="thesis sec. 5.6",
    ),
}


def write_all(directory: Path | None = None) -> list[Path]:
    """Write every reference model as ``<name>.json`` (a 'model' artifact without timestamp)."""
    directory = Path(directory or Path(__file__).parent)
    written = []
    for name, payload in REFERENCE_MODELS.items():
        document = {
            "kind": "model",
            "schema": SCHEMA_VERSION,
            "payload": payload,
            "arrays": None,
            "provenance": {"stage": "reference", "inputs": {}, "config": {},
                           "generator": "python -m ilcdata.reference"},
        }
        path = directory / f"{name}.json"
        with atomic_write(path) as handle:
            handle.write(json.dumps(document, indent=1) + "\n")
        written.append(path)
    return written


if __name__ == "__main__":
    for written_path in write_all():
        print(written_path)
