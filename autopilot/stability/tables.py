"""Tables I–V and Figures 3–5 of section III: the cases, the paper's printed values, the recomputed ones.

Every cell row carries the paper's value as printed (rounded, with Table V's swapped column
headings put right: ERRATA 4) and the value recomputed in ERRATA 3, which the tests hold our
computation to.
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.core.linear_example import LinearExampleGains
from autopilot.stability.example import example_loop
from autopilot.stability.margins import Margins, loop_margins


@dataclass(frozen=True)
class PaperCase:
    """One column of one table: a controller, its gains and the margins printed for it."""

    table: str  #: "I" … "V"
    controller: str  #: "nominal" | "extended"
    gamma: float
    kp: float
    ki: float
    kd: float
    paper_gm_db: float
    paper_pm_deg: float
    errata_gm_db: float  #: ERRATA 3, recomputed
    errata_pm_deg: float

    @property
    def gains(self) -> LinearExampleGains:
        return LinearExampleGains(gamma=self.gamma, omega_c=1.0, kp=self.kp, ki=self.ki, kd=self.kd)


def _ext(table: str, gamma: float, kp: float, ki: float, kd: float, paper: tuple[float, float],
         errata: tuple[float, float]) -> PaperCase:
    return PaperCase(table, "extended", gamma, kp, ki, kd, paper[0], paper[1], errata[0], errata[1])


CASES: tuple[PaperCase, ...] = (
    # Table I: nominal (eq. 6) vs extended (eq. 5), Γ = 1e5, C(s) = 1/(s+1).
    PaperCase("I", "nominal", 1e5, 0.0, 0.0, 0.0, 6.0, 90.0, 6.02, 90.0),
    _ext("I", 1e5, 3.0, 0.5, 0.2, (7.9, 99.8), (7.96, 99.8)),
    # Table II: Kp varied.
    _ext("II", 1e5, 3.0, 0.5, 0.2, (7.9, 100.0), (7.96, 99.8)),
    _ext("II", 1e5, 15.0, 0.5, 0.2, (8.0, 101.0), (8.00, 101.4)),
    _ext("II", 1e5, 30.0, 0.5, 0.2, (8.1, 101.0), (8.13, 101.5)),
    # Table III: Ki varied.
    _ext("III", 1e5, 3.0, 0.5, 0.2, (7.9, 100.0), (7.96, 99.8)),
    _ext("III", 1e5, 3.0, 2.5, 0.2, (7.9, 92.0), (7.96, 92.5)),
    _ext("III", 1e5, 3.0, 5.0, 0.2, (7.9, 84.0), (7.96, 83.8)),
    # Table IV: Kd varied.
    _ext("IV", 1e5, 3.0, 0.5, 0.1, (6.9, 94.0), (6.94, 93.9)),
    _ext("IV", 1e5, 3.0, 0.5, 0.2, (7.9, 100.0), (7.96, 99.8)),
    _ext("IV", 1e5, 3.0, 0.5, 0.3, (9.1, 106.0), (9.12, 105.7)),
    # Table V: Γ varied, Kp = 15, Ki = 2.5, Kd = 0.2 (the paper's headings are swapped: ERRATA 4).
    _ext("V", 5000.0, 15.0, 2.5, 0.2, (8.9, 101.0), (8.96, 100.8)),
    _ext("V", 1e4, 15.0, 2.5, 0.2, (8.4, 101.0), (8.43, 100.9)),
    _ext("V", 1e5, 15.0, 2.5, 0.2, (8.0, 101.0), (8.00, 101.0)),
)

TABLE_TITLES: dict[str, str] = {
    "I": "Comparison of the stability margins for both controllers",
    "II": "Stability margins when the proportional gain is changed",
    "III": "Stability margins when the integral gain is changed",
    "IV": "Stability margins when the derivative gain is changed",
    "V": "Stability margins when the adaptation gain is changed (paper's column headings swapped, ERRATA 4)",
}


@dataclass(frozen=True)
class Figure:
    """A Nyquist figure of section III: the cases it overlays and their captions."""

    name: str  #: file stem, e.g. "fig3"
    title: str
    cases: tuple[PaperCase, ...]
    labels: tuple[str, ...]


def _table(name: str) -> tuple[PaperCase, ...]:
    return tuple(c for c in CASES if c.table == name)


FIGURES: tuple[Figure, ...] = (
    Figure("fig3", "Fig. 3: nominal L1 and PID-extended L1", _table("I"), ("nominal", "extended")),
    Figure("fig4a", "Fig. 4(a): proportional gain", _table("II"), ("Kp = 3", "Kp = 15", "Kp = 30")),
    Figure("fig4b", "Fig. 4(b): integral gain", _table("III"), ("Ki = 0.5", "Ki = 2.5", "Ki = 5")),
    Figure("fig4c", "Fig. 4(c): derivative gain", _table("IV"), ("Kd = 0.1", "Kd = 0.2", "Kd = 0.3")),
    Figure("fig5", "Fig. 5: adaptation gain", _table("V"), ("Γ = 5000", "Γ = 10000", "Γ = 100000")),
)


@dataclass(frozen=True)
class CaseResult:
    case: PaperCase
    margins: Margins


def compute_cases(cases: tuple[PaperCase, ...] = CASES) -> list[CaseResult]:
    """Our margins for every cell row of Tables I–V, in table order."""
    return [CaseResult(c, loop_margins(example_loop(c.gains))) for c in cases]
